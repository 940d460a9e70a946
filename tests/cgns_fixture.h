// CGNS files and AMReX plotfiles written here with the CGNS library's own calls and plain file
// output (not through hv's writers), with the same data as a HybridStep "truth" that the tests
// also write as VTK XML: three overlapping zones (a MIXED section; one section per type with a
// face section after them; a structured block) holding all four cell types, steps of rigid
// motion (rotation with translation, one zone in degrees), vertex and cell fields, cell-centred
// IBLANK, and a three-level AMR off the body.
#pragma once

#include <cgnslib.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "mesh/cell_geometry.h"
#include "mesh/hybrid_step.h"

namespace hv::test {

#define HV_CG(call) REQUIRE((call) == CG_OK)

// ---- cells of a lattice ----------------------------------------------------------------------

// A lattice of nx*ny*nz cubes over [lo, lo + size]: points i fastest; cube (i, j, k) becomes a
// hexahedron, two wedges, six Kuhn tetrahedra or six pyramids around an added centre point by
// (i + j + k) % 4. Every face diagonal runs from a face's lowest lattice corner to its highest,
// so the cells meet conformingly. Cells are in VTK order, positively oriented.
struct LatticeBlock {
  NearBodyBlock block;
  int nx = 0, ny = 0, nz = 0;
};

inline LatticeBlock lattice_block(const std::string& name, Vec3d lo, Vec3d size, int nx, int ny,
                                  int nz) {
  LatticeBlock out;
  out.nx = nx, out.ny = ny, out.nz = nz;
  NearBodyBlock& b = out.block;
  b.name = name;
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i)
        b.points.push_back(
            {lo.x + size.x * i / nx, lo.y + size.y * j / ny, lo.z + size.z * k / nz});
  auto id = [&](int i, int j, int k) { return int32_t(i + (nx + 1) * (j + (ny + 1) * k)); };
  auto add_positive = [&](CellType type, std::vector<int32_t> ids) {
    Vec3d nodes[8];
    for (size_t n = 0; n < ids.size(); ++n) nodes[n] = b.points[size_t(ids[n])];
    if (cell_signed_volume(type, nodes) < 0) flip_cell_orientation(type, ids.data());
    b.add_cell(static_cast<uint8_t>(type), ids.data(), int(ids.size()));
  };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int32_t c[2][2][2] = {
            {{id(i, j, k), id(i, j, k + 1)}, {id(i, j + 1, k), id(i, j + 1, k + 1)}},
            {{id(i + 1, j, k), id(i + 1, j, k + 1)},
             {id(i + 1, j + 1, k), id(i + 1, j + 1, k + 1)}}};
        auto at = [&](int x, int y, int z) { return c[x][y][z]; };
        switch ((i + j + k) % 4) {
          case 0:
            add_positive(CellType::hexahedron,
                         {at(0, 0, 0), at(1, 0, 0), at(1, 1, 0), at(0, 1, 0), at(0, 0, 1),
                          at(1, 0, 1), at(1, 1, 1), at(0, 1, 1)});
            break;
          case 1:  // two prisms along z, split on the bottom's (0,0)-(1,1) diagonal
            add_positive(CellType::wedge, {at(0, 0, 0), at(1, 1, 0), at(1, 0, 0), at(0, 0, 1),
                                           at(1, 1, 1), at(1, 0, 1)});
            add_positive(CellType::wedge, {at(0, 0, 0), at(0, 1, 0), at(1, 1, 0), at(0, 0, 1),
                                           at(0, 1, 1), at(1, 1, 1)});
            break;
          case 2: {  // six tetrahedra along the monotone paths from (0,0,0) to (1,1,1)
            const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                     {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
            for (const auto& p : perms) {
              int v[3] = {0, 0, 0};
              std::vector<int32_t> ids{at(0, 0, 0)};
              for (int s = 0; s < 2; ++s) {
                v[p[s]] = 1;
                ids.push_back(at(v[0], v[1], v[2]));
              }
              ids.push_back(at(1, 1, 1));
              add_positive(CellType::tetra, ids);
            }
            break;
          }
          default: {  // six pyramids on the faces around the centre
            b.points.push_back({lo.x + size.x * (i + 0.5) / nx, lo.y + size.y * (j + 0.5) / ny,
                                lo.z + size.z * (k + 0.5) / nz});
            const int32_t centre = int32_t(b.points.size() - 1);
            const int faces[6][4][3] = {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}},
                                        {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}},
                                        {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}},
                                        {{0, 1, 0}, {1, 1, 0}, {1, 1, 1}, {0, 1, 1}},
                                        {{0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {0, 0, 1}},
                                        {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}}};
            for (const auto& f : faces) {
              std::vector<int32_t> ids;
              for (const auto& q : f) ids.push_back(at(q[0], q[1], q[2]));
              ids.push_back(centre);
              add_positive(CellType::pyramid, ids);
            }
          }
        }
      }
  return out;
}

// CGNS node order of a VTK-ordered cell (PENTA_6's triangles wind the other way), 1-based.
inline std::vector<cgsize_t> cgns_nodes(CellType type, const int32_t* vtk) {
  if (type == CellType::wedge)
    return {vtk[0] + 1, vtk[2] + 1, vtk[1] + 1, vtk[3] + 1, vtk[5] + 1, vtk[4] + 1};
  std::vector<cgsize_t> out;
  for (int k = 0; k < cell_node_count(type); ++k) out.push_back(vtk[k] + 1);
  return out;
}

inline CGNS_ENUMT(ElementType_t) cgns_type(CellType type) {
  switch (type) {
    case CellType::tetra:
      return CGNS_ENUMV(TETRA_4);
    case CellType::pyramid:
      return CGNS_ENUMV(PYRA_5);
    case CellType::wedge:
      return CGNS_ENUMV(PENTA_6);
    case CellType::hexahedron:
      return CGNS_ENUMV(HEXA_8);
  }
  return CGNS_ENUMV(ElementTypeNull);
}

inline void write_coords(int fn, int B, int Z, const std::vector<Vec3d>& points) {
  const char* names[3] = {"CoordinateX", "CoordinateY", "CoordinateZ"};
  for (int a = 0; a < 3; ++a) {
    std::vector<double> v;
    for (const Vec3d& p : points) v.push_back(p[a]);
    int C = 0;
    HV_CG(cg_coord_write(fn, B, Z, CGNS_ENUMV(RealDouble), names[a], v.data(), &C));
  }
}

// One MIXED section of all the block's cells (cg_poly_section_write with ElementStartOffset).
inline void write_mixed_section(int fn, int B, int Z, const NearBodyBlock& block, cgsize_t first,
                                const char* name = "Mixed") {
  std::vector<cgsize_t> elements, offsets{0};
  for (uint64_t c = 0; c < block.cell_count(); ++c) {
    const CellType type = CellType(block.cell_types[c]);
    elements.push_back(cgns_type(type));
    for (cgsize_t n : cgns_nodes(type, block.cell_nodes(c))) elements.push_back(n);
    offsets.push_back(cgsize_t(elements.size()));
  }
  int S = 0;
  HV_CG(cg_poly_section_write(fn, B, Z, name, CGNS_ENUMV(MIXED), first,
                              first + cgsize_t(block.cell_count()) - 1, 0, elements.data(),
                              offsets.data(), &S));
}

inline void write_pointers(const char* name, const std::vector<std::string>& names) {
  std::vector<char> text(32 * names.size(), ' ');
  for (size_t s = 0; s < names.size(); ++s)
    std::copy(names[s].begin(), names[s].end(), text.begin() + long(32 * s));
  const cgsize_t dims[2] = {32, cgsize_t(names.size())};
  HV_CG(cg_array_write(name, CGNS_ENUMV(Character), 2, dims, text.data()));
}

// ---- the series fixture ----------------------------------------------------------------------

struct ZoneMotion {
  int axis = 2;               // rotation about x (0) or z (2)
  double angle_per_step = 0;  // radians
  bool degrees = false;       // written in degrees with DimensionalUnits
  Vec3d origin;               // rotation centre before the motion
  Vec3d shift_per_step;       // where the centre goes: origin + step * shift
};

inline Vec3d apply_motion(const ZoneMotion& m, int step, const Vec3d& p) {
  const double a = m.angle_per_step * step, c = std::cos(a), s = std::sin(a);
  const Vec3d q = p - m.origin;
  const Vec3d r = m.axis == 2 ? Vec3d{c * q.x - s * q.y, s * q.x + c * q.y, q.z}
                              : Vec3d{q.x, c * q.y - s * q.z, s * q.y + c * q.z};
  return r + m.origin + m.shift_per_step * double(step);
}

inline float fixture_pressure(const Vec3d& p) {
  return float(0.5 + 0.3 * std::sin(1.3 * p.x) * std::cos(0.9 * p.y) + 0.1 * p.z);
}
inline Vec3d fixture_velocity(const Vec3d& p) {
  return {std::sin(p.y), std::cos(p.x), 0.2 * p.z};
}

struct SeriesFixture {
  std::vector<HybridStep> truth;  // what a reader must return, step by step (zones by name)
  std::string cgns;               // the CGNS file
  std::vector<std::string> plotfiles;
};

// Writes a plotfile of `amr` (cell arrays; 3 components as x_/y_/z_) as AMReX lays it out.
inline void write_test_plotfile(const AmrHierarchy& amr, double time, const std::string& dir,
                                const IndexBox& domain0) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  std::vector<std::string> vars;
  std::vector<std::pair<std::string, int>> from;
  for (const DataArray& a : amr.patches.front().arrays)
    for (int c = 0; c < a.components; ++c) {
      vars.push_back(a.components == 1 ? a.name : fmt::format("{}_{}", char('x' + c), a.name));
      from.emplace_back(a.name, c);
    }
  const int levels = amr.level_count();
  auto box = [](const IndexBox& b) {
    return fmt::format("(({},{},{}) ({},{},{}) (0,0,0))", b.lo[0], b.lo[1], b.lo[2], b.hi[0],
                       b.hi[1], b.hi[2]);
  };
  std::string h = fmt::format("HyperCLaw-V1.1\n{}\n", vars.size());
  for (const auto& v : vars) h += v + "\n";
  const Vec3d lo = amr.origin;
  const Vec3d hi =
      amr.origin + Vec3d(domain0.hi[0] + 1, domain0.hi[1] + 1, domain0.hi[2] + 1) * amr.spacing;
  h += fmt::format("3\n{:.17g}\n{}\n{:.17g} {:.17g} {:.17g} \n{:.17g} {:.17g} {:.17g} \n", time,
                   levels - 1, lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
  for (int l = 0; l + 1 < levels; ++l) h += fmt::format("{} ", amr.refinement_ratios[size_t(l)]);
  h += "\n";
  for (int l = 0; l < levels; ++l) h += box(domain0.refined(amr.ratio_to_level(l))) + " ";
  h += "\n";
  for (int l = 0; l < levels; ++l) h += "0 ";
  h += "\n";
  for (int l = 0; l < levels; ++l) {
    const Vec3d d = amr.level_spacing(l);
    h += fmt::format("{:.17g} {:.17g} {:.17g} \n", d.x, d.y, d.z);
  }
  h += "0\n0\n";
  for (int l = 0; l < levels; ++l) {
    std::vector<const AmrPatch*> patches;
    for (const AmrPatch& p : amr.patches)
      if (p.level == l) patches.push_back(&p);
    const Vec3d d = amr.level_spacing(l);
    h += fmt::format("{} {} {:.17g}\n0\n", l, patches.size(), time);
    for (const AmrPatch* p : patches)
      for (int a = 0; a < 3; ++a)
        h += fmt::format("{:.17g} {:.17g}\n", lo[a] + p->box.lo[a] * d[a],
                         lo[a] + (p->box.hi[a] + 1) * d[a]);
    h += fmt::format("Level_{}/Cell\n", l);
    const std::string level_dir = fmt::format("{}/Level_{}", dir, l);
    fs::create_directories(level_dir);
    std::ofstream data(level_dir + "/Cell_D_00000", std::ios::binary);
    std::string cell_h = fmt::format("1\n0\n{}\n0\n({} 0\n", vars.size(), patches.size());
    for (const AmrPatch* p : patches) cell_h += box(p->box) + "\n";
    cell_h += fmt::format(")\n{}\n", patches.size());
    for (const AmrPatch* p : patches) {
      cell_h += fmt::format("FabOnDisk: Cell_D_00000 {}\n", uint64_t(data.tellp()));
      data << "FAB ((8, (64 11 52 0 1 12 0 1023)),(8, (8 7 6 5 4 3 2 1)))" << box(p->box) << " "
           << vars.size() << "\n";
      for (const auto& [name, c] : from) {
        const DataArray* a = find_array(p->arrays, name);
        for (uint64_t t = 0; t < a->tuple_count(); ++t) {
          const double v = a->values[t * uint64_t(a->components) + uint64_t(c)];
          data.write(reinterpret_cast<const char*>(&v), sizeof v);
        }
      }
    }
    std::ofstream(level_dir + "/Cell_H") << cell_h;
  }
  std::ofstream(dir + "/Header") << h;
}

// The three-level AMR of step `step`: level 0 over [-1, 4] x [-1, 3] x [-1, 3] (h = 0.5), a
// level-1 patch and a level-2 patch inside it, cell-centred pressure and Velocity.
inline AmrHierarchy fixture_amr(IndexBox* domain0) {
  AmrHierarchy amr;
  amr.origin = {-1, -1, -1};
  amr.spacing = {0.5, 0.5, 0.5};
  amr.refinement_ratios = {2, 2};
  auto patch = [&](int level, IndexBox box) {
    AmrPatch p;
    p.level = level;
    p.box = box;
    DataArray pressure{"pressure", Association::cell, 1, {}};
    DataArray velocity{"Velocity", Association::cell, 3, {}};
    const Vec3d h = amr.level_spacing(level);
    for (int k = box.lo[2]; k <= box.hi[2]; ++k)
      for (int j = box.lo[1]; j <= box.hi[1]; ++j)
        for (int i = box.lo[0]; i <= box.hi[0]; ++i) {
          const Vec3d c = amr.origin + Vec3d(i + 0.5, j + 0.5, k + 0.5) * h;
          pressure.values.push_back(fixture_pressure(c));
          const Vec3d v = fixture_velocity(c);
          velocity.values.insert(velocity.values.end(), {float(v.x), float(v.y), float(v.z)});
        }
    p.arrays = {pressure, velocity};
    amr.patches.push_back(p);
  };
  IndexBox d0;
  d0.lo = {0, 0, 0};
  d0.hi = {9, 7, 7};
  *domain0 = d0;
  patch(0, d0);
  IndexBox b1;
  b1.lo = {4, 2, 2};
  b1.hi = {11, 9, 9};
  patch(1, b1);
  IndexBox b2;
  b2.lo = {10, 6, 6};
  b2.hi = {17, 13, 13};
  patch(2, b2);
  return amr;
}

// Writes `dir`/mesh.cgns and `dir`/plt000N for `steps` steps and returns them with the truth.
inline SeriesFixture write_series_fixture(const std::string& dir, int steps) {
  SeriesFixture out;
  std::filesystem::create_directories(dir);
  out.cgns = dir + "/mesh.cgns";
  LatticeBlock mixed = lattice_block("a_mixed", {0, 0, 0}, {2, 1.5, 1.5}, 4, 3, 3);
  LatticeBlock typed = lattice_block("b_typed", {1.2, 0.3, 0.2}, {1.8, 1.5, 1.5}, 4, 3, 3);
  // The typed zone's sections: one per cell type, tetrahedra first, so its cells (and cell
  // data) run in that order.
  {
    NearBodyBlock sorted;
    sorted.name = typed.block.name;
    sorted.points = typed.block.points;
    for (CellType type :
         {CellType::tetra, CellType::pyramid, CellType::wedge, CellType::hexahedron})
      for (uint64_t c = 0; c < typed.block.cell_count(); ++c)
        if (CellType(typed.block.cell_types[c]) == type)
          sorted.add_cell(uint8_t(type), typed.block.cell_nodes(c), typed.block.cell_size(c));
    typed.block = std::move(sorted);
  }
  // The structured zone: 5 x 4 x 4 vertices, gently warped.
  NearBodyBlock structured;
  structured.name = "c_structured";
  const int ni = 5, nj = 4, nk = 4;
  for (int k = 0; k < nk; ++k)
    for (int j = 0; j < nj; ++j)
      for (int i = 0; i < ni; ++i)
        structured.points.push_back({0.5 + 0.5 * i + 0.03 * std::sin(1.0 * j), -0.3 + 0.45 * j,
                                     0.5 + 0.5 * k + 0.04 * std::cos(1.0 * i)});
  auto vid = [&](int i, int j, int k) { return int32_t(i + ni * (j + nj * k)); };
  for (int k = 0; k + 1 < nk; ++k)
    for (int j = 0; j + 1 < nj; ++j)
      for (int i = 0; i + 1 < ni; ++i)
        structured.add_cell(CellType::hexahedron,
                            {vid(i, j, k), vid(i + 1, j, k), vid(i + 1, j + 1, k), vid(i, j + 1, k),
                             vid(i, j, k + 1), vid(i + 1, j, k + 1), vid(i + 1, j + 1, k + 1),
                             vid(i, j + 1, k + 1)});
  const std::vector<NearBodyBlock*> blocks = {&mixed.block, &typed.block, &structured};
  const ZoneMotion motions[3] = {
      {2, 0.1, false, {1, 0.75, 0}, {0, 0, 0.05}},
      {2, 0.1, false, {1, 0.75, 0}, {0, 0, 0.05}},
      {0, 5.0 * M_PI / 180.0, true, {1.5, 0.3, 1.2}, {0, 0, 0}},
  };
  const double dt = 0.25;

  int fn = 0, B = 0;
  HV_CG(cg_set_file_type(CG_FILE_HDF5));
  HV_CG(cg_open(out.cgns.c_str(), CG_MODE_WRITE, &fn));
  HV_CG(cg_base_write(fn, "Base", 3, 3, &B));
  HV_CG(cg_simulation_type_write(fn, B, CGNS_ENUMV(TimeAccurate)));
  for (int z = 0; z < 3; ++z) {
    const NearBodyBlock& block = *blocks[size_t(z)];
    int Z = 0;
    if (z == 2) {
      const cgsize_t size[9] = {ni, nj, nk, ni - 1, nj - 1, nk - 1, 0, 0, 0};
      HV_CG(cg_zone_write(fn, B, block.name.c_str(), size, CGNS_ENUMV(Structured), &Z));
    } else {
      // The zone counts volume cells only; the typed zone's face section comes after them.
      const cgsize_t size[3] = {cgsize_t(block.points.size()), cgsize_t(block.cell_count()), 0};
      HV_CG(cg_zone_write(fn, B, block.name.c_str(), size, CGNS_ENUMV(Unstructured), &Z));
    }
    write_coords(fn, B, Z, block.points);
    if (z == 0) write_mixed_section(fn, B, Z, block, 1);
    if (z == 1) {
      cgsize_t next = 1;
      for (CellType type :
           {CellType::tetra, CellType::pyramid, CellType::wedge, CellType::hexahedron}) {
        std::vector<cgsize_t> elements;
        cgsize_t count = 0;
        for (uint64_t c = 0; c < block.cell_count(); ++c)
          if (CellType(block.cell_types[c]) == type) {
            for (cgsize_t n : cgns_nodes(type, block.cell_nodes(c))) elements.push_back(n);
            ++count;
          }
        int S = 0;
        HV_CG(cg_section_write(fn, B, Z, cell_type_name(type), cgns_type(type), next,
                               next + count - 1, 0, elements.data(), &S));
        next += count;
      }
      // A boundary patch of two triangles: not cells, skipped by the reader.
      const cgsize_t tris[6] = {1, 2, 6, 1, 6, 5};
      int S = 0;
      HV_CG(cg_section_write(fn, B, Z, "Wall", CGNS_ENUMV(TRI_3), next, next + 1, 0, tris, &S));
    }
  }

  // Steps: motion, vertex and cell solutions, and the truth.
  std::vector<double> times;
  std::vector<std::vector<std::string>> motion_names(3), vertex_names(3), cell_names(3);
  for (int s = 0; s < steps; ++s) {
    HybridStep truth;
    truth.index = s;
    truth.time = dt * s;
    times.push_back(truth.time);
    for (int z = 0; z < 3; ++z) {
      const int Z = z + 1;
      const NearBodyBlock& block = *blocks[size_t(z)];
      const ZoneMotion& m = motions[z];
      const std::string motion = fmt::format("Motion{}", s);
      int R = 0;
      HV_CG(cg_rigid_motion_write(fn, B, Z, motion.c_str(), CGNS_ENUMV(VariableRate), &R));
      HV_CG(cg_goto(fn, B, "Zone_t", Z, "RigidGridMotion_t", R, "end"));
      const double scale = m.degrees ? 180.0 / M_PI : 1.0;
      double angle[3] = {0, 0, 0};
      angle[m.axis] = m.angle_per_step * s * scale;
      const Vec3d after = m.origin + m.shift_per_step * double(s);
      const double origin[6] = {m.origin.x, m.origin.y, m.origin.z, after.x, after.y, after.z};
      const cgsize_t odims[2] = {3, 2}, adims[1] = {3};
      HV_CG(cg_array_write("OriginLocation", CGNS_ENUMV(RealDouble), 2, odims, origin));
      HV_CG(cg_array_write("RigidRotationAngle", CGNS_ENUMV(RealDouble), 1, adims, angle));
      if (m.degrees) {
        HV_CG(cg_goto(fn, B, "Zone_t", Z, "RigidGridMotion_t", R, "end"));
        HV_CG(cg_units_write(CGNS_ENUMV(MassUnitsNull), CGNS_ENUMV(LengthUnitsNull),
                             CGNS_ENUMV(TimeUnitsNull), CGNS_ENUMV(TemperatureUnitsNull),
                             CGNS_ENUMV(Degree)));
      }
      motion_names[size_t(z)].push_back(motion);

      NearBodyBlock t;
      t.name = block.name;
      for (const Vec3d& p : block.points) t.points.push_back(apply_motion(m, s, p));
      DataArray pressure{"pressure", Association::point, 1, {}};
      DataArray velocity{"Velocity", Association::point, 3, {}};
      std::vector<float> vx, vy, vz;
      for (const Vec3d& p : t.points) {
        pressure.values.push_back(fixture_pressure(p));
        const Vec3d v = fixture_velocity(p);
        vx.push_back(float(v.x)), vy.push_back(float(v.y)), vz.push_back(float(v.z));
        velocity.values.insert(velocity.values.end(), {float(v.x), float(v.y), float(v.z)});
      }
      int S = 0, F = 0;
      const std::string vname = fmt::format("Vertex{}", s), cname = fmt::format("Cell{}", s);
      HV_CG(cg_sol_write(fn, B, Z, vname.c_str(), CGNS_ENUMV(Vertex), &S));
      HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), "pressure", pressure.values.data(),
                           &F));
      HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), "VelocityX", vx.data(), &F));
      HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), "VelocityY", vy.data(), &F));
      HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), "VelocityZ", vz.data(), &F));
      // Cell data and blanking: the mixed zone blanks a different seventh of its cells each step.
      std::vector<float> density;
      std::vector<int> iblank;
      DataArray kept_density{"density", Association::cell, 1, {}};
      for (uint64_t c = 0; c < block.cell_count(); ++c) {
        density.push_back(float(1.0 + 0.01 * double(c) + 0.05 * s));
        const bool hole = z == 0 && (c + uint64_t(s)) % 7 == 0;
        iblank.push_back(hole ? 0 : (c % 5 == 0 ? -1 : 1));  // -1: a fringe cell, kept
        if (hole) continue;
        t.add_cell(block.cell_types[c], block.cell_nodes(c), block.cell_size(c));
        kept_density.values.push_back(density.back());
      }
      HV_CG(cg_sol_write(fn, B, Z, cname.c_str(), CGNS_ENUMV(CellCenter), &S));
      HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealDouble), "density",
                           std::vector<double>(density.begin(), density.end()).data(), &F));
      HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(Integer), "IBLANK", iblank.data(), &F));
      vertex_names[size_t(z)].push_back(vname);
      cell_names[size_t(z)].push_back(cname);
      t.arrays = {pressure, velocity, kept_density};
      truth.blocks.push_back(std::move(t));
    }
    IndexBox domain0;
    truth.amr = fixture_amr(&domain0);
    const std::string plt = fmt::format("{}/plt{:04d}", dir, s);
    write_test_plotfile(truth.amr, truth.time, plt, domain0);
    out.plotfiles.push_back(plt);
    out.truth.push_back(std::move(truth));
  }
  HV_CG(cg_biter_write(fn, B, "TimeIterValues", steps));
  HV_CG(cg_goto(fn, B, "BaseIterativeData_t", 1, "end"));
  const cgsize_t n[1] = {steps};
  HV_CG(cg_array_write("TimeValues", CGNS_ENUMV(RealDouble), 1, n, times.data()));
  for (int z = 0; z < 3; ++z) {
    HV_CG(cg_ziter_write(fn, B, z + 1, "ZoneIterativeData"));
    HV_CG(cg_goto(fn, B, "Zone_t", z + 1, "ZoneIterativeData_t", 1, "end"));
    write_pointers("RigidGridMotionPointers", motion_names[size_t(z)]);
    write_pointers("FlowSolutionPointers", vertex_names[size_t(z)]);
    write_pointers("FlowSolutionCellCenterPointers", cell_names[size_t(z)]);
  }
  HV_CG(cg_close(fn));
  return out;
}

}  // namespace hv::test
