#include "store/store_delta.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <tbb/parallel_sort.h>

#include "core/error.h"
#include "core/parallel.h"

namespace hv {

namespace {

// A fixed run of int32 ids (tets: 4, boundary triangles: 3 + tet) and where it was.
struct IdsKey {
  int32_t ids[4];
  uint32_t index;
};
bool key_less(const IdsKey& a, const IdsKey& b) {
  for (int i = 0; i < 4; ++i) {
    if (a.ids[i] != b.ids[i]) return a.ids[i] < b.ids[i];
  }
  return a.index < b.index;
}
bool same_ids(const IdsKey& a, const IdsKey& b) {
  return std::memcmp(a.ids, b.ids, sizeof a.ids) == 0;
}
IdsKey key_of(const Tet& t, size_t i) {
  return {{t.v[0], t.v[1], t.v[2], t.v[3]}, static_cast<uint32_t>(i)};
}
IdsKey key_of(const BoundaryTriangle& b, size_t i) {
  return {{b.v[0], b.v[1], b.v[2], b.tet}, static_cast<uint32_t>(i)};
}

// Keys of items[k] for the k in `which`, sorted.
template <typename T>
std::vector<IdsKey> sorted_keys(const std::vector<T>& items, const std::vector<uint32_t>& which) {
  std::vector<IdsKey> keys(which.size());
  parallel_for(0, int64_t(which.size()),
               [&](int64_t k) { keys[k] = key_of(items[which[k]], which[k]); });
  tbb::parallel_sort(keys.begin(), keys.end(), key_less);
  return keys;
}

// For each step element the index of an equal base element, -1 if none, each base element
// matched once (valid meshes have no repeats, so the matching is then unique).
//
// Steps mostly keep the base's order: an unchanged block, a block that lost elements
// (blanked cells), or one in canonical order (base order, then new elements). A walk through
// the base in order matches the longest such prefix of the step; the rest of the step is
// matched against the base elements the walk left by sorting both and merging (several times
// faster than hashing millions of elements, and parallel).
template <typename T>
std::vector<int64_t> match(const std::vector<T>& base, const std::vector<T>& step) {
  HV_CHECK(base.size() < (1ull << 32) && step.size() < (1ull << 32));
  std::vector<int64_t> step_to_base(step.size(), -1);
  if (base.size() == step.size() &&
      std::memcmp(base.data(), step.data(), base.size() * sizeof(T)) == 0) {
    for (size_t i = 0; i < step.size(); ++i) step_to_base[i] = int64_t(i);
    return step_to_base;
  }
  std::vector<uint8_t> taken(base.size(), 0);
  size_t j = 0;
  for (size_t i = 0; j < step.size(); ++j, ++i) {
    while (i < base.size() && std::memcmp(&base[i], &step[j], sizeof(T)) != 0) ++i;
    if (i == base.size()) break;
    step_to_base[j] = int64_t(i);
    taken[i] = 1;
  }
  if (j == step.size()) return step_to_base;

  std::vector<uint32_t> base_left, step_left;
  for (size_t i = 0; i < base.size(); ++i)
    if (!taken[i]) base_left.push_back(static_cast<uint32_t>(i));
  for (size_t k = j; k < step.size(); ++k) step_left.push_back(static_cast<uint32_t>(k));
  const std::vector<IdsKey> a = sorted_keys(base, base_left), b = sorted_keys(step, step_left);
  size_t ia = 0, ib = 0;
  while (ia < a.size() && ib < b.size()) {
    if (same_ids(a[ia], b[ib])) {
      step_to_base[b[ib].index] = a[ia].index;
      const IdsKey& k = a[ia];
      while (ia < a.size() && same_ids(a[ia], k)) ++ia;
      while (ib < b.size() && same_ids(b[ib], k)) ++ib;
    } else if (key_less(a[ia], b[ib])) {
      ++ia;
    } else {
      ++ib;
    }
  }
  return step_to_base;
}

std::vector<uint32_t> canonical_order(const std::vector<int64_t>& step_to_base) {
  std::vector<uint32_t> matched, rest;
  for (size_t i = 0; i < step_to_base.size(); ++i) {
    (step_to_base[i] >= 0 ? matched : rest).push_back(static_cast<uint32_t>(i));
  }
  std::sort(matched.begin(), matched.end(),
            [&](uint32_t a, uint32_t b) { return step_to_base[a] < step_to_base[b]; });
  matched.insert(matched.end(), rest.begin(), rest.end());
  return matched;
}

// Length of the prefix of `step_to_base` with strictly increasing base indices.
size_t increasing_prefix(const std::vector<int64_t>& step_to_base) {
  int64_t last = -1;
  size_t k = 0;
  while (k < step_to_base.size() && step_to_base[k] > last) last = step_to_base[k++];
  return k;
}

// Base elements not among step_to_base[0..kept), sorted.
std::vector<uint32_t> removed_from(size_t base_size, const std::vector<int64_t>& step_to_base,
                                   size_t kept) {
  std::vector<uint8_t> present(base_size, 0);
  for (size_t i = 0; i < kept; ++i) present[step_to_base[i]] = 1;
  std::vector<uint32_t> removed;
  for (size_t i = 0; i < base_size; ++i) {
    if (!present[i]) removed.push_back(static_cast<uint32_t>(i));
  }
  return removed;
}

// base index -> step index after removing `removed` (sorted), -1 for the removed ones.
std::vector<int32_t> renumbering(size_t base_size, const std::vector<uint32_t>& removed,
                                 const std::string& where, const char* what) {
  std::vector<int32_t> map(base_size, 0);
  uint32_t previous = 0;
  for (size_t i = 0; i < removed.size(); ++i) {
    if (removed[i] >= base_size || (i > 0 && removed[i] <= previous)) {
      fail(ExitCode::corrupt_store, "{}: removed {} list entry {} = {} is out of range or order",
           where, what, i, removed[i]);
    }
    previous = removed[i];
    map[removed[i]] = -1;
  }
  int32_t next = 0;
  for (size_t i = 0; i < base_size; ++i) {
    if (map[i] == 0) map[i] = next++;
  }
  return map;
}

std::vector<BoundaryTriangle> renumbered_boundary(const std::vector<BoundaryTriangle>& boundary,
                                                  const std::vector<int32_t>& tet_map) {
  std::vector<BoundaryTriangle> out = boundary;
  for (BoundaryTriangle& b : out) {
    b.tet = (b.tet >= 0 && size_t(b.tet) < tet_map.size()) ? tet_map[b.tet] : -1;
  }
  return out;
}

// 4x4 symmetric eigenvector of the largest eigenvalue, cyclic Jacobi.
void largest_eigenvector(double a[4][4], double out[4]) {
  double v[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
  for (int sweep = 0; sweep < 64; ++sweep) {
    double off = 0;
    for (int p = 0; p < 4; ++p)
      for (int q = p + 1; q < 4; ++q) off += a[p][q] * a[p][q];
    if (off < 1e-300) break;
    for (int p = 0; p < 4; ++p) {
      for (int q = p + 1; q < 4; ++q) {
        if (std::abs(a[p][q]) < 1e-300) continue;
        const double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        const double t =
            (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < 4; ++k) {  // a = J^T a J
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 4; ++k) {
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < 4; ++k) {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  int best = 0;
  for (int i = 1; i < 4; ++i)
    if (a[i][i] > a[best][best]) best = i;
  for (int k = 0; k < 4; ++k) out[k] = v[k][best];
}

}  // namespace

std::vector<Vec3f> apply_rigid(const RigidTransform& t, const std::vector<Vec3f>& base) {
  std::vector<Vec3f> out(base.size());
  const auto& r = t.rotation;
  for (size_t i = 0; i < base.size(); ++i) {
    const double x = base[i].x, y = base[i].y, z = base[i].z;
    out[i] = Vec3f(static_cast<float>(r[0] * x + r[1] * y + r[2] * z + t.translation[0]),
                   static_cast<float>(r[3] * x + r[4] * y + r[5] * z + t.translation[1]),
                   static_cast<float>(r[6] * x + r[7] * y + r[8] * z + t.translation[2]));
  }
  return out;
}

RigidTransform relative_motion(const DeclaredMotion& base, const DeclaredMotion& step) {
  // p_step = Rs r + ts and p_base = Rb r + tb give p_step = Rs Rb^T (p_base - tb) + ts.
  RigidTransform out;
  const auto& rs = step.rotation;
  const auto& rb = base.rotation;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double sum = 0;
      for (int k = 0; k < 3; ++k) sum += rs[3 * i + k] * rb[3 * j + k];
      out.rotation[3 * i + j] = sum;
    }
  for (int i = 0; i < 3; ++i) {
    double rotated = 0;
    for (int k = 0; k < 3; ++k) rotated += out.rotation[3 * i + k] * base.translation[k];
    out.translation[i] = step.translation[i] - rotated;
  }
  return out;
}

RigidFit fit_rigid(const std::vector<Vec3f>& base, const std::vector<Vec3d>& target) {
  HV_CHECK(base.size() == target.size());
  RigidFit fit;
  if (base.empty()) return fit;
  Vec3d cb, ct;
  for (size_t i = 0; i < base.size(); ++i) {
    cb += Vec3d(base[i]);
    ct += target[i];
  }
  cb = cb / double(base.size());
  ct = ct / double(base.size());
  double s[3][3] = {};  // s[a][b] = sum of base_a * target_b (centred)
  for (size_t i = 0; i < base.size(); ++i) {
    const Vec3d b = Vec3d(base[i]) - cb, t = target[i] - ct;
    for (int p = 0; p < 3; ++p)
      for (int q = 0; q < 3; ++q) s[p][q] += b[p] * t[q];
  }
  double n[4][4] = {
      {s[0][0] + s[1][1] + s[2][2], s[1][2] - s[2][1], s[2][0] - s[0][2], s[0][1] - s[1][0]},
      {s[1][2] - s[2][1], s[0][0] - s[1][1] - s[2][2], s[0][1] + s[1][0], s[2][0] + s[0][2]},
      {s[2][0] - s[0][2], s[0][1] + s[1][0], -s[0][0] + s[1][1] - s[2][2], s[1][2] + s[2][1]},
      {s[0][1] - s[1][0], s[2][0] + s[0][2], s[1][2] + s[2][1], -s[0][0] - s[1][1] + s[2][2]}};
  double q[4];
  largest_eigenvector(n, q);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= norm;
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  auto& r = fit.transform.rotation;
  r = {w * w + x * x - y * y - z * z, 2 * (x * y - w * z),           2 * (x * z + w * y),
       2 * (y * x + w * z),           w * w - x * x + y * y - z * z, 2 * (y * z - w * x),
       2 * (z * x - w * y),           2 * (z * y + w * x),           w * w - x * x - y * y + z * z};
  for (int p = 0; p < 3; ++p) {
    fit.transform.translation[p] =
        ct[p] - (r[3 * p] * cb.x + r[3 * p + 1] * cb.y + r[3 * p + 2] * cb.z);
  }
  for (size_t i = 0; i < base.size(); ++i) {
    const double bx = base[i].x, by = base[i].y, bz = base[i].z;
    Vec3d moved;
    for (int p = 0; p < 3; ++p) {
      moved[p] =
          r[3 * p] * bx + r[3 * p + 1] * by + r[3 * p + 2] * bz + fit.transform.translation[p];
    }
    fit.residual = std::max(fit.residual, length(moved - target[i]));
  }
  return fit;
}

double rigid_tolerance(const std::vector<Vec3d>& points, double relative) {
  Box3d box;
  double largest = 0;
  for (const Vec3d& p : points) {
    box.extend(p);
    largest = std::max({largest, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
  }
  if (points.empty()) return 0.0;
  return relative * std::max(length(box.size()), largest);
}

CanonicalTetOrder canonical_tet_order(const std::vector<Tet>& base_tets,
                                      const std::vector<Tet>& step_tets) {
  const std::vector<int64_t> step_to_base = match(base_tets, step_tets);
  CanonicalTetOrder out;
  out.order = canonical_order(step_to_base);
  out.base_of.resize(out.order.size());
  for (size_t i = 0; i < out.order.size(); ++i) out.base_of[i] = step_to_base[out.order[i]];
  return out;
}

std::vector<uint32_t> canonical_boundary_order(const StepBlock& base,
                                               const std::vector<int64_t>& tet_base_of,
                                               const std::vector<BoundaryTriangle>& step_boundary) {
  std::vector<int32_t> tet_map(base.tets.size(), -1);
  for (size_t i = 0; i < tet_base_of.size(); ++i) {
    if (tet_base_of[i] >= 0) tet_map[tet_base_of[i]] = static_cast<int32_t>(i);
  }
  return canonical_order(match(renumbered_boundary(base.boundary, tet_map), step_boundary));
}

BlockDelta compute_block_delta(const StepBlock& base, const StepBlock& step) {
  BlockDelta d;
  d.vertex_count = step.positions.size();
  d.source_point_count = step.source_point_count;
  const bool same_points = base.positions.size() == step.positions.size();
  if (same_points && std::memcmp(base.positions.data(), step.positions.data(),
                                 step.positions.size() * sizeof(Vec3f)) == 0) {
    d.position_mode = PositionMode::same;
  } else if (same_points && step.position_mode == PositionMode::rigid &&
             apply_rigid(step.transform, base.positions) == step.positions) {
    d.position_mode = PositionMode::rigid;
    d.transform = step.transform;
  } else {
    d.position_mode = PositionMode::explicit_positions;
    d.positions = step.positions;
  }

  auto store_full = [&] {
    d.topology_mode = TopologyMode::full;
    d.tets = step.tets;
    d.neighbors = step.neighbors;
    d.boundary = step.boundary;
  };
  if (!same_points) {
    store_full();
    return d;
  }

  const std::vector<int64_t> tet_match = match(base.tets, step.tets);
  const size_t kept = increasing_prefix(tet_match);
  d.topology_mode = TopologyMode::delta;
  d.removed_tets = removed_from(base.tets.size(), tet_match, kept);
  d.added_tets.assign(step.tets.begin() + static_cast<ptrdiff_t>(kept), step.tets.end());
  const std::vector<int32_t> tet_map = renumbering(base.tets.size(), d.removed_tets, "", "tet");

  for (size_t i = 0; i < step.tets.size(); ++i) {
    for (int f = 0; f < 4; ++f) {
      int32_t initial = -1;
      if (i < kept) {
        const int32_t n = base.neighbors[tet_match[i]].n[f];
        initial = (n >= 0 && size_t(n) < tet_map.size()) ? tet_map[n] : -1;
      }
      if (step.neighbors[i].n[f] != initial) {
        d.neighbor_changes.push_back({int32_t(i), f, step.neighbors[i].n[f]});
      }
    }
  }

  const std::vector<BoundaryTriangle> mapped = renumbered_boundary(base.boundary, tet_map);
  std::vector<int64_t> boundary_match = match(mapped, step.boundary);
  // A base triangle whose tet was removed cannot be kept, even if ids happen to agree.
  for (int64_t& m : boundary_match) {
    if (m >= 0 && mapped[m].tet < 0) m = -1;
  }
  const size_t kept_boundary = increasing_prefix(boundary_match);
  d.removed_boundary = removed_from(base.boundary.size(), boundary_match, kept_boundary);
  d.added_boundary.assign(step.boundary.begin() + static_cast<ptrdiff_t>(kept_boundary),
                          step.boundary.end());

  const uint64_t delta_bytes = d.removed_tets.size() * 4 + d.added_tets.size() * sizeof(Tet) +
                               d.neighbor_changes.size() * sizeof(NeighborChange) +
                               d.removed_boundary.size() * 4 +
                               d.added_boundary.size() * sizeof(BoundaryTriangle);
  const uint64_t full_bytes = step.tets.size() * (sizeof(Tet) + sizeof(TetNeighbors)) +
                              step.boundary.size() * sizeof(BoundaryTriangle);
  if (delta_bytes > full_bytes) {
    d.removed_tets.clear();
    d.added_tets.clear();
    d.neighbor_changes.clear();
    d.removed_boundary.clear();
    d.added_boundary.clear();
    store_full();
  }
  return d;
}

void apply_block_delta(const StepBlock& base, const BlockDelta& d, StepBlock& out,
                       const std::string& where) {
  out.source_point_count = d.source_point_count;
  switch (d.position_mode) {
    case PositionMode::same:
      out.positions = base.positions;
      break;
    case PositionMode::rigid:
      for (double c : d.transform.rotation) {
        if (!std::isfinite(c)) fail(ExitCode::corrupt_store, "{}: non-finite transform", where);
      }
      out.positions = apply_rigid(d.transform, base.positions);
      out.transform = d.transform;
      break;
    case PositionMode::explicit_positions:
      out.positions = d.positions;
      break;
  }
  out.position_mode = d.position_mode;
  if (out.positions.size() != d.vertex_count) {
    fail(ExitCode::corrupt_store, "{}: {} positions where the block has {} vertices", where,
         out.positions.size(), d.vertex_count);
  }
  if (d.source_point_count > d.vertex_count) {
    fail(ExitCode::corrupt_store, "{}: {} source points exceed {} vertices", where,
         d.source_point_count, d.vertex_count);
  }
  if (d.topology_mode == TopologyMode::full) {
    out.tets = d.tets;
    out.neighbors = d.neighbors;
    out.boundary = d.boundary;
    if (out.neighbors.size() != out.tets.size()) {
      fail(ExitCode::corrupt_store, "{}: {} neighbour entries for {} tets", where,
           out.neighbors.size(), out.tets.size());
    }
    return;
  }
  if (base.positions.size() != d.vertex_count) {
    fail(ExitCode::corrupt_store, "{}: topology delta against a base of {} vertices, block has {}",
         where, base.positions.size(), d.vertex_count);
  }
  const std::vector<int32_t> tet_map = renumbering(base.tets.size(), d.removed_tets, where, "tet");
  out.tets.clear();
  out.neighbors.clear();
  out.tets.reserve(base.tets.size() - d.removed_tets.size() + d.added_tets.size());
  for (size_t i = 0; i < base.tets.size(); ++i) {
    if (tet_map[i] < 0) continue;
    out.tets.push_back(base.tets[i]);
    TetNeighbors n = base.neighbors[i];
    for (int32_t& id : n.n) id = (id >= 0 && size_t(id) < tet_map.size()) ? tet_map[id] : -1;
    out.neighbors.push_back(n);
  }
  out.tets.insert(out.tets.end(), d.added_tets.begin(), d.added_tets.end());
  out.neighbors.resize(out.tets.size(), TetNeighbors{{-1, -1, -1, -1}});
  for (size_t i = 0; i < d.neighbor_changes.size(); ++i) {
    const NeighborChange& c = d.neighbor_changes[i];
    if (c.tet < 0 || size_t(c.tet) >= out.tets.size() || c.face < 0 || c.face > 3) {
      fail(ExitCode::corrupt_store, "{}: neighbour change {} names tet {} face {} (of {} tets)",
           where, i, c.tet, c.face, out.tets.size());
    }
    out.neighbors[c.tet].n[c.face] = c.value;
  }
  const std::vector<int32_t> boundary_map =
      renumbering(base.boundary.size(), d.removed_boundary, where, "boundary");
  out.boundary.clear();
  for (size_t i = 0; i < base.boundary.size(); ++i) {
    if (boundary_map[i] < 0) continue;
    BoundaryTriangle b = base.boundary[i];
    b.tet = (b.tet >= 0 && size_t(b.tet) < tet_map.size()) ? tet_map[b.tet] : -1;
    if (b.tet < 0) {
      fail(ExitCode::corrupt_store, "{}: kept boundary triangle {} belongs to a removed tet", where,
           i);
    }
    out.boundary.push_back(b);
  }
  out.boundary.insert(out.boundary.end(), d.added_boundary.begin(), d.added_boundary.end());
}

std::vector<std::string> check_block(const StepBlock& block, const std::string& where) {
  std::vector<std::string> problems;
  auto report = [&](std::string message) {
    if (problems.size() < 10) problems.push_back(where + ": " + std::move(message));
  };
  const auto vertex_count = static_cast<int64_t>(block.positions.size());
  const auto tet_count = static_cast<int64_t>(block.tets.size());
  for (size_t i = 0; i < block.positions.size(); ++i) {
    if (!is_finite(block.positions[i])) report(fmt::format("vertex {} is not finite", i));
  }
  if (block.neighbors.size() != block.tets.size()) {
    report(fmt::format("{} neighbour entries for {} tets", block.neighbors.size(), tet_count));
    return problems;
  }
  for (int64_t t = 0; t < tet_count; ++t) {
    for (int k = 0; k < 4; ++k) {
      const int32_t v = block.tets[t].v[k];
      if (v < 0 || v >= vertex_count) {
        report(fmt::format("tet {} vertex {} = {} outside 0..{}", t, k, v, vertex_count - 1));
      }
      const int32_t n = block.neighbors[t].n[k];
      if (n < -1 || n >= tet_count) {
        report(fmt::format("tet {} neighbour {} = {} outside -1..{}", t, k, n, tet_count - 1));
      } else if (n >= 0) {
        const TetNeighbors& back = block.neighbors[n];
        if (back.n[0] != t && back.n[1] != t && back.n[2] != t && back.n[3] != t) {
          report(
              fmt::format("tet {} names {} as neighbour {}, which does not name it back", t, n, k));
        }
      }
    }
  }
  for (size_t i = 0; i < block.boundary.size(); ++i) {
    const BoundaryTriangle& b = block.boundary[i];
    if (b.tet < 0 || b.tet >= tet_count) {
      report(fmt::format("boundary triangle {} tet {} outside 0..{}", i, b.tet, tet_count - 1));
    }
    for (int k = 0; k < 3; ++k) {
      if (b.v[k] < 0 || b.v[k] >= vertex_count) {
        report(fmt::format("boundary triangle {} vertex {} outside 0..{}", i, b.v[k],
                           vertex_count - 1));
      }
    }
  }
  return problems;
}

}  // namespace hv
