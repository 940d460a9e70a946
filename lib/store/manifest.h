// manifest.json of a store: format version, source, dataset summary, variables, and per step
// its time and chunk (file name, bytes, xxhash64 of the whole file). Written last, through a
// temporary name, so a store with a manifest is complete. Parsing checks every key and names
// the key that is missing or wrong (Error(corrupt_store)).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/math.h"

namespace hv {

inline constexpr int kStoreFormatVersion = 1;
inline constexpr const char* kManifestName = "manifest.json";
inline constexpr const char* kBaseChunkName = "base.chunk";

struct ManifestChunk {
  std::string file;  // relative to the store directory
  uint64_t bytes = 0;
  uint64_t checksum = 0;  // xxhash64 of the file
};

struct ManifestVariable {
  std::string name;
  std::string association;  // of the source data: "point" or "cell" (moved to vertices)
};

struct ManifestBlock {
  std::string name;
  uint64_t points = 0;  // step 0
  uint64_t cells = 0;
  uint64_t tets = 0;
};

struct ManifestStep {
  int64_t index = 0;         // position in the store, 0..steps-1
  int64_t source_index = 0;  // position in the source series
  double time = 0.0;
  ManifestChunk chunk;
};

struct Manifest {
  int format_version = kStoreFormatVersion;
  std::string source;        // the series file the store was made from
  std::string created_by;    // tool and version
  uint64_t fingerprint = 0;  // the settings' hash, also in every chunk header
  nlohmann::json settings = nlohmann::json::object();  // the settings themselves
  std::vector<ManifestBlock> blocks;
  int32_t amr_levels = 0;
  uint64_t amr_patches = 0;
  Box3f domain;
  std::vector<ManifestVariable> variables;
  ManifestChunk base;
  std::vector<ManifestStep> steps;

  int variable_index(const std::string& name) const;  // -1 when absent
  uint64_t total_bytes() const;                       // base plus all step chunks
};

nlohmann::json manifest_to_json(const Manifest& manifest);
// `where` names the file in messages. A `part` (a shard's record, store/store_shards.h) may
// hold no base (null) and any steps in increasing order of index, none included.
Manifest manifest_from_json(const nlohmann::json& json, const std::string& where,
                            bool part = false);

// Writes DIR/manifest.json atomically (core/atomic_file.h).
void write_manifest(const std::string& store_dir, const Manifest& manifest);
// Reads and checks DIR/manifest.json; a missing or malformed manifest is Error(corrupt_store).
Manifest read_manifest(const std::string& store_dir);

std::string checksum_hex(uint64_t checksum);

}  // namespace hv
