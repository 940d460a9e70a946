#include "mesh/connectivity.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <mutex>

#include <fmt/format.h>

#include "core/error.h"
#include "core/parallel.h"

namespace hv {

namespace {

// Face i of a positive tetrahedron, opposite vertex i, counter-clockwise seen from outside
// (the same table as cell_faces(tetra)).
constexpr int kTetFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

constexpr int kMaxListed = 6;  // tetrahedra named in an error message

// A face within its bucket (the bucket is the face's smallest vertex): the other two vertex
// ids, sorted, and the face's reference tet * 4 + face (12 bytes, so buckets sort in place
// without going back to the tetrahedra).
struct FaceEntry {
  int32_t mid;
  int32_t high;
  int32_t ref;
  bool operator<(const FaceEntry& o) const {
    if (mid != o.mid) return mid < o.mid;
    if (high != o.high) return high < o.high;
    return ref < o.ref;
  }
};

void sorted_face(const Tet& tet, int face, int32_t out[3]) {
  for (int i = 0; i < 3; ++i) out[i] = tet.v[kTetFace[face][i]];
  std::sort(out, out + 3);
}

}  // namespace

// Faces are bucketed by their smallest vertex (a counting sort, one int64 per face), then
// matched inside each bucket; buckets are small (the faces around one vertex), so the match is
// a short local sort, and buckets run in parallel.
std::vector<TetNeighbors> build_connectivity(const std::vector<Tet>& tets, uint64_t vertex_count,
                                             const std::string& where) {
  const auto tet_count = static_cast<int64_t>(tets.size());
  if (tets.size() >= (size_t(1) << 29))
    fail(ExitCode::invalid_input, "{}: {} tetrahedra; at most 2^29 per block", where, tets.size());
  std::vector<TetNeighbors> neighbors(tets.size(), TetNeighbors{{-1, -1, -1, -1}});
  if (tets.empty()) return neighbors;

  std::atomic<int64_t> bad_tet{-1};
  parallel_for(
      0, tet_count,
      [&](int64_t t) {
        const Tet& tet = tets[static_cast<size_t>(t)];
        for (int i = 0; i < 4; ++i) {
          const int32_t v = tet.v[i];
          bool repeated = false;
          for (int j = 0; j < i; ++j) repeated |= tet.v[j] == v;
          if (v < 0 || static_cast<uint64_t>(v) >= vertex_count || repeated) {
            int64_t none = -1;
            bad_tet.compare_exchange_strong(none, t);
          }
        }
      },
      4096);
  if (bad_tet.load() >= 0) {
    const Tet& tet = tets[static_cast<size_t>(bad_tet.load())];
    fail(ExitCode::invalid_input,
         "{}: tetrahedron {} has vertex ids ({}, {}, {}, {}): each must be distinct and below "
         "the vertex count {}",
         where, bad_tet.load(), tet.v[0], tet.v[1], tet.v[2], tet.v[3], vertex_count);
  }

  // Counting sort of face references by smallest vertex.
  std::vector<std::atomic<int64_t>> bucket_fill(vertex_count + 1);
  for (auto& b : bucket_fill) b.store(0, std::memory_order_relaxed);
  parallel_for(
      0, tet_count,
      [&](int64_t t) {
        for (int f = 0; f < 4; ++f) {
          int32_t face[3];
          sorted_face(tets[static_cast<size_t>(t)], f, face);
          bucket_fill[static_cast<size_t>(face[0])].fetch_add(1, std::memory_order_relaxed);
        }
      },
      4096);
  std::vector<int64_t> bucket_start(vertex_count + 1, 0);
  for (uint64_t v = 0; v < vertex_count; ++v) {
    bucket_start[v + 1] = bucket_start[v] + bucket_fill[v].load(std::memory_order_relaxed);
    bucket_fill[v].store(bucket_start[v], std::memory_order_relaxed);
  }
  std::vector<FaceEntry> faces(static_cast<size_t>(bucket_start[vertex_count]));
  parallel_for(
      0, tet_count,
      [&](int64_t t) {
        for (int f = 0; f < 4; ++f) {
          int32_t face[3];
          sorted_face(tets[static_cast<size_t>(t)], f, face);
          const int64_t slot =
              bucket_fill[static_cast<size_t>(face[0])].fetch_add(1, std::memory_order_relaxed);
          faces[static_cast<size_t>(slot)] = {face[1], face[2], static_cast<int32_t>(t * 4 + f)};
        }
      },
      4096);
  bucket_fill.clear();
  bucket_fill.shrink_to_fit();

  // Match within buckets. A non-manifold face is reported with the first such bucket found.
  std::mutex error_mutex;
  std::vector<int64_t> shared_by;  // tetrahedra of the first bad face
  std::array<int32_t, 3> bad_face{};
  parallel_for(
      0, static_cast<int64_t>(vertex_count),
      [&](int64_t v) {
        const int64_t begin = bucket_start[static_cast<size_t>(v)];
        const int64_t end = bucket_start[static_cast<size_t>(v) + 1];
        if (end - begin < 2) return;
        FaceEntry* entries = faces.data() + begin;
        const auto size = static_cast<size_t>(end - begin);
        std::sort(entries, entries + size);
        for (size_t i = 0; i < size;) {
          size_t j = i + 1;
          while (j < size && entries[j].mid == entries[i].mid && entries[j].high == entries[i].high)
            ++j;
          if (j - i == 2) {
            const int32_t a = entries[i].ref, b = entries[i + 1].ref;
            neighbors[static_cast<size_t>(a / 4)].n[a % 4] = static_cast<int32_t>(b / 4);
            neighbors[static_cast<size_t>(b / 4)].n[b % 4] = static_cast<int32_t>(a / 4);
          } else if (j - i > 2) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (shared_by.empty() || static_cast<int32_t>(v) < bad_face[0]) {
              shared_by.clear();
              for (size_t k = i; k < j; ++k) shared_by.push_back(entries[k].ref / 4);
              bad_face = {static_cast<int32_t>(v), entries[i].mid, entries[i].high};
            }
          }
          i = j;
        }
      },
      256);

  if (!shared_by.empty()) {
    const size_t total = shared_by.size();
    if (shared_by.size() > kMaxListed) shared_by.resize(kMaxListed);
    fail(ExitCode::invalid_input,
         "{}: non-manifold mesh: face ({}, {}, {}) is shared by {} tetrahedra ({}{}); a face may "
         "belong to at most two",
         where, bad_face[0], bad_face[1], bad_face[2], total, fmt::join(shared_by, ", "),
         total > kMaxListed ? ", ..." : "");
  }
  return neighbors;
}

std::vector<BoundaryTriangle> boundary_triangles(const std::vector<Tet>& tets,
                                                 const std::vector<TetNeighbors>& neighbors) {
  HV_CHECK(tets.size() == neighbors.size());
  std::vector<BoundaryTriangle> boundary;
  for (size_t t = 0; t < tets.size(); ++t) {
    for (int f = 0; f < 4; ++f) {
      if (neighbors[t].n[f] != -1) continue;
      const Tet& tet = tets[t];
      boundary.push_back({{tet.v[kTetFace[f][0]], tet.v[kTetFace[f][1]], tet.v[kTetFace[f][2]]},
                          static_cast<int32_t>(t)});
    }
  }
  return boundary;
}

}  // namespace hv
