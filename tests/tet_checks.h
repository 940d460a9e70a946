// Checks of a tetrahedralized block shared by the warped-cell tests: positivity, conformity,
// and that a split's boundary triangles lie on its cell's faces.
#pragma once

#include <algorithm>
#include <array>
#include <map>
#include <set>
#include <vector>

#include <catch2/catch.hpp>

#include "mesh/cell_geometry.h"
#include "mesh/tetrahedralize.h"

namespace hv::test {

inline double tet_volume(const TetBlock& out, const Tet& t) {
  return tet_signed_volume(out.points[size_t(t.v[0])], out.points[size_t(t.v[1])],
                           out.points[size_t(t.v[2])], out.points[size_t(t.v[3])]);
}

using Triangle = std::array<int32_t, 3>;

// Every triangle of every tetrahedron with the number of tetrahedra that hold it.
inline std::map<Triangle, int> triangle_counts(const std::vector<Tet>& tets) {
  static const int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  std::map<Triangle, int> counts;
  for (const Tet& t : tets)
    for (const auto& f : kFace) {
      Triangle tri{t.v[f[0]], t.v[f[1]], t.v[f[2]]};
      std::sort(tri.begin(), tri.end());
      ++counts[tri];
    }
  return counts;
}

// The face of `cell` that triangle `tri` of its split lies on (its points are the face's
// nodes, or a Steiner point made from exactly those nodes), or -1.
inline int face_of(const NearBodyBlock& block, uint64_t cell, const TetBlock& out,
                   const Triangle& tri) {
  const CellType type = static_cast<CellType>(block.cell_types[cell]);
  const CellFaces& faces = cell_faces(type);
  const int32_t* ids = block.cell_nodes(cell);
  for (int f = 0; f < faces.count; ++f) {
    std::set<int32_t> face;
    for (int i = 0; i < faces.size[f]; ++i) face.insert(ids[faces.nodes[f][i]]);
    bool inside = true;
    for (int32_t v : tri) {
      if (face.count(v)) continue;
      const uint64_t s = static_cast<uint64_t>(v) - out.source_point_count;
      if (static_cast<uint64_t>(v) < out.source_point_count ||
          s + 1 >= out.steiner_offsets.size()) {
        inside = false;
        break;
      }
      const std::set<int32_t> sources(out.steiner_nodes.begin() + out.steiner_offsets[s],
                                      out.steiner_nodes.begin() + out.steiner_offsets[s + 1]);
      inside = sources == face;
      if (!inside) break;
    }
    if (inside) return f;
  }
  return -1;
}

inline bool on_a_face(const NearBodyBlock& block, uint64_t cell, const TetBlock& out,
                      const Triangle& tri) {
  return face_of(block, cell, out, tri) >= 0;
}

// Conformity and positivity of a block's split: every tetrahedron positive, every triangle in
// at most two, and one held by a single tetrahedron lies on a face of its cell that no other
// cell with tetrahedra shares (the block's boundary, or a face of a cell left out).
inline void check_conforming(const NearBodyBlock& block, const TetBlock& out) {
  for (const Tet& t : out.tets) REQUIRE(tet_volume(out, t) > 0.0);
  std::vector<uint8_t> has_tets(block.cell_count(), 0);
  for (int32_t c : out.tet_cell) has_tets[size_t(c)] = 1;
  std::map<std::vector<int32_t>, std::vector<uint64_t>> face_cells;
  auto face_key = [&](uint64_t cell, int f) {
    const CellFaces& faces = cell_faces(static_cast<CellType>(block.cell_types[cell]));
    std::vector<int32_t> key;
    for (int i = 0; i < faces.size[f]; ++i)
      key.push_back(block.cell_nodes(cell)[faces.nodes[f][i]]);
    std::sort(key.begin(), key.end());
    return key;
  };
  for (uint64_t c = 0; c < block.cell_count(); ++c) {
    const CellFaces& faces = cell_faces(static_cast<CellType>(block.cell_types[c]));
    for (int f = 0; f < faces.count; ++f) face_cells[face_key(c, f)].push_back(c);
  }
  std::map<Triangle, std::vector<int32_t>> holders;
  static const int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  for (size_t t = 0; t < out.tets.size(); ++t)
    for (const auto& f : kFace) {
      Triangle tri{out.tets[t].v[f[0]], out.tets[t].v[f[1]], out.tets[t].v[f[2]]};
      std::sort(tri.begin(), tri.end());
      holders[tri].push_back(out.tet_cell[t]);
    }
  for (const auto& [tri, cells] : holders) {
    REQUIRE(cells.size() <= 2);
    if (cells.size() == 2) continue;
    const auto cell = static_cast<uint64_t>(cells[0]);
    const int f = face_of(block, cell, out, tri);
    INFO("triangle " << tri[0] << " " << tri[1] << " " << tri[2] << " of cell " << cell);
    REQUIRE(f >= 0);
    for (uint64_t other : face_cells[face_key(cell, f)])
      if (other != cell) REQUIRE(!has_tets[other]);
  }
}

}  // namespace hv::test
