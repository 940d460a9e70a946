#include "synth/amr_regrid.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "core/parallel.h"

namespace hv {

namespace {

int64_t flat_index(const IndexBox& region, int32_t i, int32_t j, int32_t k) {
  const auto d = region.cell_dims();
  return (int64_t(k - region.lo[2]) * d[1] + (j - region.lo[1])) * d[0] + (i - region.lo[0]);
}

// Flag counts per slab of `box` along each axis (Berger-Rigoutsos signatures).
struct Signatures {
  std::array<std::vector<int64_t>, 3> sig;
  int64_t total = 0;
};

Signatures signatures(const std::vector<uint8_t>& flags, const IndexBox& region,
                      const IndexBox& box) {
  Signatures s;
  const auto d = box.cell_dims();
  for (int a = 0; a < 3; ++a) s.sig[a].assign(static_cast<size_t>(d[a]), 0);
  for (int32_t k = box.lo[2]; k <= box.hi[2]; ++k)
    for (int32_t j = box.lo[1]; j <= box.hi[1]; ++j) {
      const uint8_t* row = flags.data() + flat_index(region, box.lo[0], j, k);
      for (int32_t i = 0; i < d[0]; ++i)
        if (row[i]) {
          ++s.sig[0][static_cast<size_t>(i)];
          ++s.sig[1][static_cast<size_t>(j - box.lo[1])];
          ++s.sig[2][static_cast<size_t>(k - box.lo[2])];
          ++s.total;
        }
    }
  return s;
}

void cluster(const std::vector<uint8_t>& flags, const IndexBox& region, IndexBox box,
             double efficiency, int min_side, std::vector<IndexBox>& out) {
  Signatures s = signatures(flags, region, box);
  if (s.total == 0) return;
  // Shrink to the flags' bounding box.
  for (int a = 0; a < 3; ++a) {
    int32_t first = 0, last = static_cast<int32_t>(s.sig[a].size()) - 1;
    while (s.sig[a][static_cast<size_t>(first)] == 0) ++first;
    while (s.sig[a][static_cast<size_t>(last)] == 0) --last;
    s.sig[a] = std::vector<int64_t>(s.sig[a].begin() + first, s.sig[a].begin() + last + 1);
    box.hi[a] = box.lo[a] + last;
    box.lo[a] += first;
  }
  const auto d = box.cell_dims();
  if (static_cast<double>(s.total) >= efficiency * static_cast<double>(box.cell_count()) ||
      (d[0] <= min_side && d[1] <= min_side && d[2] <= min_side)) {
    out.push_back(box);
    return;
  }
  int axis = -1;
  int32_t cut = 0;  // the first index of the upper part
  // 1. A hole: a slab without flags, the one nearest the middle of the longest axis.
  int32_t best_distance = INT32_MAX;
  for (int a = 0; a < 3; ++a)
    for (int32_t i = min_side; i + min_side <= d[a]; ++i)
      if (s.sig[a][static_cast<size_t>(i)] == 0) {
        const int32_t distance = std::abs(2 * i - d[a]);
        if (distance < best_distance) {
          best_distance = distance;
          axis = a;
          cut = i;
        }
      }
  // 2. The strongest inflection of the signature (a zero crossing of its Laplacian).
  if (axis < 0) {
    int64_t best_jump = 0;
    for (int a = 0; a < 3; ++a) {
      const auto& g = s.sig[a];
      auto laplacian = [&](int32_t i) {
        return g[static_cast<size_t>(i - 1)] - 2 * g[static_cast<size_t>(i)] +
               g[static_cast<size_t>(i + 1)];
      };
      for (int32_t i = std::max(min_side, 2); i + min_side <= d[a] && i + 1 < d[a]; ++i) {
        const int64_t left = laplacian(i - 1), right = laplacian(i);
        if ((left < 0) == (right < 0)) continue;
        const int64_t jump = std::abs(right - left);
        if (jump > best_jump) {
          best_jump = jump;
          axis = a;
          cut = i;
        }
      }
    }
  }
  // 3. Bisect the longest axis.
  if (axis < 0) {
    axis = static_cast<int>(std::max_element(d.begin(), d.end()) - d.begin());
    if (d[axis] < 2 * min_side) {
      out.push_back(box);
      return;
    }
    cut = d[axis] / 2;
  }
  IndexBox lower = box, upper = box;
  lower.hi[axis] = box.lo[axis] + cut - 1;
  upper.lo[axis] = box.lo[axis] + cut;
  cluster(flags, region, lower, efficiency, min_side, out);
  cluster(flags, region, upper, efficiency, min_side, out);
}

// Samples the field at the cell centres of `patch`.
void sample_patch(AmrPatch& patch, const AmrHierarchy& amr, const TurbineField& field,
                  double time) {
  const Vec3d h = amr.level_spacing(patch.level);
  const auto d = patch.box.cell_dims();
  const int64_t n = patch.box.cell_count();
  DataArray velocity{"velocity", Association::cell, 3, std::vector<float>(3 * n)};
  DataArray vorticity{"vorticity_magnitude", Association::cell, 1, std::vector<float>(n)};
  DataArray pressure{"pressure", Association::cell, 1, std::vector<float>(n)};
  parallel_for(
      0, int64_t(d[1]) * d[2],
      [&](int64_t row) {
        const int32_t j = static_cast<int32_t>(row % d[1]), k = static_cast<int32_t>(row / d[1]);
        for (int32_t i = 0; i < d[0]; ++i) {
          const Vec3d x = amr.origin + Vec3d(patch.box.lo[0] + i + 0.5, patch.box.lo[1] + j + 0.5,
                                             patch.box.lo[2] + k + 0.5) *
                                           h;
          const FlowSample s = field.sample(x, time);
          const int64_t t = row * d[0] + i;
          velocity.values[3 * t] = s.velocity.x;
          velocity.values[3 * t + 1] = s.velocity.y;
          velocity.values[3 * t + 2] = s.velocity.z;
          vorticity.values[t] = s.vorticity;
          pressure.values[t] = s.pressure;
        }
      },
      1);
  patch.arrays = {std::move(velocity), std::move(vorticity), std::move(pressure)};
}

// Flags the cells of `patch` (into the region's bitmap) whose velocity, as a grid of this
// level's spacing carries it, has an undivided second difference above `threshold` along some
// axis: large where a feature is about one cell wide (a vortex core, a boundary layer), small
// on smooth large-scale flow, so each level refines only what it cannot yet resolve.
void flag_patch(const AmrPatch& patch, const AmrHierarchy& amr, const TurbineField& field,
                double time, double threshold, const IndexBox& region,
                std::vector<uint8_t>& flags) {
  const Vec3d h = amr.level_spacing(patch.level);
  const double resolution = std::max({h.x, h.y, h.z});
  const auto d = patch.box.cell_dims();
  // Samples on the box grown by one cell, so every cell has both neighbours on every axis.
  const int32_t gx = d[0] + 2, gy = d[1] + 2, gz = d[2] + 2;
  std::vector<Vec3f> u(static_cast<size_t>(gx) * gy * gz);
  parallel_for(0, int64_t(gy) * gz, [&](int64_t row) {
    const int32_t j = static_cast<int32_t>(row % gy), k = static_cast<int32_t>(row / gy);
    for (int32_t i = 0; i < gx; ++i) {
      const Vec3d x = amr.origin + Vec3d(patch.box.lo[0] + i - 0.5, patch.box.lo[1] + j - 0.5,
                                         patch.box.lo[2] + k - 0.5) *
                                       h;
      u[static_cast<size_t>(row * gx + i)] = field.sample(x, time, resolution).velocity;
    }
  });
  const int64_t stride[3] = {1, gx, int64_t(gx) * gy};
  const float limit = static_cast<float>(threshold);
  parallel_for(0, int64_t(d[1]) * d[2], [&](int64_t row) {
    const int32_t j = static_cast<int32_t>(row % d[1]), k = static_cast<int32_t>(row / d[1]);
    for (int32_t i = 0; i < d[0]; ++i) {
      const int64_t centre = (int64_t(k + 1) * gy + (j + 1)) * gx + (i + 1);
      float curvature = 0;
      for (int a = 0; a < 3; ++a) {
        const Vec3f second = u[static_cast<size_t>(centre + stride[a])] -
                             u[static_cast<size_t>(centre)] * 2.0f +
                             u[static_cast<size_t>(centre - stride[a])];
        curvature = std::max(curvature, length(second));
      }
      if (curvature > limit)
        flags[static_cast<size_t>(
            flat_index(region, patch.box.lo[0] + i, patch.box.lo[1] + j, patch.box.lo[2] + k))] = 1;
    }
  });
}

// Grows the flags by `buffer` cells in every direction (a box dilation, separably).
void dilate(std::vector<uint8_t>& flags, const IndexBox& region, int buffer) {
  const auto d = region.cell_dims();
  const int64_t stride[3] = {1, d[0], int64_t(d[0]) * d[1]};
  for (int a = 0; a < 3; ++a) {
    std::vector<uint8_t> grown(flags.size(), 0);
    parallel_for(
        0, int64_t(flags.size()),
        [&](int64_t t) {
          if (!flags[static_cast<size_t>(t)]) return;
          const int64_t coord = (t / stride[a]) % d[a];
          for (int64_t o = std::max<int64_t>(coord - buffer, 0);
               o <= std::min<int64_t>(coord + buffer, d[a] - 1); ++o)
            grown[static_cast<size_t>(t + (o - coord) * stride[a])] = 1;
        },
        4096);
    flags.swap(grown);
  }
}

}  // namespace

std::vector<IndexBox> cluster_flags(const std::vector<uint8_t>& flags, const IndexBox& region,
                                    double efficiency, int min_side) {
  HV_CHECK(static_cast<int64_t>(flags.size()) == region.cell_count());
  std::vector<IndexBox> out;
  cluster(flags, region, region, efficiency, std::max(min_side, 1), out);
  return out;
}

std::vector<IndexBox> split_box(const IndexBox& box, int max_side) {
  const auto d = box.cell_dims();
  int parts[3];
  for (int a = 0; a < 3; ++a) parts[a] = (d[a] + max_side - 1) / max_side;
  std::vector<IndexBox> out;
  for (int pk = 0; pk < parts[2]; ++pk)
    for (int pj = 0; pj < parts[1]; ++pj)
      for (int pi = 0; pi < parts[0]; ++pi) {
        const int p[3] = {pi, pj, pk};
        IndexBox piece;
        for (int a = 0; a < 3; ++a) {
          piece.lo[a] = box.lo[a] + static_cast<int32_t>(int64_t(d[a]) * p[a] / parts[a]);
          piece.hi[a] = box.lo[a] + static_cast<int32_t>(int64_t(d[a]) * (p[a] + 1) / parts[a]) - 1;
        }
        out.push_back(piece);
      }
  return out;
}

AmrHierarchy build_amr(const RegridOptions& options, const TurbineField& field, double time) {
  constexpr int kRatio = 2;
  AmrHierarchy amr;
  amr.origin = options.origin;
  amr.spacing = options.spacing;
  amr.refinement_ratios.assign(static_cast<size_t>(std::max(options.levels - 1, 0)), kRatio);
  IndexBox domain;
  for (int a = 0; a < 3; ++a) domain.hi[a] = options.level0_cells[static_cast<size_t>(a)] - 1;
  std::vector<IndexBox> boxes = split_box(domain, options.max_patch_side);
  for (int level = 0; level < options.levels && !boxes.empty(); ++level) {
    const size_t first = amr.patches.size();
    for (const IndexBox& box : boxes) {
      AmrPatch patch;
      patch.level = level;
      patch.box = box;
      amr.patches.push_back(std::move(patch));
    }
    parallel_for(
        static_cast<int64_t>(first), static_cast<int64_t>(amr.patches.size()),
        [&](int64_t p) { sample_patch(amr.patches[static_cast<size_t>(p)], amr, field, time); });
    if (level + 1 == options.levels) break;

    IndexBox region = boxes.front();
    for (const IndexBox& b : boxes)
      for (int a = 0; a < 3; ++a) {
        region.lo[a] = std::min(region.lo[a], b.lo[a]);
        region.hi[a] = std::max(region.hi[a], b.hi[a]);
      }
    std::vector<uint8_t> flags(static_cast<size_t>(region.cell_count()), 0);
    parallel_for(static_cast<int64_t>(first), static_cast<int64_t>(amr.patches.size()),
                 [&](int64_t p) {
                   flag_patch(amr.patches[static_cast<size_t>(p)], amr, field, time,
                              options.threshold, region, flags);
                 });
    const int64_t flagged = std::count(flags.begin(), flags.end(), uint8_t(1));
    dilate(flags, region, options.buffer);
    spdlog::debug("AMR level {}: {} of {} cells flagged, {} with the buffer", level, flagged,
                  flags.size(), std::count(flags.begin(), flags.end(), uint8_t(1)));
    const std::vector<IndexBox> clusters =
        cluster_flags(flags, region, options.efficiency, options.min_side);
    // Clip to this level's patches (proper nesting), cut to size, refine.
    std::vector<IndexBox> next;
    for (const IndexBox& c : clusters)
      for (const IndexBox& parent : boxes) {
        const IndexBox piece = c.intersect(parent);
        if (piece.empty()) continue;
        for (const IndexBox& part : split_box(piece, std::max(options.max_patch_side / kRatio, 1)))
          next.push_back(part.refined(kRatio));
      }
    boxes = std::move(next);
  }
  amr.refinement_ratios.resize(static_cast<size_t>(std::max(amr.level_count() - 1, 0)));
  return amr;
}

}  // namespace hv
