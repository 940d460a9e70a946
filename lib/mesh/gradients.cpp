#include "mesh/gradients.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"

namespace hv {

namespace {

// A fit is trusted when the normal matrix of the unit edge directions is well conditioned:
// det / (trace / 3)^3 is 1 for an isotropic neighbourhood and 0 for a planar one.
constexpr double kMinIsotropy = 1e-3;
// The one-ring must hold at least this many usable neighbours (3 determine a plane only
// barely; one more guards against noise).
constexpr int kMinNeighbours = 4;

struct Fit {
  double a[6] = {0, 0, 0, 0, 0, 0};  // symmetric normal matrix: xx, xy, xz, yy, yz, zz
  double b[3] = {0, 0, 0};
  int count = 0;

  void add(const Vec3d& d, double df) {
    const double len2 = dot(d, d);
    if (!(len2 > 0.0)) return;
    // Weight 1/|d|^2: the rows become unit directions, so near and far neighbours count
    // alike in the conditioning test and closer neighbours dominate the fit.
    const double w = 1.0 / len2;
    a[0] += w * d.x * d.x;
    a[1] += w * d.x * d.y;
    a[2] += w * d.x * d.z;
    a[3] += w * d.y * d.y;
    a[4] += w * d.y * d.z;
    a[5] += w * d.z * d.z;
    b[0] += w * d.x * df;
    b[1] += w * d.y * df;
    b[2] += w * d.z * df;
    ++count;
  }

  // Solves A g = b by Cramer's rule (3x3, double); false when badly conditioned.
  bool solve(Vec3d& g) const {
    if (count < kMinNeighbours) return false;
    const double xx = a[0], xy = a[1], xz = a[2], yy = a[3], yz = a[4], zz = a[5];
    const double c00 = yy * zz - yz * yz;
    const double c01 = xz * yz - xy * zz;
    const double c02 = xy * yz - xz * yy;
    const double det = xx * c00 + xy * c01 + xz * c02;
    const double trace = xx + yy + zz;
    if (!(trace > 0.0)) return false;
    const double scale = trace / 3.0;
    if (!(det > kMinIsotropy * scale * scale * scale)) return false;
    const double c11 = xx * zz - xz * xz;
    const double c12 = xy * xz - xx * yz;
    const double c22 = xx * yy - xy * xy;
    g.x = (c00 * b[0] + c01 * b[1] + c02 * b[2]) / det;
    g.y = (c01 * b[0] + c11 * b[1] + c12 * b[2]) / det;
    g.z = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det;
    return is_finite(g);
  }
};

}  // namespace

// Each tetrahedron writes its other three vertices into each vertex's bucket (a counting
// sort with one atomic per tetrahedron corner); each bucket is then sorted and deduplicated in
// place and the unique runs are compacted into the CSR.
VertexAdjacency build_vertex_adjacency(const std::vector<Tet>& tets, uint64_t vertex_count) {
  const auto tet_count = static_cast<int64_t>(tets.size());
  for (const Tet& t : tets)
    for (int32_t v : t.v)
      HV_CHECK_MSG(v >= 0 && static_cast<uint64_t>(v) < vertex_count,
                   "tetrahedron vertex {} outside [0, {})", v, vertex_count);

  std::vector<std::atomic<int64_t>> fill(vertex_count);
  for (auto& f : fill) f.store(0, std::memory_order_relaxed);
  parallel_for(
      0, tet_count,
      [&](int64_t t) {
        for (int32_t v : tets[static_cast<size_t>(t)].v)
          fill[static_cast<size_t>(v)].fetch_add(3, std::memory_order_relaxed);
      },
      4096);
  std::vector<int64_t> start(vertex_count + 1, 0);
  for (uint64_t v = 0; v < vertex_count; ++v) {
    start[v + 1] = start[v] + fill[v].load(std::memory_order_relaxed);
    fill[v].store(start[v], std::memory_order_relaxed);
  }
  std::vector<int32_t> all(static_cast<size_t>(start[vertex_count]));
  parallel_for(
      0, tet_count,
      [&](int64_t t) {
        const Tet& tet = tets[static_cast<size_t>(t)];
        for (int i = 0; i < 4; ++i) {
          const auto v = static_cast<size_t>(tet.v[i]);
          auto slot = static_cast<size_t>(fill[v].fetch_add(3, std::memory_order_relaxed));
          for (int j = 0; j < 4; ++j)
            if (j != i) all[slot++] = tet.v[j];
        }
      },
      4096);
  fill.clear();
  fill.shrink_to_fit();

  // Sorted, unique neighbours per vertex (a repeated vertex in a degenerate tetrahedron would
  // name the vertex itself: dropped).
  std::vector<int64_t> unique_count(vertex_count, 0);
  parallel_for(
      0, static_cast<int64_t>(vertex_count),
      [&](int64_t v) {
        auto first = all.begin() + start[static_cast<size_t>(v)];
        auto last = all.begin() + start[static_cast<size_t>(v) + 1];
        std::sort(first, last);
        last = std::unique(first, last);
        last = std::remove(first, last, static_cast<int32_t>(v));
        unique_count[static_cast<size_t>(v)] = last - first;
      },
      1024);

  VertexAdjacency adjacency;
  adjacency.offsets.assign(vertex_count + 1, 0);
  for (uint64_t v = 0; v < vertex_count; ++v)
    adjacency.offsets[v + 1] = adjacency.offsets[v] + unique_count[v];
  adjacency.ids.resize(static_cast<size_t>(adjacency.offsets[vertex_count]));
  parallel_for(
      0, static_cast<int64_t>(vertex_count),
      [&](int64_t v) {
        const auto from = all.begin() + start[static_cast<size_t>(v)];
        std::copy(from, from + unique_count[static_cast<size_t>(v)],
                  adjacency.ids.begin() + adjacency.offsets[static_cast<size_t>(v)]);
      },
      1024);
  return adjacency;
}

std::vector<Vec3f> vertex_gradients(const std::vector<Vec3d>& points,
                                    const VertexAdjacency& adjacency,
                                    const std::vector<float>& values, GradientStats* stats) {
  const uint64_t vertex_count = points.size();
  HV_CHECK(values.size() == vertex_count);
  HV_CHECK(adjacency.offsets.size() == vertex_count + 1);
  std::vector<Vec3f> gradients(vertex_count);
  std::vector<uint8_t> fell_back(vertex_count, 0);
  std::atomic<uint64_t> widened{0};
  std::atomic<uint64_t> fallbacks{0};
  const auto& off = adjacency.offsets;
  const auto& ids = adjacency.ids;

  parallel_for(
      0, static_cast<int64_t>(vertex_count),
      [&](int64_t vi) {
        const auto v = static_cast<size_t>(vi);
        const double fv = values[v];
        Vec3d g;
        if (std::isfinite(fv)) {
          Fit fit;
          for (int64_t i = off[v]; i < off[v + 1]; ++i) {
            const auto w = static_cast<size_t>(ids[static_cast<size_t>(i)]);
            if (std::isfinite(values[w])) fit.add(points[w] - points[v], values[w] - fv);
          }
          bool ok = fit.solve(g);
          if (!ok) {
            // Second ring: the neighbours' neighbours join the fit (the first ring is already
            // in it; repeats only reweight, they never break exactness).
            for (int64_t i = off[v]; i < off[v + 1]; ++i) {
              const auto w = static_cast<size_t>(ids[static_cast<size_t>(i)]);
              for (int64_t k = off[w]; k < off[w + 1]; ++k) {
                const auto x = static_cast<size_t>(ids[static_cast<size_t>(k)]);
                if (x == v || !std::isfinite(values[x])) continue;
                if (std::binary_search(ids.begin() + off[v], ids.begin() + off[v + 1],
                                       static_cast<int32_t>(x)))
                  continue;
                fit.add(points[x] - points[v], values[x] - fv);
              }
            }
            ok = fit.solve(g);
            if (ok) widened.fetch_add(1, std::memory_order_relaxed);
          }
          if (ok) {
            gradients[v] = Vec3f(g);
            return;
          }
        }
        fell_back[v] = 1;
        fallbacks.fetch_add(1, std::memory_order_relaxed);
      },
      512);

  // Fallbacks take the mean of their fitted neighbours' gradients (zero when none).
  parallel_for(
      0, static_cast<int64_t>(vertex_count),
      [&](int64_t vi) {
        const auto v = static_cast<size_t>(vi);
        if (!fell_back[v]) return;
        Vec3d sum;
        int count = 0;
        for (int64_t i = off[v]; i < off[v + 1]; ++i) {
          const auto w = static_cast<size_t>(ids[static_cast<size_t>(i)]);
          if (fell_back[w]) continue;
          sum += Vec3d(gradients[w]);
          ++count;
        }
        gradients[v] = count > 0 ? Vec3f(sum / static_cast<double>(count)) : Vec3f();
      },
      512);

  if (stats) {
    stats->widened += widened.load();
    stats->fallbacks += fallbacks.load();
  }
  return gradients;
}

}  // namespace hv
