#include "mesh/cell_split.h"

#include <algorithm>
#include <cmath>

#include "mesh/cell_geometry.h"

namespace hv {

namespace {

// The hexahedron's node opposite each node (through the centre).
constexpr int kHexOpposite[8] = {6, 7, 4, 5, 2, 3, 0, 1};

void add_tet(CellSplit& split, int a, int b, int c, int d) {
  int* t = split.tets[split.count++];
  t[0] = a;
  t[1] = b;
  t[2] = c;
  t[3] = d;
}

bool holds(const int tri[3], int point) {
  return tri[0] == point || tri[1] == point || tri[2] == point;
}

}  // namespace

bool load_split_cell(const NearBodyBlock& block, uint64_t cell, CellType& type, int32_t* global,
                     Vec3d* points) {
  const auto known = cell_type_from_vtk(block.cell_types[cell]);
  if (!known || block.cell_size(cell) != cell_node_count(*known)) return false;
  type = *known;
  const int32_t* ids = block.cell_nodes(cell);
  for (int i = 0; i < cell_node_count(type); ++i) {
    if (ids[i] < 0 || static_cast<uint64_t>(ids[i]) >= block.points.size()) return false;
    global[i] = ids[i];
    points[i] = block.points[static_cast<size_t>(ids[i])];
  }
  add_split_points(type, points);
  return true;
}

double min_split_volume(CellType type, const Vec3d* points, double cell_volume) {
  return std::max(kPositiveShare * std::abs(cell_volume), flat_cell_volume(type, points));
}

FaceCut rule_cut(const int32_t* global, const int* face_nodes) {
  int smallest = 0;
  for (int i = 1; i < 4; ++i)
    if (global[face_nodes[i]] < global[face_nodes[smallest]]) smallest = i;
  return smallest % 2 == 0 ? FaceCut::diagonal_02 : FaceCut::diagonal_13;
}

FaceCuts rule_cuts(CellType type, const int32_t* global) {
  const CellFaces& faces = cell_faces(type);
  FaceCuts cuts;
  for (int f = 0; f < faces.count; ++f)
    if (faces.size[f] == 4) cuts.cut[f] = rule_cut(global, faces.nodes[f]);
  return cuts;
}

FaceCut other_diagonal(FaceCut cut) {
  return cut == FaceCut::diagonal_02 ? FaceCut::diagonal_13 : FaceCut::diagonal_02;
}

void add_split_points(CellType type, Vec3d* points) {
  const int nodes = cell_node_count(type);
  Vec3d centre;
  for (int i = 0; i < nodes; ++i) centre += points[i];
  points[kCellPoint] = centre / static_cast<double>(nodes);
  const CellFaces& faces = cell_faces(type);
  for (int f = 0; f < faces.count; ++f) {
    if (faces.size[f] != 4) continue;
    const int* n = faces.nodes[f];
    points[kFacePoint + f] = (points[n[0]] + points[n[1]] + points[n[2]] + points[n[3]]) * 0.25;
  }
}

int boundary_triangles(CellType type, const FaceCuts& cuts, int tris[kMaxSplitTets][3]) {
  const CellFaces& faces = cell_faces(type);
  int count = 0;
  auto add = [&](int a, int b, int c) {
    tris[count][0] = a;
    tris[count][1] = b;
    tris[count][2] = c;
    ++count;
  };
  for (int f = 0; f < faces.count; ++f) {
    const int* n = faces.nodes[f];
    if (faces.size[f] == 3) {
      add(n[0], n[1], n[2]);
      continue;
    }
    switch (cuts.cut[f]) {
      case FaceCut::diagonal_13:
        add(n[0], n[1], n[3]);
        add(n[1], n[2], n[3]);
        break;
      case FaceCut::centre:
        for (int i = 0; i < 4; ++i) add(kFacePoint + f, n[i], n[(i + 1) % 4]);
        break;
      default:  // diagonal_02 (a quad must be cut; none is read as the first diagonal)
        add(n[0], n[1], n[2]);
        add(n[0], n[2], n[3]);
        break;
    }
  }
  return count;
}

bool cone_split(CellType type, const FaceCuts& cuts, int apex, bool five_tets, CellSplit& split) {
  split = CellSplit{};
  int tris[kMaxSplitTets][3];
  const int all = boundary_triangles(type, cuts, tris);
  int far[kMaxSplitTets][3];
  int far_count = 0;
  for (int t = 0; t < all; ++t)
    if (!holds(tris[t], apex)) std::copy(tris[t], tris[t] + 3, far[far_count++]);

  if (five_tets) {
    // The three far triangles through the opposite node form a cap whose other corners are
    // the three diagonal ends (a, b, c): the apex and the opposite node each take one
    // tetrahedron on (a, b, c) instead of three around the diagonal between them.
    if (type != CellType::hexahedron || apex >= 8 || far_count != 6) return false;
    const int opposite = kHexOpposite[apex];
    int cap[3];
    int cap_count = 0;
    for (int t = 0; t < far_count; ++t)
      if (holds(far[t], opposite)) {
        if (cap_count == 3) return false;
        cap[cap_count++] = t;
      }
    if (cap_count != 3) return false;
    int* first = far[cap[0]];
    while (first[0] != opposite) std::rotate(first, first + 1, first + 3);
    const int a = first[1], b = first[2];
    int c = -1;
    for (int k = 1; k < 3; ++k)
      for (int i = 0; i < 3; ++i) {
        const int v = far[cap[k]][i];
        if (v != opposite && v != a && v != b) c = v;
      }
    for (int t = 0; t < far_count; ++t) {
      if (t == cap[0] || t == cap[1] || t == cap[2]) continue;
      add_tet(split, far[t][0], far[t][2], far[t][1], apex);
    }
    add_tet(split, apex, a, b, c);
    add_tet(split, opposite, b, a, c);
  } else {
    // Outward (a, b, c) seen from the inside apex: (a, c, b, apex) is positive.
    for (int t = 0; t < far_count; ++t) add_tet(split, far[t][0], far[t][2], far[t][1], apex);
  }
  split.cell_point = apex == kCellPoint;
  const CellFaces& faces = cell_faces(type);
  for (int f = 0; f < faces.count; ++f)
    if (cuts.cut[f] == FaceCut::centre) split.face_points |= static_cast<uint8_t>(1u << f);
  return true;
}

CellSplit rule_split(CellType type, const int32_t* global) {
  CellSplit split;
  if (type == CellType::tetra) {
    add_tet(split, 0, 1, 2, 3);
    return split;
  }
  const int nodes = cell_node_count(type);
  int apex = 0;
  for (int i = 1; i < nodes; ++i)
    if (global[i] < global[apex]) apex = i;
  const FaceCuts cuts = rule_cuts(type, global);
  if (!cone_split(type, cuts, apex, true, split)) cone_split(type, cuts, apex, false, split);
  return split;
}

double smallest_tet_volume(const CellSplit& split, const Vec3d* points) {
  auto at = [&](int i) -> const Vec3d& { return i == kCellPoint ? split.point : points[i]; };
  double smallest = INFINITY;
  for (int t = 0; t < split.count; ++t) {
    const int* v = split.tets[t];
    smallest = std::min(smallest, tet_signed_volume(at(v[0]), at(v[1]), at(v[2]), at(v[3])));
  }
  return smallest;
}

void shape_weights(CellType type, const Vec3d& r, double* weights) {
  const double u = r.x, v = r.y, w = r.z;
  switch (type) {
    case CellType::tetra:
      weights[0] = 1 - u - v - w;
      weights[1] = u;
      weights[2] = v;
      weights[3] = w;
      break;
    case CellType::pyramid:  // the base bilinear, the apex at w = 1
      weights[0] = (1 - u) * (1 - v) * (1 - w);
      weights[1] = u * (1 - v) * (1 - w);
      weights[2] = u * v * (1 - w);
      weights[3] = (1 - u) * v * (1 - w);
      weights[4] = w;
      break;
    case CellType::wedge:  // (u, v) in the triangle, w from the bottom to the top
      weights[0] = (1 - u - v) * (1 - w);
      weights[1] = u * (1 - w);
      weights[2] = v * (1 - w);
      weights[3] = (1 - u - v) * w;
      weights[4] = u * w;
      weights[5] = v * w;
      break;
    case CellType::hexahedron:
      weights[0] = (1 - u) * (1 - v) * (1 - w);
      weights[1] = u * (1 - v) * (1 - w);
      weights[2] = u * v * (1 - w);
      weights[3] = (1 - u) * v * (1 - w);
      weights[4] = (1 - u) * (1 - v) * w;
      weights[5] = u * (1 - v) * w;
      weights[6] = u * v * w;
      weights[7] = (1 - u) * v * w;
      break;
  }
}

namespace {

// Parametric candidates for the cell point: the nodes' mean first, then a 5 x 5 x 5 grid
// (inside the triangle for a wedge), nearest the middle first.
struct PointCandidates {
  int count = 0;
  Vec3d r[1 + 125];
};

PointCandidates make_candidates(CellType type) {
  PointCandidates c;
  const Vec3d mean = type == CellType::wedge     ? Vec3d(1.0 / 3, 1.0 / 3, 0.5)
                     : type == CellType::pyramid ? Vec3d(0.5, 0.5, 0.2)
                                                 : Vec3d(0.5, 0.5, 0.5);
  c.r[c.count++] = mean;
  const int first = c.count;
  constexpr double kLevels[5] = {0.1, 0.3, 0.5, 0.7, 0.9};
  for (double u : kLevels)
    for (double v : kLevels)
      for (double w : kLevels) {
        if (type == CellType::wedge && u + v > 0.95) continue;
        const double wt = type == CellType::pyramid ? 0.8 * w : w;  // below the apex
        c.r[c.count++] = Vec3d(u, v, wt);
      }
  std::stable_sort(c.r + first, c.r + c.count, [&](const Vec3d& a, const Vec3d& b) {
    return length(a - mean) < length(b - mean);
  });
  return c;
}

const PointCandidates& candidates(CellType type) {
  static const PointCandidates pyramid = make_candidates(CellType::pyramid);
  static const PointCandidates wedge = make_candidates(CellType::wedge);
  static const PointCandidates hexahedron = make_candidates(CellType::hexahedron);
  return type == CellType::pyramid ? pyramid : (type == CellType::wedge ? wedge : hexahedron);
}

}  // namespace

CellSplit centre_split(CellType type, const FaceCuts& cuts, const Vec3d* points,
                       double min_volume) {
  CellSplit split;
  cone_split(type, cuts, kCellPoint, false, split);
  split.point = points[kCellPoint];
  split.point_param = type == CellType::wedge     ? Vec3d(1.0 / 3, 1.0 / 3, 0.5)
                      : type == CellType::pyramid ? Vec3d(0.5, 0.5, 0.2)
                                                  : Vec3d(0.5, 0.5, 0.5);
  double best = smallest_tet_volume(split, points);
  if (best > min_volume || type == CellType::tetra) return split;
  // The mean does not see every face triangle: the candidate whose smallest tetrahedron is
  // largest. A closed form of the nodes, so a rigidly moved cell gets the moved point.
  const PointCandidates& c = candidates(type);
  const int nodes = cell_node_count(type);
  CellSplit trial = split;
  for (int k = 1; k < c.count; ++k) {
    double weights[8];
    shape_weights(type, c.r[k], weights);
    Vec3d x;
    for (int i = 0; i < nodes; ++i) x += points[i] * weights[i];
    trial.point = x;
    const double v = smallest_tet_volume(trial, points);
    if (v > best) {
      best = v;
      split.point = x;
      split.point_param = c.r[k];
    }
  }
  return split;
}

bool positive_split(CellType type, const int32_t* global, const Vec3d* points, const FaceCuts& cuts,
                    bool allow_cell_point, double min_volume, CellSplit& split) {
  CellSplit candidate;
  auto accept = [&]() {
    if (!(smallest_tet_volume(candidate, points) > min_volume)) return false;
    split = candidate;
    return true;
  };
  if (type == CellType::tetra) {
    candidate = CellSplit{};
    add_tet(candidate, 0, 1, 2, 3);
    return accept();
  }
  const int nodes = cell_node_count(type);
  // The nodes by increasing global index (an insertion sort: at most 8).
  int order[8];
  for (int i = 0; i < nodes; ++i) {
    int k = i;
    for (; k > 0 && global[order[k - 1]] > global[i]; --k) order[k] = order[k - 1];
    order[k] = i;
  }
  for (int k = 0; k < nodes; ++k) {
    if (cone_split(type, cuts, order[k], true, candidate) && accept()) return true;
    if (cone_split(type, cuts, order[k], false, candidate) && accept()) return true;
  }
  if (allow_cell_point) {
    candidate = centre_split(type, cuts, points, min_volume);
    if (accept()) return true;
  }
  return false;
}

}  // namespace hv
