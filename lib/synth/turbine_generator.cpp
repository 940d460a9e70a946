// The turbine cases and the step generator (in memory: no file access, no VTK), apart from the
// series writer so drivers that only need steps link without VTK.
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "synth/turbine_series.h"

namespace hv {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

SynthSize parse_synth_size(const std::string& text) {
  if (text == "tiny") return SynthSize::tiny;
  if (text == "small") return SynthSize::small;
  if (text == "large") return SynthSize::large;
  fail(ExitCode::usage, "--size '{}': expected tiny, small or large", text);
}

const char* synth_size_name(SynthSize size) {
  switch (size) {
    case SynthSize::tiny:
      return "tiny";
    case SynthSize::small:
      return "small";
    case SynthSize::large:
      return "large";
  }
  return "?";
}

TurbineCase turbine_case(SynthSize size) {
  TurbineCase c;
  c.time_step = (4.0 * kPi / 180.0) / c.mesh.rotor.omega;
  switch (size) {
    case SynthSize::tiny:
      c.mesh.blade = {17, 16, 3, 2, 0.25};
      c.mesh.hub = {13, 16, 3, 2, 0.3};
      c.amr.levels = 4;
      c.amr.threshold = 0.5;
      c.amr.max_patch_side = 16;
      break;
    case SynthSize::small:
      c.mesh.blade = {45, 40, 6, 3, 0.2};
      c.mesh.hub = {37, 44, 6, 3, 0.3};
      c.amr.levels = 6;
      c.amr.threshold = 0.22;
      c.amr.max_patch_side = 24;
      break;
    case SynthSize::large:
      c.mesh.blade = {201, 200, 10, 3, 0.18};
      c.mesh.hub = {161, 240, 10, 4, 0.2};
      c.amr.levels = 6;
      c.amr.spacing = {0.125, 0.125, 0.125};
      c.amr.level0_cells = {24, 24, 32};
      c.amr.threshold = 0.017;
      c.amr.efficiency = 0.25;
      c.amr.max_patch_side = 64;
      break;
  }
  return c;
}

TurbineGenerator::TurbineGenerator(const TurbineCase& turbine, uint64_t seed, double seam_mismatch)
    : case_(turbine),
      field_(turbine.mesh.rotor, seed, seam_mismatch),
      blocks_(build_rotor_blocks(turbine.mesh)) {}

HybridStep TurbineGenerator::make_step(int step, uint64_t* blanked,
                                       std::vector<std::vector<uint8_t>>* holes) const {
  HybridStep out;
  out.index = step;
  out.time = time_of(step);
  uint64_t removed = 0;
  if (holes != nullptr) holes->assign(blocks_.size(), {});
  for (size_t b = 0; b < blocks_.size(); ++b)
    out.blocks.push_back(place_rotor_block(blocks_[b], field_, out.time, &removed,
                                           holes != nullptr ? &(*holes)[b] : nullptr));
  out.amr = build_amr(case_.amr, field_, out.time);
  if (blanked != nullptr) *blanked = removed;
  require_valid(out, fmt::format("hv-synth step {}", step));
  return out;
}

}  // namespace hv
