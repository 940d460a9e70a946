#include "amr/patch_samples.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "core/error.h"
#include "core/parallel.h"

namespace hv {

namespace {

int32_t floor_div(int32_t a, int32_t b) {
  return a >= 0 ? a / b : -((-a + b - 1) / b);
}

bool box_holds(const IndexBox& box, const int32_t idx[3]) {
  for (int a = 0; a < 3; ++a)
    if (idx[a] < box.lo[a] || idx[a] > box.hi[a]) return false;
  return true;
}

// Finds, for any cell index on any level, the cell-centred value the hierarchy holds there:
// the patch of that level that contains it, else trilinear interpolation from the level below,
// else (level 0 only) the nearest level-0 cell. Indices outside the domain clamp to it.
// Patches of one level are found through a hash of coarse buckets about one patch wide.
class CellLookup {
 public:
  CellLookup(const AmrHierarchy& amr, const std::vector<const float*>& data)
      : amr_(amr), data_(data) {
    const int32_t levels = amr.level_count();
    levels_.resize(static_cast<size_t>(levels));
    IndexBox domain;
    bool first = true;
    for (size_t p = 0; p < amr.patches.size(); ++p) {
      const AmrPatch& patch = amr.patches[p];
      if (patch.box.empty()) continue;
      Level& level = levels_[static_cast<size_t>(patch.level)];
      level.patches.push_back(static_cast<int32_t>(p));
      const auto dims = patch.box.cell_dims();
      level.bucket = std::max({level.bucket, dims[0], dims[1], dims[2]});
      if (patch.level == 0) {
        for (int a = 0; a < 3; ++a) {
          domain.lo[a] = first ? patch.box.lo[a] : std::min(domain.lo[a], patch.box.lo[a]);
          domain.hi[a] = first ? patch.box.hi[a] : std::max(domain.hi[a], patch.box.hi[a]);
        }
        first = false;
      }
    }
    for (int32_t l = 0; l < levels; ++l) {
      Level& level = levels_[static_cast<size_t>(l)];
      level.domain = domain.refined(amr.ratio_to_level(l));
      for (int32_t p : level.patches) {
        const IndexBox& box = amr.patches[static_cast<size_t>(p)].box;
        int32_t lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
          lo[a] = floor_div(box.lo[a], level.bucket);
          hi[a] = floor_div(box.hi[a], level.bucket);
        }
        for (int32_t z = lo[2]; z <= hi[2]; ++z)
          for (int32_t y = lo[1]; y <= hi[1]; ++y)
            for (int32_t x = lo[0]; x <= hi[0]; ++x) level.buckets[key(x, y, z)].push_back(p);
      }
    }
  }

  // The last patches found on each level, most recent first: neighbouring ghost cells mostly
  // lie in the same few patches, and patches of one level are disjoint, so checking them first
  // gives the same answer as the bucket search, faster.
  static constexpr int kHintPatches = 4;
  using Hint = std::vector<std::array<int32_t, kHintPatches>>;
  Hint make_hint() const {
    std::array<int32_t, kHintPatches> none;
    none.fill(-1);
    return Hint(levels_.size(), none);
  }

  // The patch of `level` holding cell `idx`, or -1.
  int32_t patch_at(int32_t level, const int32_t idx[3], Hint& hint) const {
    std::array<int32_t, kHintPatches>& recent = hint[static_cast<size_t>(level)];
    for (int i = 0; i < kHintPatches && recent[i] >= 0; ++i) {
      if (box_holds(amr_.patches[static_cast<size_t>(recent[i])].box, idx)) {
        std::rotate(recent.begin(), recent.begin() + i, recent.begin() + i + 1);
        return recent[0];
      }
    }
    const int32_t p = find_patch(level, idx);
    if (p >= 0) {
      std::rotate(recent.begin(), recent.end() - 1, recent.end());
      recent[0] = p;
    }
    return p;
  }

  int32_t find_patch(int32_t level, const int32_t idx[3]) const {
    const Level& l = levels_[static_cast<size_t>(level)];
    const auto it = l.buckets.find(
        key(floor_div(idx[0], l.bucket), floor_div(idx[1], l.bucket), floor_div(idx[2], l.bucket)));
    if (it == l.buckets.end()) return -1;
    for (int32_t p : it->second)
      if (box_holds(amr_.patches[static_cast<size_t>(p)].box, idx)) return p;
    return -1;
  }

  double patch_value(int32_t p, const int32_t idx[3]) const {
    const IndexBox& box = amr_.patches[static_cast<size_t>(p)].box;
    const auto dims = box.cell_dims();
    const int64_t i = idx[0] - box.lo[0];
    const int64_t j = idx[1] - box.lo[1];
    const int64_t k = idx[2] - box.lo[2];
    return data_[static_cast<size_t>(p)][i + dims[0] * (j + int64_t(dims[1]) * k)];
  }

  double value(int32_t level, const int32_t in[3], Hint& hint) const {
    const Level& l = levels_[static_cast<size_t>(level)];
    int32_t idx[3];
    for (int a = 0; a < 3; ++a) idx[a] = std::clamp(in[a], l.domain.lo[a], l.domain.hi[a]);
    const int32_t p = patch_at(level, idx, hint);
    if (p >= 0) return patch_value(p, idx);
    if (level > 0) {
      // The fine cell's centre in the coarser level's index space (cell centres at i + 0.5).
      const int32_t r = amr_.refinement_ratios[static_cast<size_t>(level - 1)];
      double centre[3];
      for (int a = 0; a < 3; ++a) centre[a] = (idx[a] + 0.5) / r;
      return interpolate(level - 1, centre, hint);
    }
    return nearest_level0(idx);
  }

 private:
  struct Level {
    std::vector<int32_t> patches;
    int32_t bucket = 1;
    IndexBox domain;
    std::unordered_map<int64_t, std::vector<int32_t>> buckets;
  };

  static int64_t key(int32_t x, int32_t y, int32_t z) {
    // 21 bits per axis (offset so that negative buckets fit): ample for bucket counts.
    const auto u = [](int32_t v) { return static_cast<int64_t>(v + (1 << 20)) & 0x1fffff; };
    return u(x) | (u(y) << 21) | (u(z) << 42);
  }

  double interpolate(int32_t level, const double centre[3], Hint& hint) const {
    int32_t base[3];
    double t[3];
    for (int a = 0; a < 3; ++a) {
      const double u = centre[a] - 0.5;
      base[a] = static_cast<int32_t>(std::floor(u));
      t[a] = u - base[a];
    }
    // Mostly the eight corners (clamped to the domain, as value() clamps them) lie in one patch:
    // then they are read from it directly. Patches of a level are disjoint, so this is the
    // value value() finds, only without eight lookups.
    const Level& l = levels_[static_cast<size_t>(level)];
    int32_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::clamp(base[a], l.domain.lo[a], l.domain.hi[a]);
      hi[a] = std::clamp(base[a] + 1, l.domain.lo[a], l.domain.hi[a]);
    }
    const int32_t p = patch_at(level, lo, hint);
    const bool one_patch = p >= 0 && box_holds(amr_.patches[static_cast<size_t>(p)].box, hi);
    double sum = 0.0;
    for (int corner = 0; corner < 8; ++corner) {
      double w = 1.0;
      int32_t idx[3];
      for (int a = 0; a < 3; ++a) {
        const int bit = (corner >> a) & 1;
        idx[a] = bit ? hi[a] : lo[a];
        w *= bit ? t[a] : 1.0 - t[a];
      }
      if (w != 0.0) sum += w * (one_patch ? patch_value(p, idx) : value(level, idx, hint));
    }
    return sum;
  }

  // A hole in level 0 (inside its bounding box, outside every patch): the closest cell of
  // any level-0 patch.
  double nearest_level0(const int32_t idx[3]) const {
    double best = std::numeric_limits<double>::infinity();
    double result = 0.0;
    for (int32_t p : levels_[0].patches) {
      const IndexBox& box = amr_.patches[static_cast<size_t>(p)].box;
      int32_t c[3];
      double d2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        c[a] = std::clamp(idx[a], box.lo[a], box.hi[a]);
        d2 += double(c[a] - idx[a]) * (c[a] - idx[a]);
      }
      if (d2 < best) {
        best = d2;
        result = patch_value(p, c);
      }
    }
    return result;
  }

  const AmrHierarchy& amr_;
  const std::vector<const float*>& data_;
  std::vector<Level> levels_;
};

uint64_t sample_count(const AmrPatchView& view) {
  return uint64_t(std::max(view.dims[0], 0)) * uint64_t(std::max(view.dims[1], 0)) *
         uint64_t(std::max(view.dims[2], 0));
}

}  // namespace

std::vector<AmrPatchView> layout_patches(const AmrHierarchy& amr, Association association) {
  std::vector<AmrPatchView> layout(amr.patches.size());
  uint64_t offset = 0;
  for (size_t p = 0; p < amr.patches.size(); ++p) {
    const AmrPatch& patch = amr.patches[p];
    AmrPatchView& view = layout[p];
    const Vec3d h = amr.level_spacing(patch.level);
    const Box3d bounds = amr.patch_bounds(patch);
    view.bounds.lo = Vec3f(bounds.lo);
    view.bounds.hi = Vec3f(bounds.hi);
    view.spacing = Vec3f(h);
    view.level = patch.level;
    view.sample_offset = offset;
    const auto cells = patch.box.cell_dims();
    const bool empty = patch.box.empty();
    if (association == Association::cell) {
      // Cell centres, one ghost layer: sample 1 is the first own cell's centre.
      view.origin = Vec3f(bounds.lo - h * 0.5);
      for (int a = 0; a < 3; ++a) view.dims[a] = empty ? 0 : cells[static_cast<size_t>(a)] + 2;
    } else {
      // Nodes: neighbouring patches share their boundary nodes, so no ghost layer is needed.
      view.origin = Vec3f(bounds.lo);
      for (int a = 0; a < 3; ++a) view.dims[a] = empty ? 0 : cells[static_cast<size_t>(a)] + 1;
    }
    offset += sample_count(view);
  }
  return layout;
}

std::vector<float> gather_patch_samples(const AmrHierarchy& amr,
                                        const std::vector<AmrPatchView>& layout,
                                        const std::string& field) {
  HV_CHECK(layout.size() == amr.patches.size());
  if (amr.patches.empty()) return {};
  // The association follows the first patch's array; every patch must agree with it and
  // with the layout's sample counts.
  std::vector<const float*> data(amr.patches.size(), nullptr);
  Association association = Association::cell;
  for (size_t p = 0; p < amr.patches.size(); ++p) {
    const AmrPatch& patch = amr.patches[p];
    const DataArray* array = find_array(patch.arrays, field);
    if (!array)
      fail(ExitCode::invalid_input, "AMR patch {} (level {}): no array '{}'", p, patch.level,
           field);
    if (p == 0) association = array->association;
    if (array->association != association)
      fail(ExitCode::invalid_input,
           "AMR patch {} (level {}): array '{}' is {} data but patch 0 holds {} data", p,
           patch.level, field, association_name(array->association), association_name(association));
    if (array->components != 1)
      fail(ExitCode::invalid_input,
           "AMR patch {} (level {}): array '{}' has {} components; a scalar is needed", p,
           patch.level, field, array->components);
    const int64_t expected = patch.expected_tuples(association);
    if (static_cast<int64_t>(array->values.size()) != expected)
      fail(ExitCode::invalid_input, "AMR patch {} (level {}): array '{}' has {} values, not {}", p,
           patch.level, field, array->values.size(), expected);
    const int extra = association == Association::cell ? 2 : 1;
    const auto cells = patch.box.cell_dims();
    for (int a = 0; a < 3 && !patch.box.empty(); ++a)
      HV_CHECK_MSG(layout[p].dims[a] == cells[static_cast<size_t>(a)] + extra,
                   "patch {}: the layout was made for {} data, the field '{}' is {} data", p,
                   association == Association::cell ? "point" : "cell", field,
                   association_name(association));
    data[p] = array->values.data();
  }

  const uint64_t total =
      layout.empty() ? 0 : layout.back().sample_offset + sample_count(layout.back());
  std::vector<float> samples(total);

  if (association == Association::point) {
    for (size_t p = 0; p < amr.patches.size(); ++p)
      std::copy(data[p], data[p] + sample_count(layout[p]),
                samples.begin() + static_cast<int64_t>(layout[p].sample_offset));
    return samples;
  }

  const CellLookup lookup(amr, data);
  parallel_for(0, static_cast<int64_t>(amr.patches.size()), [&](int64_t pi) {
    const auto p = static_cast<size_t>(pi);
    const AmrPatch& patch = amr.patches[p];
    const AmrPatchView& view = layout[p];
    const int32_t cells[3] = {view.dims[0] - 2, view.dims[1] - 2, view.dims[2] - 2};
    float* out = samples.data() + view.sample_offset;
    CellLookup::Hint hint = lookup.make_hint();
    for (int32_t k = 0; k < view.dims[2]; ++k)
      for (int32_t j = 0; j < view.dims[1]; ++j)
        for (int32_t i = 0; i < view.dims[0]; ++i) {
          const int64_t slot = i + int64_t(view.dims[0]) * (j + int64_t(view.dims[1]) * k);
          const bool ghost =
              i == 0 || j == 0 || k == 0 || i > cells[0] || j > cells[1] || k > cells[2];
          const int32_t idx[3] = {patch.box.lo[0] + i - 1, patch.box.lo[1] + j - 1,
                                  patch.box.lo[2] + k - 1};
          if (!ghost) {
            out[slot] =
                data[p][(i - 1) + int64_t(cells[0]) * ((j - 1) + int64_t(cells[1]) * (k - 1))];
            continue;
          }
          out[slot] = static_cast<float>(lookup.value(patch.level, idx, hint));
        }
  });
  return samples;
}

}  // namespace hv
