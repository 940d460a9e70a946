// HybridStep: one time step of a hybrid grid in memory, as imported and before preprocessing.
//  - near-body blocks: unstructured mixed-element grids (VTK cell types and node order), each
//    with its own points and point/cell arrays; blocks may overlap each other;
//  - the off-body AMR hierarchy: Cartesian patches given as integer index boxes per level,
//    level 0 covering the domain, refinement ratio per level, point- or cell-centred arrays.
// validate() checks every invariant the preprocessor relies on and names what is wrong.
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include "core/math.h"
#include "mesh/cell_types.h"

namespace hv {

enum class Association : uint8_t { point, cell };
const char* association_name(Association association);

// A named array of `components` floats per tuple, tuple-major (values[t * components + c]).
struct DataArray {
  std::string name;
  Association association = Association::point;
  int components = 1;
  std::vector<float> values;

  uint64_t tuple_count() const {
    return components > 0 ? values.size() / static_cast<uint64_t>(components) : 0;
  }
};

const DataArray* find_array(const std::vector<DataArray>& arrays, const std::string& name);

// A rigid motion the input declares for a block (CGNS RigidGridMotion): the block's points are
// rotation * r + translation of its reference coordinates r, which `reference` names (two
// steps with the same name move the same coordinates). The preprocessor stores such a block's
// motion relative to step 0 as declared instead of fitting one to the points.
struct DeclaredMotion {
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
  std::array<double, 3> translation{0, 0, 0};
  std::string reference;
};

struct NearBodyBlock {
  std::string name;
  std::vector<Vec3d> points;
  std::vector<uint8_t> cell_types;    // VTK type ids
  std::vector<int64_t> cell_offsets;  // cell c uses connectivity[offsets[c] .. offsets[c+1])
  std::vector<int32_t> connectivity;
  std::vector<DataArray> arrays;         // point and cell arrays
  std::optional<DeclaredMotion> motion;  // when the input declares how the block moved

  NearBodyBlock() : cell_offsets{0} {}
  uint64_t cell_count() const { return cell_types.size(); }
  void add_cell(CellType type, std::initializer_list<int32_t> ids);
  void add_cell(uint8_t vtk_type, const int32_t* ids, int count);
  const int32_t* cell_nodes(uint64_t cell) const {
    return connectivity.data() + cell_offsets[cell];
  }
  int cell_size(uint64_t cell) const {
    return static_cast<int>(cell_offsets[cell + 1] - cell_offsets[cell]);
  }
};

// Inclusive integer cell-index box on one level.
struct IndexBox {
  std::array<int32_t, 3> lo{0, 0, 0};
  std::array<int32_t, 3> hi{-1, -1, -1};

  bool empty() const { return hi[0] < lo[0] || hi[1] < lo[1] || hi[2] < lo[2]; }
  int64_t cell_count() const {
    return empty() ? 0 : int64_t(hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1);
  }
  std::array<int32_t, 3> cell_dims() const {
    return {hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1};
  }
  // The bounds importers hold a box read from a file to: corners within +-kMaxIndex on each
  // axis and at most kMaxCells cells, so that refining by a ratio up to 64, growing by ghost
  // cells and counting cells never overflow.
  static constexpr int32_t kMaxIndex = int32_t(1) << 24;
  static constexpr int64_t kMaxCells = int64_t(1) << 40;
  bool plausible() const {
    for (int a = 0; a < 3; ++a)
      if (lo[a] < -kMaxIndex || lo[a] > kMaxIndex || hi[a] < -kMaxIndex || hi[a] > kMaxIndex)
        return false;
    if (empty()) return false;
    double cells = 1;  // in double: the int64 product of unchecked extents could overflow
    for (int a = 0; a < 3; ++a) cells *= double(hi[a]) - double(lo[a]) + 1;
    return cells <= double(kMaxCells);
  }
  IndexBox intersect(const IndexBox& o) const;
  IndexBox coarsened(int ratio) const;  // the level-below box that holds this one
  IndexBox refined(int ratio) const;
  bool contains(const IndexBox& o) const;
};

struct AmrPatch {
  int32_t level = 0;
  IndexBox box;
  // Cell-centred arrays hold box.cell_count() tuples, point-centred ones (dims + 1) products,
  // x fastest.
  std::vector<DataArray> arrays;

  int64_t expected_tuples(Association association) const;
};

struct AmrHierarchy {
  Vec3d origin;                            // world position of index (0,0,0)'s corner, level 0
  Vec3d spacing{1, 1, 1};                  // level-0 cell size
  std::vector<int32_t> refinement_ratios;  // [l]: ratio between level l and l + 1
  std::vector<AmrPatch> patches;

  bool empty() const { return patches.empty(); }
  int32_t level_count() const;                  // 1 + the highest level any patch uses
  int32_t ratio_to_level(int32_t level) const;  // product of ratios below `level`
  Vec3d level_spacing(int32_t level) const;
  Box3d patch_bounds(const AmrPatch& patch) const;
  uint64_t cell_count() const;
};

struct HybridStep {
  int64_t index = 0;  // position in the series
  double time = 0.0;
  std::vector<NearBodyBlock> blocks;
  AmrHierarchy amr;
};

// Whether inverted and zero-volume cells are problems. The importer leaves them to the
// tetrahedralization, which splits what it can, leaves a few out and refuses a block where
// they are many (mesh/tetrahedralize.h); other callers want every cell positive.
enum class CellVolumeCheck : uint8_t { reject, leave_to_tetrahedralization };

// Problems found in a step, each naming block or patch, element and what is wrong; empty when
// valid. `source` (a file name, "step 3") prefixes every message.
std::vector<std::string> validate(const HybridStep& step, const std::string& source = {},
                                  CellVolumeCheck volumes = CellVolumeCheck::reject);

// Throws hv::Error(invalid_input) listing the first problems when the step is invalid.
void require_valid(const HybridStep& step, const std::string& source = {},
                   CellVolumeCheck volumes = CellVolumeCheck::reject);

}  // namespace hv
