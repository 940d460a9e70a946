// What hv-inspect reports about a store, as JSON (for --json and scripts) and as readable text
// made from that same JSON, so the two always agree: the summary, one step's details (the
// columns of the paper's Table 2), and KD-tree histograms.
#pragma once

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

#include "store/store_reader.h"

namespace hv {

// Format version, source, settings, blocks, AMR, variables, steps with times and chunk
// sizes, bytes on disk (measured, not taken from the manifest).
nlohmann::json inspect_summary(const StoreReader& reader);
std::string format_summary(const nlohmann::json& summary);

// Cells by type before and after tetrahedralization, tets and boundary triangles per block,
// position modes and rigid transforms, delta sizes, AMR levels (patches and cells per level),
// KD-tree nodes, depth and leaves, bytes per section.
nlohmann::json inspect_step(const StoreReader& reader, size_t step);
std::string format_step(const nlohmann::json& details);

// Histograms of leaf depth (all leaves) and of tetrahedra per stage-2 leaf (each tet counted
// in the leaf its centroid descends to, as the builder assigns them).
nlohmann::json inspect_kdtree(const StoreReader& reader, size_t step);
std::string format_kdtree(const nlohmann::json& histograms);

}  // namespace hv
