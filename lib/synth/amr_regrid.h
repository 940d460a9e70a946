// Off-body AMR for hv-synth, re-gridded every step from the field: level 0 covers the domain;
// cells of level l whose undivided velocity difference (the field's gradient times the cell
// size) exceeds a threshold are flagged, grown by a buffer, clustered into boxes by the
// Berger-Rigoutsos algorithm, clipped to the level-l patches (proper nesting) and refined by 2
// into the patches of level l + 1.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "mesh/hybrid_step.h"
#include "synth/turbine_field.h"

namespace hv {

struct RegridOptions {
  Vec3d origin{-1.5, -1.5, -1.0};
  Vec3d spacing{0.25, 0.25, 0.25};  // level 0
  std::array<int32_t, 3> level0_cells{12, 12, 16};
  int levels = 4;
  double threshold = 0.05;  // flag where an undivided second difference of u exceeds this
  int buffer = 1;           // cells added around the flags
  double efficiency = 0.5;  // Berger-Rigoutsos: accept a box this full of flags
  int min_side = 8;         // no box thinner than this (cells of the flagged level)
  int max_patch_side = 32;  // patches are cut to at most this many cells per side
};

// Boxes covering every flagged cell of `region` (flags: one byte per cell, x fastest), disjoint,
// each at least `efficiency` full or no more splittable than `min_side`.
std::vector<IndexBox> cluster_flags(const std::vector<uint8_t>& flags, const IndexBox& region,
                                    double efficiency, int min_side);

// `box` cut into pieces of at most max_side cells per axis, in near-equal parts.
std::vector<IndexBox> split_box(const IndexBox& box, int max_side);

// The hierarchy at `time` with cell arrays velocity, vorticity_magnitude and pressure.
AmrHierarchy build_amr(const RegridOptions& options, const TurbineField& field, double time);

}  // namespace hv
