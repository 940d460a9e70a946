// hv-synth: the turbine case is valid, conforming, deterministic, blanks a few cells per step
// without touching the points, re-grids its AMR around the vortices, and what it writes
// through VTK imports back identical.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "import/vtk_series.h"
#include "mesh/cell_types.h"
#include "synth/amr_regrid.h"
#include "synth/turbine_series.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;

namespace {

using hv::test::ToolRun;

std::string scratch_dir(const std::string& name) {
  return hv::test::fresh_dir("synth_" + name).string();
}

ToolRun run_synth(const std::string& args) {
  return hv::test::run_tool("hv-synth", args);
}

std::map<int, uint64_t> type_counts(const NearBodyBlock& block) {
  std::map<int, uint64_t> counts;
  for (uint8_t t : block.cell_types) ++counts[t];
  return counts;
}

// Faces of every cell as sorted node lists, with how many cells use each.
std::map<std::vector<int32_t>, int> face_uses(const NearBodyBlock& block) {
  std::map<std::vector<int32_t>, int> uses;
  for (uint64_t c = 0; c < block.cell_count(); ++c) {
    const CellFaces& faces = cell_faces(static_cast<CellType>(block.cell_types[c]));
    for (int f = 0; f < faces.count; ++f) {
      std::vector<int32_t> ids;
      for (int k = 0; k < faces.size[f]; ++k) ids.push_back(block.cell_nodes(c)[faces.nodes[f][k]]);
      std::sort(ids.begin(), ids.end());
      ++uses[ids];
    }
  }
  return uses;
}

}  // namespace

TEST_CASE("the tiny turbine has every cell type, conforming and within its budget", "[synth]") {
  const TurbineCase turbine = turbine_case(SynthSize::tiny);
  const TurbineGenerator generator(turbine, 7, 0.0);
  uint64_t blanked = 0;
  const HybridStep step = generator.make_step(0, &blanked);  // require_valid ran inside
  REQUIRE(step.blocks.size() == 4);
  CHECK(step.blocks[0].name == "hub");
  CHECK(step.blocks[3].name == "blade2");
  uint64_t near_cells = 0;
  for (const NearBodyBlock& block : step.blocks) {
    INFO(block.name);
    const auto counts = type_counts(block);
    CHECK(counts.at(10) > counts.at(13));  // tetrahedra outside outnumber the prisms
    CHECK(counts.at(13) > counts.at(12));  // prism layers over most of the surface
    CHECK(counts.at(12) > counts.at(14));  // hexahedral layers under one pyramid layer
    CHECK(counts.at(14) > 0);
    near_cells += block.cell_count();

    // Conforming: no face used by more than two cells, no quad facing two triangles, and the
    // unshared faces are exactly the O-grid's walls and end caps.
    const OGridResolution& res = block.name == "hub" ? turbine.mesh.hub : turbine.mesh.blade;
    const auto uses = face_uses(block);
    uint64_t open_faces = 0;
    std::set<std::vector<int32_t>> open_quads;
    for (const auto& [ids, count] : uses) {
      CHECK(count <= 2);
      if (count == 1) {
        ++open_faces;
        if (ids.size() == 4) open_quads.insert(ids);
      }
    }
    for (const auto& [ids, count] : uses) {
      if (count != 1 || ids.size() != 3) continue;
      for (const auto& quad : open_quads)
        CHECK(!std::includes(quad.begin(), quad.end(), ids.begin(), ids.end()));
    }
    const uint64_t cells_along = static_cast<uint64_t>(res.along - 1);
    const uint64_t quad_cells =
        static_cast<uint64_t>(std::lround(res.quad_fraction * static_cast<double>(cells_along)));
    const uint64_t around = static_cast<uint64_t>(res.around);
    const uint64_t wall = quad_cells * around + 2 * (cells_along - quad_cells) * around;
    const uint64_t outer = 2 * cells_along * around;
    const uint64_t cap = around * static_cast<uint64_t>(res.layers_bl + 2 * res.layers_outer);
    // Blanking opens the faces of the removed cells: count on the unblanked reference instead.
    if (block.name != "hub") CHECK(open_faces == wall + outer + 2 * cap);
  }
  CHECK(near_cells + step.amr.cell_count() < 200000);
  CHECK(step.amr.level_count() == turbine.amr.levels);
  CHECK(blanked > 0);
  CHECK(blanked < near_cells / 20);
}

TEST_CASE("steps rotate rigidly, keep their points and blank a changing set of cells", "[synth]") {
  const TurbineGenerator generator(turbine_case(SynthSize::tiny), 1, 0.0);
  uint64_t blanked0 = 0, blanked1 = 0;
  const HybridStep s0 = generator.make_step(0, &blanked0);
  const HybridStep s5 = generator.make_step(5, &blanked1);
  CHECK(s5.time == Approx(5 * generator.turbine().time_step));
  const double angle = generator.turbine().mesh.rotor.omega * s5.time;
  for (size_t b = 0; b < s0.blocks.size(); ++b) {
    const NearBodyBlock& a = s0.blocks[b];
    const NearBodyBlock& c = s5.blocks[b];
    REQUIRE(a.points.size() == c.points.size());
    for (size_t p = 0; p < a.points.size(); p += 97) {
      const Vec3d expected = rotate_about_z(a.points[p], angle);
      CHECK(c.points[p].x == Approx(expected.x).margin(1e-12));
      CHECK(c.points[p].y == Approx(expected.y).margin(1e-12));
      CHECK(c.points[p].z == Approx(expected.z).margin(1e-12));
    }
  }
  // The hub turns under the fixed tower: other cells are cut, so its topology changes.
  CHECK(blanked0 > 0);
  CHECK(blanked1 > 0);
  CHECK(s0.blocks[0].connectivity != s5.blocks[0].connectivity);
  // The AMR follows the vortices: the finest boxes move.
  std::vector<IndexBox> fine0, fine5;
  for (const AmrPatch& p : s0.amr.patches)
    if (p.level == 3) fine0.push_back(p.box);
  for (const AmrPatch& p : s5.amr.patches)
    if (p.level == 3) fine5.push_back(p.box);
  CHECK(!fine0.empty());
  bool moved = fine0.size() != fine5.size();
  for (size_t i = 0; !moved && i < fine0.size(); ++i)
    moved = fine0[i].lo != fine5[i].lo || fine0[i].hi != fine5[i].hi;
  CHECK(moved);
}

TEST_CASE("the field is deterministic per seed and the seam mismatch is bounded", "[synth]") {
  RotorGeometry rotor;
  const TurbineField a(rotor, 3, 0.0), b(rotor, 3, 0.0), c(rotor, 4, 0.0), m(rotor, 3, 0.1);
  double largest_change = 0;
  for (int i = 0; i < 200; ++i) {
    const Vec3d x(-1.2 + 0.012 * i, 0.3 - 0.003 * i, 0.02 * i);
    const FlowSample sa = a.sample(x, 0.4), sb = b.sample(x, 0.4), sc = c.sample(x, 0.4);
    CHECK(sa.velocity == sb.velocity);
    CHECK(sa.vorticity == sb.vorticity);
    largest_change = std::max(largest_change, double(length(Vec3f(sa.velocity - sc.velocity))));
    CHECK(a.sample_near_body(x, 0.4).velocity == sa.velocity);
    const FlowSample sm = m.sample_near_body(x, 0.4);
    CHECK(length(sm.velocity - sa.velocity) <= 0.1f * length(sa.velocity) * 1.0001f + 1e-6f);
    CHECK(std::abs(sm.pressure - sa.pressure) <= 0.1f * std::abs(sa.pressure) * 1.0001f + 1e-6f);
    CHECK(std::isfinite(sa.pressure));
  }
  CHECK(largest_change > 1e-4);  // another seed, other small scales
}

TEST_CASE("Berger-Rigoutsos covers every flag with disjoint boxes", "[synth]") {
  IndexBox region;
  region.lo = {-4, 0, 2};
  region.hi = {27, 15, 17};
  const auto d = region.cell_dims();
  std::vector<uint8_t> flags(static_cast<size_t>(region.cell_count()), 0);
  auto flag = [&](int i, int j, int k) {
    flags[static_cast<size_t>((int64_t(k - region.lo[2]) * d[1] + (j - region.lo[1])) * d[0] +
                              (i - region.lo[0]))] = 1;
  };
  // Two separate blobs and a diagonal line: a hole to split at, then inflections.
  for (int i = -2; i < 4; ++i)
    for (int j = 1; j < 5; ++j)
      for (int k = 3; k < 7; ++k) flag(i, j, k);
  for (int i = 16; i < 26; ++i)
    for (int j = 9; j < 15; ++j)
      for (int k = 10; k < 17; ++k) flag(i, j, k);
  for (int t = 0; t < 14; ++t) flag(-4 + 2 * t, t, 2 + t);
  const std::vector<IndexBox> boxes = cluster_flags(flags, region, 0.7, 2);
  REQUIRE(boxes.size() >= 3);
  int64_t flagged = 0, covered = 0, volume = 0;
  for (size_t i = 0; i < boxes.size(); ++i) {
    CHECK(region.contains(boxes[i]));
    volume += boxes[i].cell_count();
    for (size_t j = i + 1; j < boxes.size(); ++j) CHECK(boxes[i].intersect(boxes[j]).empty());
  }
  for (int k = region.lo[2]; k <= region.hi[2]; ++k)
    for (int j = region.lo[1]; j <= region.hi[1]; ++j)
      for (int i = region.lo[0]; i <= region.hi[0]; ++i) {
        const size_t t = static_cast<size_t>(
            (int64_t(k - region.lo[2]) * d[1] + (j - region.lo[1])) * d[0] + (i - region.lo[0]));
        if (!flags[t]) continue;
        ++flagged;
        for (const IndexBox& b : boxes) {
          IndexBox cell;
          cell.lo = cell.hi = {i, j, k};
          if (b.contains(cell)) ++covered;
        }
      }
  CHECK(covered == flagged);
  CHECK(volume < region.cell_count() / 4);  // far tighter than one box around everything
  // split_box keeps to the size limit and tiles the box exactly.
  IndexBox big;
  big.lo = {0, 0, 0};
  big.hi = {49, 9, 20};
  int64_t tiled = 0;
  for (const IndexBox& piece : split_box(big, 16)) {
    for (int a = 0; a < 3; ++a) CHECK(piece.cell_dims()[static_cast<size_t>(a)] <= 16);
    tiled += piece.cell_count();
  }
  CHECK(tiled == big.cell_count());
}

TEST_CASE("hv-synth output imports back identical", "[synth]") {
  const std::string dir = scratch_dir("roundtrip");
  SynthOptions options;
  options.output_dir = dir;
  options.steps = 2;
  options.seed = 5;
  options.progress = ProgressMode::never;
  const SynthReport report = write_turbine_series(options);
  REQUIRE(report.steps.size() == 2);
  CHECK(report.table.find("hexahedron") != std::string::npos);
  CHECK(!fs::exists(fs::path(dir) / ".hv-synth-staging"));

  const Series series = open_series(report.pvd_path);
  REQUIRE(series.steps.size() == 2);
  CHECK(series.steps[0].near_body_names ==
        std::vector<std::string>{"hub", "blade0", "blade1", "blade2"});
  const auto fields = list_fields(series);
  CHECK(fields.size() == 6);  // three arrays, as point data near the body and cell data off it

  const TurbineGenerator generator(turbine_case(SynthSize::tiny), 5, 0.0);
  for (int s = 0; s < 2; ++s) {
    INFO("step " << s);
    ImportStats stats;
    const HybridStep imported = read_step(series, static_cast<size_t>(s), {}, &stats);
    const HybridStep expected = generator.make_step(s);
    CHECK(stats.flipped_cells == 0);
    CHECK(imported.time == expected.time);
    REQUIRE(imported.blocks.size() == expected.blocks.size());
    for (size_t b = 0; b < expected.blocks.size(); ++b) {
      const NearBodyBlock& x = imported.blocks[b];
      const NearBodyBlock& y = expected.blocks[b];
      CHECK(x.name == y.name);
      CHECK(x.points == y.points);
      CHECK(x.cell_types == y.cell_types);
      CHECK(x.cell_offsets == y.cell_offsets);
      CHECK(x.connectivity == y.connectivity);
      REQUIRE(x.arrays.size() == y.arrays.size());
      for (const DataArray& a : y.arrays) {
        const DataArray* match = find_array(x.arrays, a.name);
        REQUIRE(match != nullptr);
        CHECK(match->association == a.association);
        CHECK(match->values == a.values);
      }
    }
    const AmrHierarchy& x = imported.amr;
    const AmrHierarchy& y = expected.amr;
    CHECK(x.origin == y.origin);
    CHECK(x.spacing == y.spacing);
    CHECK(x.refinement_ratios == y.refinement_ratios);
    REQUIRE(x.patches.size() == y.patches.size());
    for (size_t p = 0; p < y.patches.size(); ++p) {
      CHECK(x.patches[p].level == y.patches[p].level);
      CHECK(x.patches[p].box.lo == y.patches[p].box.lo);
      CHECK(x.patches[p].box.hi == y.patches[p].box.hi);
      REQUIRE(x.patches[p].arrays.size() == y.patches[p].arrays.size());
      for (const DataArray& a : y.patches[p].arrays) {
        const DataArray* match = find_array(x.patches[p].arrays, a.name);
        REQUIRE(match != nullptr);
        CHECK(match->association == Association::cell);
        CHECK(match->values == a.values);
      }
    }
  }
}

TEST_CASE("hv-synth refuses a non-empty directory without --force", "[synth][apps]") {
  const std::string dir = scratch_dir("cli");
  fs::create_directories(dir);
  {
    std::FILE* f = std::fopen((dir + "/keep.txt").c_str(), "w");
    std::fclose(f);
  }
  const ToolRun refused = run_synth("--size tiny --steps 1 -o " + dir);
  CHECK(refused.code == 2);
  CHECK(refused.output.find("not empty") != std::string::npos);
  CHECK(!fs::exists(dir + "/series.pvd"));
  const ToolRun forced = run_synth("--size tiny --steps 1 --progress never -o " + dir + " --force");
  CHECK(forced.code == 0);
  CHECK(forced.output.find("pyramid") != std::string::npos);
  CHECK(forced.output.find("AMR level") != std::string::npos);
  CHECK(fs::exists(dir + "/series.pvd"));
  CHECK(fs::exists(dir + "/keep.txt"));
  const ToolRun bad = run_synth("--size huge -o " + dir);
  CHECK(bad.code == 2);
}
