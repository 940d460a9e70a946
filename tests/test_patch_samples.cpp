// AMR patch layout and ghost layers: the view fields as documented in kernels/step_view.h,
// continuity of trilinear sampling across same-level patch boundaries, ghosts from the
// coarser level and clamped at the domain boundary.
#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "amr/patch_samples.h"
#include "core/error.h"

using namespace hv;

namespace {

// Trilinear sampling of one patch view at a world point (what the renderer does).
float sample(const AmrPatchView& view, const std::vector<float>& values, const Vec3f& p) {
  int32_t base[3];
  float t[3];
  for (int a = 0; a < 3; ++a) {
    const float u = (p[a] - view.origin[a]) / view.spacing[a];
    base[a] = std::clamp(static_cast<int32_t>(std::floor(u)), 0, view.dims[a] - 2);
    t[a] = u - static_cast<float>(base[a]);
  }
  float sum = 0.0f;
  for (int corner = 0; corner < 8; ++corner) {
    float w = 1.0f;
    int32_t idx[3];
    for (int a = 0; a < 3; ++a) {
      const int bit = (corner >> a) & 1;
      idx[a] = base[a] + bit;
      w *= bit ? t[a] : 1.0f - t[a];
    }
    sum += w * values[view.sample_offset + static_cast<uint64_t>(idx[0]) +
                      static_cast<uint64_t>(view.dims[0]) *
                          (static_cast<uint64_t>(idx[1]) +
                           static_cast<uint64_t>(view.dims[1]) * static_cast<uint64_t>(idx[2]))];
  }
  return sum;
}

AmrPatch make_patch(int32_t level, IndexBox box) {
  AmrPatch patch;
  patch.level = level;
  patch.box = box;
  return patch;
}

// Fills a cell-centred field from a function of the cell centre (world coordinates).
template <typename Fn>
void fill_cells(const AmrHierarchy& amr, AmrPatch& patch, const std::string& name, Fn&& fn) {
  DataArray array{name, Association::cell, 1, {}};
  const Vec3d h = amr.level_spacing(patch.level);
  for (int32_t k = patch.box.lo[2]; k <= patch.box.hi[2]; ++k)
    for (int32_t j = patch.box.lo[1]; j <= patch.box.hi[1]; ++j)
      for (int32_t i = patch.box.lo[0]; i <= patch.box.hi[0]; ++i)
        array.values.push_back(static_cast<float>(
            fn(amr.origin + Vec3d(i + 0.5, j + 0.5, k + 0.5) * h, Vec3i(i, j, k))));
  patch.arrays.push_back(std::move(array));
}

float at(const AmrPatchView& view, const std::vector<float>& values, int i, int j, int k) {
  return values[view.sample_offset +
                static_cast<uint64_t>(i + view.dims[0] * (j + view.dims[1] * k))];
}

}  // namespace

TEST_CASE("the patch table follows the AmrPatchView contract", "[patch_samples]") {
  AmrHierarchy amr;
  amr.origin = {-1, 0, 2};
  amr.spacing = {0.5, 0.25, 1.0};
  amr.refinement_ratios = {2};
  amr.patches = {make_patch(0, {{0, 0, 0}, {3, 1, 2}}), make_patch(1, {{2, 0, 0}, {5, 1, 1}})};
  const auto cells = layout_patches(amr, Association::cell);
  REQUIRE(cells.size() == 2);
  REQUIRE(cells[0].dims[0] == 6);
  REQUIRE(cells[0].dims[1] == 4);
  REQUIRE(cells[0].dims[2] == 5);
  REQUIRE(cells[0].sample_offset == 0);
  REQUIRE(cells[1].sample_offset == 6 * 4 * 5);
  REQUIRE(cells[1].level == 1);
  REQUIRE(cells[1].spacing == Vec3f(0.25f, 0.125f, 0.5f));
  // Sample (1, 1, 1) is the first own cell's centre.
  REQUIRE(cells[1].origin.x == Approx(-1 + 2 * 0.25 - 0.125));
  REQUIRE(cells[1].origin.y == Approx(0 - 0.0625));
  REQUIRE(cells[1].origin.z == Approx(2 - 0.25));
  REQUIRE(cells[1].bounds.lo == Vec3f(-0.5f, 0.0f, 2.0f));
  REQUIRE(cells[1].bounds.hi == Vec3f(0.5f, 0.25f, 3.0f));

  const auto points = layout_patches(amr, Association::point);
  REQUIRE(points[0].dims[0] == 5);
  REQUIRE(points[0].dims[2] == 4);
  REQUIRE(points[0].origin == Vec3f(-1, 0, 2));
  REQUIRE(points[1].origin == Vec3f(-0.5f, 0.0f, 2.0f));
  REQUIRE(points[1].sample_offset == 5 * 3 * 4);
}

TEST_CASE("sampling is continuous across same-level patch boundaries", "[patch_samples]") {
  AmrHierarchy amr;
  amr.spacing = {0.5, 0.5, 0.5};
  amr.patches = {make_patch(0, {{0, 0, 0}, {3, 3, 3}}), make_patch(0, {{4, 0, 0}, {7, 3, 3}}),
                 make_patch(0, {{0, 4, 0}, {7, 5, 3}})};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  for (AmrPatch& patch : amr.patches)
    fill_cells(amr, patch, "q", [&](const Vec3d&, const Vec3i&) { return noise(rng); });
  const auto layout = layout_patches(amr, Association::cell);
  const auto values = gather_patch_samples(amr, layout, "q");
  REQUIRE(values.size() == layout.back().sample_offset + 10 * 4 * 6);

  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int trial = 0; trial < 200; ++trial) {
    // On the plane x = 2 between patches 0 and 1.
    const Vec3f p(2.0f, 2.0f * unit(rng), 2.0f * unit(rng));
    REQUIRE(layout[0].bounds.contains(p));
    REQUIRE(layout[1].bounds.contains(p));
    REQUIRE(sample(layout[0], values, p) == Approx(sample(layout[1], values, p)).margin(1e-5));
    // On the plane y = 2 between patches 0/1 and 2.
    const Vec3f q(4.0f * unit(rng), 2.0f, 2.0f * unit(rng));
    const AmrPatchView& below = q.x < 2.0f ? layout[0] : layout[1];
    REQUIRE(sample(below, values, q) == Approx(sample(layout[2], values, q)).margin(1e-5));
  }
  // Patch 0's +x ghosts are patch 1's first cells (not a clamped copy of its own).
  for (int k = 1; k <= 4; ++k)
    for (int j = 1; j <= 4; ++j) {
      REQUIRE(at(layout[0], values, 5, j, k) == at(layout[1], values, 1, j, k));
      REQUIRE(at(layout[1], values, 0, j, k) == at(layout[0], values, 4, j, k));
    }
  REQUIRE(at(layout[0], values, 5, 2, 2) != at(layout[0], values, 4, 2, 2));
}

TEST_CASE("ghosts come from the coarser level, or clamp at the domain", "[patch_samples]") {
  AmrHierarchy amr;
  amr.origin = {1, 2, 3};
  amr.spacing = {1, 1, 1};
  amr.refinement_ratios = {2};
  // Level 0 covers 8^3 cells; two touching level-1 patches inside, away from the boundary.
  amr.patches = {make_patch(0, {{0, 0, 0}, {7, 7, 7}}), make_patch(1, {{4, 4, 4}, {7, 9, 9}}),
                 make_patch(1, {{8, 4, 4}, {11, 9, 9}})};
  auto linear = [](const Vec3d& p) { return 0.5 * p.x - 2.0 * p.y + 0.25 * p.z + 1.0; };
  fill_cells(amr, amr.patches[0], "f", [&](const Vec3d& p, const Vec3i&) { return linear(p); });
  // The fine data differ from the coarse by +100, so a ghost shows where it came from.
  for (size_t p : {size_t(1), size_t(2)})
    fill_cells(amr, amr.patches[p], "f",
               [&](const Vec3d& c, const Vec3i&) { return linear(c) + 100.0; });
  const auto layout = layout_patches(amr, Association::cell);
  const auto values = gather_patch_samples(amr, layout, "f");

  const AmrPatchView& fine = layout[1];
  for (int k = 0; k < fine.dims[2]; ++k)
    for (int j = 0; j < fine.dims[1]; ++j)
      for (int i = 0; i < fine.dims[0]; ++i) {
        const Vec3f pos = fine.origin + Vec3f(i, j, k) * fine.spacing;
        const bool own = i > 0 && j > 0 && k > 0 && i < fine.dims[0] - 1 && j < fine.dims[1] - 1 &&
                         k < fine.dims[2] - 1;
        // The +x ghost face (i = last) lies in patch 2, except its edges and corners.
        const bool from_neighbour =
            i == fine.dims[0] - 1 && j > 0 && k > 0 && j < fine.dims[1] - 1 && k < fine.dims[2] - 1;
        const double expected = linear(Vec3d(pos)) + (own || from_neighbour ? 100.0 : 0.0);
        INFO(i << " " << j << " " << k);
        REQUIRE(at(fine, values, i, j, k) == Approx(expected).margin(1e-4));
      }

  // Level 0's ghosts lie outside the domain: each repeats the cell next to it.
  const AmrPatchView& coarse = layout[0];
  for (int j = 1; j < coarse.dims[1] - 1; ++j)
    for (int k = 1; k < coarse.dims[2] - 1; ++k) {
      REQUIRE(at(coarse, values, 0, j, k) == at(coarse, values, 1, j, k));
      REQUIRE(at(coarse, values, coarse.dims[0] - 1, j, k) ==
              at(coarse, values, coarse.dims[0] - 2, j, k));
    }
  REQUIRE(at(coarse, values, 0, 0, 0) == at(coarse, values, 1, 1, 1));
}

TEST_CASE("point data are copied node for node; a missing field is named", "[patch_samples]") {
  AmrHierarchy amr;
  amr.patches = {make_patch(0, {{0, 0, 0}, {1, 0, 0}}), make_patch(0, {{2, 0, 0}, {2, 0, 0}})};
  amr.patches[0].arrays.push_back(
      {"n", Association::point, 1, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}});
  amr.patches[1].arrays.push_back({"n", Association::point, 1, {2, 3, 5, 6, 8, 9, 11, 12}});
  const auto layout = layout_patches(amr, Association::point);
  const auto values = gather_patch_samples(amr, layout, "n");
  REQUIRE(values.size() == 12 + 8);
  REQUIRE(values[0] == 0.0f);
  REQUIRE(values[11] == 11.0f);
  REQUIRE(values[12] == 2.0f);
  REQUIRE(values[19] == 12.0f);
  // Shared nodes on x = 2 give the same value from both sides.
  const Vec3f p(2.0f, 0.3f, 0.6f);
  REQUIRE(sample(layout[0], values, p) == Approx(sample(layout[1], values, p)));

  try {
    gather_patch_samples(amr, layout, "missing");
    FAIL("expected an error");
  } catch (const Error& e) {
    REQUIRE(e.code() == ExitCode::invalid_input);
    REQUIRE(std::string(e.what()).find("patch 0") != std::string::npos);
    REQUIRE(std::string(e.what()).find("'missing'") != std::string::npos);
  }
}
