#include "mesh/tetrahedralize.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <string>

#include <fmt/format.h>

#include "core/error.h"
#include "core/parallel.h"
#include "mesh/cell_geometry.h"

namespace hv {

namespace {

// A cell's split, in local node indices (0..7); kSteiner names the centre point.
constexpr int kSteiner = 8;
constexpr int kMaxCellTets = 12;
constexpr int kMaxListed = 5;  // cells named in an error message

struct CellSplit {
  int count = 0;  // 0: the cell cannot be split into positive tetrahedra
  bool steiner = false;
  int tets[kMaxCellTets][4];
};

// The hexahedron's vertex opposite each vertex (through the centre).
constexpr int kHexOpposite[8] = {6, 7, 4, 5, 2, 3, 0, 1};

// Outward triangles of face `f` (quads cut along the diagonal through the face's smallest
// global index: the Dompierre rule, so both cells sharing the face agree). Returns 1 or 2.
int face_triangles(const CellFaces& faces, int f, const int32_t* global, int tris[2][3]) {
  const int* n = faces.nodes[f];
  if (faces.size[f] == 3) {
    tris[0][0] = n[0];
    tris[0][1] = n[1];
    tris[0][2] = n[2];
    return 1;
  }
  int smallest = 0;
  for (int i = 1; i < 4; ++i)
    if (global[n[i]] < global[n[smallest]]) smallest = i;
  if (smallest % 2 == 0) {  // diagonal n0-n2
    const int t[2][3] = {{n[0], n[1], n[2]}, {n[0], n[2], n[3]}};
    std::copy(&t[0][0], &t[0][0] + 6, &tris[0][0]);
  } else {  // diagonal n1-n3
    const int t[2][3] = {{n[0], n[1], n[3]}, {n[1], n[2], n[3]}};
    std::copy(&t[0][0], &t[0][0] + 6, &tris[0][0]);
  }
  return 2;
}

bool face_has(const CellFaces& faces, int f, int local) {
  for (int i = 0; i < faces.size[f]; ++i)
    if (faces.nodes[f][i] == local) return true;
  return false;
}

void add_tet(CellSplit& split, int a, int b, int c, int d) {
  int* t = split.tets[split.count++];
  t[0] = a;
  t[1] = b;
  t[2] = c;
  t[3] = d;
}

// Cone from the vertex with the smallest global index over the triangles of the faces that do
// not contain it. The faces through that vertex are then cut through it, which is exactly what
// the rule asks of them, so the split conforms with every neighbour. A hexahedron whose three
// far faces all avoid the opposite vertex takes the 5-tetrahedron split instead.
void cone_split(CellType type, const int32_t* global, CellSplit& split) {
  const CellFaces& faces = cell_faces(type);
  const int nodes = cell_node_count(type);
  int apex = 0;
  for (int i = 1; i < nodes; ++i)
    if (global[i] < global[apex]) apex = i;

  int tris[12][3];
  int tri_count = 0;
  for (int f = 0; f < faces.count; ++f) {
    if (face_has(faces, f, apex)) continue;
    tri_count += face_triangles(faces, f, global, &tris[tri_count]);
  }

  if (type == CellType::hexahedron) {
    // The 5-tet case: the three far triangles through the opposite vertex form a cap whose
    // other corners are the three diagonal endpoints (a, b, c).
    const int opposite = kHexOpposite[apex];
    int cap[3] = {-1, -1, -1};
    int cap_count = 0;
    for (int t = 0; t < tri_count; ++t)
      for (int i = 0; i < 3; ++i)
        if (tris[t][i] == opposite) {
          if (cap_count < 3) cap[cap_count] = t;
          ++cap_count;
        }
    if (cap_count == 3) {
      // Rotate the first cap triangle so that it reads (opposite, a, b); c is the third.
      int* first = tris[cap[0]];
      while (first[0] != opposite) std::rotate(first, first + 1, first + 3);
      const int a = first[1], b = first[2];
      int c = -1;
      for (int t = 1; t < 3; ++t)
        for (int i = 0; i < 3; ++i) {
          const int v = tris[cap[t]][i];
          if (v != opposite && v != a && v != b) c = v;
        }
      for (int t = 0; t < tri_count; ++t) {
        if (t == cap[0] || t == cap[1] || t == cap[2]) continue;
        add_tet(split, tris[t][0], tris[t][2], tris[t][1], apex);
      }
      add_tet(split, apex, a, b, c);
      add_tet(split, opposite, b, a, c);
      return;
    }
  }
  // Outward (a, b, c) seen from the inside apex: (a, c, b, apex) is positive.
  for (int t = 0; t < tri_count; ++t) add_tet(split, tris[t][0], tris[t][2], tris[t][1], apex);
}

// One Steiner point at the centre, fanned to both triangles of every face.
void steiner_split(CellType type, const int32_t* global, CellSplit& split) {
  const CellFaces& faces = cell_faces(type);
  split.count = 0;
  split.steiner = true;
  for (int f = 0; f < faces.count; ++f) {
    int tris[2][3];
    const int n = face_triangles(faces, f, global, tris);
    for (int t = 0; t < n; ++t) add_tet(split, tris[t][0], tris[t][2], tris[t][1], kSteiner);
  }
}

Vec3d cell_centre(const Vec3d* nodes, int count) {
  Vec3d centre;
  for (int i = 0; i < count; ++i) centre += nodes[i];
  return centre / static_cast<double>(count);
}

bool all_positive(const CellSplit& split, const Vec3d* nodes) {
  for (int t = 0; t < split.count; ++t) {
    const int* v = split.tets[t];
    if (!(tet_signed_volume(nodes[v[0]], nodes[v[1]], nodes[v[2]], nodes[v[3]]) > 0.0))
      return false;
  }
  return true;
}

// The split of one cell; count 0 when no positive split exists. `nodes` has room for the
// Steiner point at kSteiner.
CellSplit split_cell(CellType type, const int32_t* global, Vec3d* nodes) {
  CellSplit split;
  if (type == CellType::tetra) {
    add_tet(split, 0, 1, 2, 3);
  } else {
    cone_split(type, global, split);
  }
  if (all_positive(split, nodes)) return split;
  if (type == CellType::hexahedron) {
    // Warped or non-convex: the far faces are not all visible from the corner.
    nodes[kSteiner] = cell_centre(nodes, 8);
    steiner_split(type, global, split);
    if (all_positive(split, nodes)) return split;
  }
  split.count = 0;
  return split;
}

// Collects the first failing cells for the message, thread-safely.
struct FailedCells {
  std::mutex mutex;
  std::atomic<uint64_t> count{0};
  std::vector<uint64_t> first;
  void add(uint64_t cell) {
    count.fetch_add(1, std::memory_order_relaxed);
    std::lock_guard<std::mutex> lock(mutex);
    first.push_back(cell);
    if (first.size() > kMaxListed) {
      std::sort(first.begin(), first.end());
      first.resize(kMaxListed);
    }
  }
};

}  // namespace

TetBlock tetrahedralize(const NearBodyBlock& block) {
  const uint64_t cell_count = block.cell_count();
  const uint64_t point_count = block.points.size();
  std::vector<uint8_t> tet_counts(cell_count);
  std::vector<uint8_t> needs_steiner(cell_count);
  FailedCells failed;
  std::atomic<bool> bad_type{false};
  std::atomic<uint64_t> bad_type_cell{0};

  auto load = [&](uint64_t cell, CellType& type, int32_t* global, Vec3d* nodes) -> bool {
    const auto known = cell_type_from_vtk(block.cell_types[cell]);
    if (!known || block.cell_size(cell) != cell_node_count(*known)) return false;
    type = *known;
    const int32_t* ids = block.cell_nodes(cell);
    for (int i = 0; i < cell_node_count(type); ++i) {
      if (ids[i] < 0 || static_cast<uint64_t>(ids[i]) >= point_count) return false;
      global[i] = ids[i];
      nodes[i] = block.points[static_cast<size_t>(ids[i])];
    }
    return true;
  };

  parallel_for(
      0, static_cast<int64_t>(cell_count),
      [&](int64_t c) {
        const auto cell = static_cast<uint64_t>(c);
        CellType type = CellType::tetra;
        int32_t global[8];
        Vec3d nodes[9];
        if (!load(cell, type, global, nodes)) {
          bad_type_cell.store(cell);
          bad_type.store(true);
          return;
        }
        const CellSplit split = split_cell(type, global, nodes);
        if (split.count == 0) failed.add(cell);
        tet_counts[cell] = static_cast<uint8_t>(split.count);
        needs_steiner[cell] = split.steiner ? 1 : 0;
      },
      1024);

  if (bad_type.load()) {
    const uint64_t cell = bad_type_cell.load();
    fail(ExitCode::invalid_input,
         "block '{}': cell {} ({}, {} nodes) is not a linear tetra, pyramid, wedge or hexahedron "
         "with valid point ids",
         block.name, cell, vtk_cell_type_name(block.cell_types[cell]), block.cell_size(cell));
  }
  if (failed.count.load() > 0) {
    std::sort(failed.first.begin(), failed.first.end());
    std::string list = fmt::format("{}", fmt::join(failed.first, ", "));
    if (failed.count.load() > failed.first.size()) list += ", ...";
    fail(ExitCode::invalid_input,
         "block '{}': {} cell(s) cannot be split into positive tetrahedra (degenerate, inverted "
         "or badly warped): cells {}",
         block.name, failed.count.load(), list);
  }

  // Prefix sums give each cell its slot in the output; the split is recomputed in the second
  // pass (cheap, and deterministic) rather than stored per cell.
  std::vector<uint64_t> tet_start(cell_count + 1, 0);
  std::vector<uint64_t> steiner_start(cell_count + 1, 0);
  for (uint64_t c = 0; c < cell_count; ++c) {
    tet_start[c + 1] = tet_start[c] + tet_counts[c];
    steiner_start[c + 1] = steiner_start[c] + needs_steiner[c];
  }
  const uint64_t steiner_count = steiner_start[cell_count];
  HV_CHECK_MSG(point_count + steiner_count <= static_cast<uint64_t>(INT32_MAX) &&
                   tet_start[cell_count] <= static_cast<uint64_t>(INT32_MAX),
               "block '{}' is too large for 32-bit tetrahedron and vertex ids", block.name);

  TetBlock out;
  out.source_point_count = point_count;
  out.points = block.points;
  out.points.resize(point_count + steiner_count);
  out.tets.resize(tet_start[cell_count]);
  out.tet_cell.resize(tet_start[cell_count]);
  out.steiner_cell.resize(steiner_count);

  parallel_for(
      0, static_cast<int64_t>(cell_count),
      [&](int64_t c) {
        const auto cell = static_cast<uint64_t>(c);
        CellType type = CellType::tetra;
        int32_t global[9];
        Vec3d nodes[9];
        load(cell, type, global, nodes);
        const CellSplit split = split_cell(type, global, nodes);
        if (split.steiner) {
          const uint64_t point = point_count + steiner_start[cell];
          out.points[point] = nodes[kSteiner];
          out.steiner_cell[steiner_start[cell]] = static_cast<int32_t>(cell);
          global[kSteiner] = static_cast<int32_t>(point);
        }
        for (int t = 0; t < split.count; ++t) {
          const uint64_t slot = tet_start[cell] + static_cast<uint64_t>(t);
          for (int i = 0; i < 4; ++i) out.tets[slot].v[i] = global[split.tets[t][i]];
          out.tet_cell[slot] = static_cast<int32_t>(cell);
        }
      },
      1024);
  return out;
}

std::vector<float> extend_to_steiner_points(const TetBlock& tets, const NearBodyBlock& block,
                                            const std::vector<float>& point_values) {
  HV_CHECK_MSG(point_values.size() == tets.source_point_count,
               "block '{}': {} point values for {} points", block.name, point_values.size(),
               tets.source_point_count);
  std::vector<float> values(tets.points.size());
  std::copy(point_values.begin(), point_values.end(), values.begin());
  for (size_t s = 0; s < tets.steiner_cell.size(); ++s) {
    const auto cell = static_cast<uint64_t>(tets.steiner_cell[s]);
    const int32_t* ids = block.cell_nodes(cell);
    const int count = block.cell_size(cell);
    double sum = 0.0;
    for (int i = 0; i < count; ++i) sum += point_values[static_cast<size_t>(ids[i])];
    values[tets.source_point_count + s] = static_cast<float>(sum / count);
  }
  return values;
}

}  // namespace hv
