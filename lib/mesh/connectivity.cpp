#include "mesh/connectivity.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <mutex>

#include <tbb/parallel_sort.h>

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

// Vertex ids distinct and below the vertex count, for every tet (bad input otherwise).
void check_vertex_ids(const std::vector<Tet>& tets, uint64_t vertex_count,
                      const std::string& where) {
  if (tets.size() >= (size_t(1) << 29))
    fail(ExitCode::invalid_input, "{}: {} tetrahedra; at most 2^29 per block", where, tets.size());
  std::atomic<int64_t> bad_tet{-1};
  parallel_for(
      0, static_cast<int64_t>(tets.size()),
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
}

// Pairs a run of faces with the same three vertices: two are neighbours, one is boundary, more
// is a non-manifold face, of which the one with the smallest vertex is reported.
class FacePairing {
 public:
  explicit FacePairing(std::vector<TetNeighbors>& neighbors) : neighbors_(neighbors) {}

  // refs: tet * 4 + face of each face in the run.
  template <typename Ref>
  void run(const std::array<int32_t, 3>& face, size_t count, Ref ref) {
    if (count == 2) {
      const int32_t a = ref(0), b = ref(1);
      neighbors_[static_cast<size_t>(a / 4)].n[a % 4] = b / 4;
      neighbors_[static_cast<size_t>(b / 4)].n[b % 4] = a / 4;
    } else if (count > 2) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (shared_by_.empty() || face[0] < bad_face_[0]) {
        shared_by_.clear();
        for (size_t k = 0; k < count; ++k) shared_by_.push_back(ref(k) / 4);
        bad_face_ = face;
      }
    }
  }

  void throw_if_bad(const std::string& where) {
    if (shared_by_.empty()) return;
    const size_t total = shared_by_.size();
    if (shared_by_.size() > kMaxListed) shared_by_.resize(kMaxListed);
    fail(ExitCode::invalid_input,
         "{}: non-manifold mesh: face ({}, {}, {}) is shared by {} tetrahedra ({}{}); a face may "
         "belong to at most two",
         where, bad_face_[0], bad_face_[1], bad_face_[2], total, fmt::join(shared_by_, ", "),
         total > kMaxListed ? ", ..." : "");
  }

 private:
  std::vector<TetNeighbors>& neighbors_;
  std::mutex mutex_;
  std::vector<int64_t> shared_by_;  // tetrahedra of the first bad face
  std::array<int32_t, 3> bad_face_{};
};

// A face by its sorted vertex ids, with tet * 4 + face.
struct OpenFace {
  int32_t v[3];
  int32_t ref;
};
bool same_face(const OpenFace& a, const OpenFace& b) {
  return a.v[0] == b.v[0] && a.v[1] == b.v[1] && a.v[2] == b.v[2];
}

}  // namespace

// Faces are bucketed by their smallest vertex (a counting sort, one int64 per face), then
// matched inside each bucket; buckets are small (the faces around one vertex), so the match is
// a short local sort, and buckets run in parallel.
std::vector<TetNeighbors> build_connectivity(const std::vector<Tet>& tets, uint64_t vertex_count,
                                             const std::string& where) {
  const auto tet_count = static_cast<int64_t>(tets.size());
  check_vertex_ids(tets, vertex_count, where);
  std::vector<TetNeighbors> neighbors(tets.size(), TetNeighbors{{-1, -1, -1, -1}});
  if (tets.empty()) return neighbors;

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

  // Match within buckets.
  FacePairing pairing(neighbors);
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
          pairing.run({static_cast<int32_t>(v), entries[i].mid, entries[i].high}, j - i,
                      [&](size_t k) { return entries[i + k].ref; });
          i = j;
        }
      },
      256);
  pairing.throw_if_bad(where);
  return neighbors;
}

// A face keeps its earlier neighbour when both tets are still there and no new tet uses all
// three of its vertices (only then could a new tet also hold it). Every other face (of a new
// tet, whose neighbour is gone, or that was boundary) is open: the open faces are matched
// among themselves by a sort. Any face held by an open face's tet is open too, so the result
// is build_connectivity's.
std::vector<TetNeighbors> update_connectivity(const std::vector<Tet>& tets, uint64_t vertex_count,
                                              const std::vector<TetNeighbors>& previous_neighbors,
                                              const std::vector<int64_t>& previous,
                                              const std::string& where) {
  HV_CHECK(previous.size() == tets.size());
  check_vertex_ids(tets, vertex_count, where);
  const size_t old_count = previous_neighbors.size();
  std::vector<int32_t> now(old_count, -1);
  std::vector<uint8_t> touched(vertex_count, 0);
  for (size_t t = 0; t < tets.size(); ++t) {
    if (previous[t] >= 0) {
      HV_CHECK(static_cast<uint64_t>(previous[t]) < old_count && now[previous[t]] < 0);
      now[static_cast<size_t>(previous[t])] = static_cast<int32_t>(t);
    } else {
      for (int32_t v : tets[t].v) touched[static_cast<size_t>(v)] = 1;
    }
  }

  std::vector<TetNeighbors> neighbors(tets.size(), TetNeighbors{{-1, -1, -1, -1}});
  std::vector<uint8_t> open(tets.size(), 0);  // per tet, a bit per open face
  parallel_for(
      0, static_cast<int64_t>(tets.size()),
      [&](int64_t t) {
        const Tet& tet = tets[static_cast<size_t>(t)];
        const int64_t was = previous[static_cast<size_t>(t)];
        if (was < 0) {
          open[static_cast<size_t>(t)] = 15;
          return;
        }
        uint8_t mask = 0;
        for (int f = 0; f < 4; ++f) {
          const int32_t across = previous_neighbors[static_cast<size_t>(was)].n[f];
          bool all_touched = true;
          for (int i = 0; i < 3; ++i) all_touched &= touched[tet.v[kTetFace[f][i]]] != 0;
          HV_CHECK(across < static_cast<int64_t>(old_count));
          if (across >= 0 && now[static_cast<size_t>(across)] >= 0 && !all_touched) {
            neighbors[static_cast<size_t>(t)].n[f] = now[static_cast<size_t>(across)];
          } else {
            mask |= uint8_t(1u << f);
          }
        }
        open[static_cast<size_t>(t)] = mask;
      },
      4096);

  std::vector<OpenFace> faces;
  for (size_t t = 0; t < tets.size(); ++t) {
    for (int f = 0; f < 4; ++f) {
      if (!(open[t] & (1u << f))) continue;
      OpenFace face;
      sorted_face(tets[t], f, face.v);
      face.ref = static_cast<int32_t>(t * 4 + static_cast<size_t>(f));
      faces.push_back(face);
    }
  }
  tbb::parallel_sort(faces.begin(), faces.end(), [](const OpenFace& a, const OpenFace& b) {
    if (!same_face(a, b)) return std::lexicographical_compare(a.v, a.v + 3, b.v, b.v + 3);
    return a.ref < b.ref;
  });
  FacePairing pairing(neighbors);
  for (size_t i = 0; i < faces.size();) {
    size_t j = i + 1;
    while (j < faces.size() && same_face(faces[j], faces[i])) ++j;
    pairing.run({faces[i].v[0], faces[i].v[1], faces[i].v[2]}, j - i,
                [&](size_t k) { return faces[i + k].ref; });
    i = j;
  }
  pairing.throw_if_bad(where);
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
