// The ways one mixed cell can be split into tetrahedra once its quadrilateral faces are cut.
// A cut is one of the two diagonals or a point at the face's centre; the cell's boundary is
// then a closed surface of triangles, and a cone from any point over the triangles that do not
// hold it has exactly that boundary. So every split here conforms with a neighbour that cuts
// the shared face the same way, and when all its tetrahedra are positive (and the boundary does
// not fold through itself) they tile the cell.
//
// Local point numbering of a split: 0..7 the cell's nodes in VTK order, kCellPoint a point
// inside it (the mean of its nodes, or where that does not see every face triangle, a point
// moved from there until it does), kFacePoint + f the centre of quad face f (the mean of its
// 4 nodes, where the face's bilinear surface passes).
#pragma once

#include <cstdint>

#include "core/math.h"
#include "mesh/cell_types.h"
#include "mesh/hybrid_step.h"

namespace hv {

constexpr int kCellPoint = 8;
constexpr int kFacePoint = 9;
constexpr int kSplitPoints = kFacePoint + 6;
constexpr int kMaxSplitTets = 24;  // a hexahedron fanned from its centre to 6 x 4 face triangles

// How a face is cut, in the face's own node order (cell_faces): a triangle is not cut.
enum class FaceCut : int8_t { none = -1, diagonal_02 = 0, diagonal_13 = 1, centre = 2 };

struct FaceCuts {
  FaceCut cut[6] = {FaceCut::none, FaceCut::none, FaceCut::none,
                    FaceCut::none, FaceCut::none, FaceCut::none};
};

struct CellSplit {
  int count = 0;  // 0: no split
  bool cell_point = false;
  Vec3d point;              // where kCellPoint lies, when cell_point
  Vec3d point_param;        // its parametric coordinates in the cell (shape_weights)
  uint8_t face_points = 0;  // bit f: the split uses face f's centre point
  int tets[kMaxSplitTets][4];
};

// A split's tetrahedra count as positive above this share of the cell's volume: far above the
// rounding of a rigid motion, so every step of a rotating block splits its cells alike.
constexpr double kPositiveShare = 1e-9;

// The volume every tetrahedron of a split of the cell must exceed: kPositiveShare of the cell
// (points[0 .. nodes), volume cell_signed_volume), and never less than a flat cell's volume, so
// that a flat cell never passes for split.
double min_split_volume(CellType type, const Vec3d* points, double cell_volume);

// Loads cell `cell` of `block`: its type, global node ids and points (with add_split_points).
// False for an unknown type, a wrong node count or a point id out of range.
bool load_split_cell(const NearBodyBlock& block, uint64_t cell, CellType& type, int32_t* global,
                     Vec3d* points);

// The Dompierre rule: each quad cut along the diagonal through its smallest global index.
FaceCut rule_cut(const int32_t* global, const int* face_nodes);
FaceCuts rule_cuts(CellType type, const int32_t* global);

// The other diagonal of a quad cut by a diagonal.
FaceCut other_diagonal(FaceCut cut);

// Fills points[kCellPoint] and the quad faces' centres from points[0 .. node count).
void add_split_points(CellType type, Vec3d* points);

// The cut boundary's outward triangles in local point numbers; returns their count.
int boundary_triangles(CellType type, const FaceCuts& cuts, int tris[kMaxSplitTets][3]);

// The cone from `apex` (a node or kCellPoint) over the boundary triangles that do not hold it.
// With `five_tets`, a hexahedron whose three far faces are cut through the node opposite the
// apex takes the 5-tetrahedron split instead; false when that does not apply.
bool cone_split(CellType type, const FaceCuts& cuts, int apex, bool five_tets, CellSplit& split);

// The split hv has always made (DESIGN.md decision 4): the rule's cuts, the cone from the node
// with the smallest global index (5 tetrahedra for a hexahedron where that applies).
CellSplit rule_split(CellType type, const int32_t* global);

// The smallest signed tetrahedron volume of a split (+infinity for an empty one); kCellPoint
// is taken at split.point.
double smallest_tet_volume(const CellSplit& split, const Vec3d* points);

// VTK's interpolation weights of the cell's nodes at parametric coordinates r (hexahedron and
// pyramid base in [0, 1]^2 with the pyramid's apex at w = 1, the wedge's triangle u + v <= 1):
// the value of a Steiner point there is what VTK's interpolation of the cell gives.
void shape_weights(CellType type, const Vec3d& r, double* weights);

// The fan from a point inside the cell over the cut boundary: the nodes' mean or, when that
// does not give every tetrahedron more than `min_volume`, the best of a fixed grid of
// parametric positions (the one whose smallest tetrahedron is largest). Whether the result is
// positive is for smallest_tet_volume to say.
CellSplit centre_split(CellType type, const FaceCuts& cuts, const Vec3d* points, double min_volume);

// The first split with every tetrahedron above `min_volume`, for the given cuts: cones from
// the nodes in increasing global order (each first as 5 tetrahedra where that applies), then,
// with `allow_cell_point`, the fan from a point inside (centre_split). False when none is.
bool positive_split(CellType type, const int32_t* global, const Vec3d* points, const FaceCuts& cuts,
                    bool allow_cell_point, double min_volume, CellSplit& split);

}  // namespace hv
