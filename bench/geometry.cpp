// Geometry stages of hv-preprocess on a large mixed mesh made in code: about 3M prisms and 3M
// tetrahedra at --scale 1 (a structured grid whose lower part is cut into prism pairs and
// upper part into tetrahedra), plus a synthetic two-level AMR hierarchy. Prints the time of
// each stage. Opt-in: never run by the tests.
//
//   bench_geometry [--scale S] [-j N]
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "amr/patch_samples.h"
#include "core/parallel.h"
#include "kdtree/kd_build.h"
#include "mesh/cell_to_point.h"
#include "mesh/connectivity.h"
#include "mesh/gradients.h"
#include "mesh/tetrahedralize.h"

using namespace hv;

namespace {

double cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// Wall time of each stage, and the CPU time of all threads (the machine is shared, so wall
// time alone overstates a stage when other work competes for the cores).
class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last_).count();
    const double cpu = cpu_seconds();
    last_cpu_ = cpu - cpu_mark_;
    cpu_mark_ = cpu;
    last_ = now;
    return s;
  }
  double cpu() const { return last_cpu_; }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  double cpu_mark_ = cpu_seconds();
  double last_cpu_ = 0.0;
};

// n x n x (n_prism + n_tet) hexahedra: the lower layers become two VTK wedges each, the upper
// ones the tetrahedra that the splitter makes of them (so both parts cut their shared quads
// by the same rule and the block conforms).
NearBodyBlock mixed_block(int n, int prism_layers, int tet_layers) {
  const int nz = prism_layers + tet_layers;
  const int64_t m = n + 1;
  NearBodyBlock hexes;
  hexes.name = "upper";
  NearBodyBlock block;
  block.name = "bench";
  block.points.reserve(static_cast<size_t>(m * m * (nz + 1)));
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) block.points.push_back(Vec3d(i, j, k) / static_cast<double>(n));
  auto at = [&](int i, int j, int k) { return static_cast<int32_t>(i + m * (j + m * k)); };
  hexes.points = block.points;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const int32_t h[8] = {
            at(i, j, k),     at(i + 1, j, k),     at(i + 1, j + 1, k),     at(i, j + 1, k),
            at(i, j, k + 1), at(i + 1, j, k + 1), at(i + 1, j + 1, k + 1), at(i, j + 1, k + 1)};
        if (k < prism_layers) {
          block.add_cell(CellType::wedge, {h[0], h[2], h[1], h[4], h[6], h[5]});
          block.add_cell(CellType::wedge, {h[0], h[3], h[2], h[4], h[7], h[6]});
        } else {
          hexes.add_cell(static_cast<uint8_t>(CellType::hexahedron), h, 8);
        }
      }
  const TetBlock upper = tetrahedralize(hexes);
  for (const Tet& t : upper.tets) block.add_cell(CellType::tetra, {t.v[0], t.v[1], t.v[2], t.v[3]});
  return block;
}

AmrHierarchy synthetic_amr(int patch_cells) {
  AmrHierarchy amr;
  amr.origin = {-1, -1, -1};
  amr.spacing = {3.0 / (4 * patch_cells), 3.0 / (4 * patch_cells), 3.0 / (4 * patch_cells)};
  amr.refinement_ratios = {2};
  auto add = [&](int32_t level, IndexBox box) {
    AmrPatch patch;
    patch.level = level;
    patch.box = box;
    DataArray array{"q", Association::cell, 1, {}};
    array.values.resize(static_cast<size_t>(box.cell_count()));
    for (size_t c = 0; c < array.values.size(); ++c)
      array.values[c] = std::sin(0.001f * static_cast<float>(c));
    patch.arrays.push_back(std::move(array));
    amr.patches.push_back(std::move(patch));
  };
  const int32_t p = patch_cells;
  for (int32_t z = 0; z < 4; ++z)
    for (int32_t y = 0; y < 4; ++y)
      for (int32_t x = 0; x < 4; ++x)
        add(0, {{x * p, y * p, z * p}, {x * p + p - 1, y * p + p - 1, z * p + p - 1}});
  // Level 1 over the middle half of the domain, in patches of the same cell count.
  for (int32_t z = 2; z < 6; ++z)
    for (int32_t y = 2; y < 6; ++y)
      for (int32_t x = 2; x < 6; ++x)
        add(1, {{x * p, y * p, z * p}, {x * p + p - 1, y * p + p - 1, z * p + p - 1}});
  return amr;
}

void report(Stopwatch& clock, const char* stage, const std::string& note) {
  const double wall = clock.lap();
  std::printf("%-22s %8.3f s wall %8.3f s cpu  %s\n", stage, wall, clock.cpu(), note.c_str());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Time the geometry stages of preprocessing on a large mixed mesh"};
  double scale = 1.0;
  int threads = 0;
  int leaf_cells = 32;
  app.add_option("--scale", scale, "cell count relative to 3M prisms + 3M tetrahedra");
  app.add_option("-j", threads, "threads (0: all cores)");
  app.add_option("--kd-leaf-cells", leaf_cells, "stage-2 leaf threshold");
  CLI11_PARSE(app, argc, argv);
  set_thread_count(threads);

  // 2 prisms per prism-layer hex, about 5.5 tetrahedra per tet-layer hex.
  const int n = std::max(4, static_cast<int>(std::lround(115.0 * std::cbrt(scale))));
  const int prism_layers =
      std::max(1, static_cast<int>(std::lround(3.0e6 * scale / (2.0 * n * n))));
  const int tet_layers = std::max(1, static_cast<int>(std::lround(3.0e6 * scale / (5.5 * n * n))));

  Stopwatch clock;
  const NearBodyBlock block = mixed_block(n, prism_layers, tet_layers);
  uint64_t prisms = 0;
  for (uint8_t t : block.cell_types) prisms += t == static_cast<uint8_t>(CellType::wedge);
  report(
      clock, "(make mesh)",
      fmt::format("{} cells ({} prisms, {} tetrahedra), {} points, {} threads", block.cell_count(),
                  prisms, block.cell_count() - prisms, block.points.size(), thread_count()));

  const TetBlock tets = tetrahedralize(block);
  report(
      clock, "tetrahedralize",
      fmt::format("{} tetrahedra, {} Steiner points", tets.tets.size(), tets.steiner_cell.size()));
  const auto neighbors = build_connectivity(tets.tets, tets.points.size(), "bench");
  report(clock, "connectivity", "");
  const auto boundary = boundary_triangles(tets.tets, neighbors);
  report(clock, "boundary triangles", fmt::format("{} triangles", boundary.size()));

  DataArray cells{"rho", Association::cell, 1, std::vector<float>(block.cell_count())};
  for (size_t c = 0; c < cells.values.size(); ++c)
    cells.values[c] = static_cast<float>(c % 1000) * 0.001f;
  clock.lap();
  const std::vector<float> point_values = cell_to_point(block, cells);
  report(clock, "cell to point", "");
  const std::vector<float> values = extend_to_steiner_points(tets, block, point_values);

  const VertexAdjacency adjacency = build_vertex_adjacency(tets.tets, tets.points.size());
  report(clock, "vertex adjacency", fmt::format("{} entries", adjacency.ids.size()));
  GradientStats stats;
  const auto gradients = vertex_gradients(tets.points, adjacency, values, &stats);
  report(clock, "gradients",
         fmt::format("{} widened, {} fallbacks", stats.widened, stats.fallbacks));

  std::vector<Vec3f> vertices(tets.points.size());
  Box3f body;
  for (size_t v = 0; v < vertices.size(); ++v) {
    vertices[v] = Vec3f(tets.points[v]);
    body.extend(vertices[v]);
  }
  clock.lap();
  const AmrHierarchy amr = synthetic_amr(std::max(8, static_cast<int>(32 * std::cbrt(scale))));
  report(clock, "(make AMR)",
         fmt::format("{} patches, {} cells", amr.patches.size(), amr.cell_count()));
  const auto layout = layout_patches(amr, Association::cell);
  const auto samples = gather_patch_samples(amr, layout, "q");
  report(clock, "AMR samples + ghosts", fmt::format("{} samples", samples.size()));
  const KdStage1 stage1 = build_kd_stage1(amr, body);
  report(clock, "KD stage 1", fmt::format("{} nodes", stage1.nodes.size()));
  const KdStage2 stage2 =
      build_kd_stage2(stage1, make_span(vertices), make_span(tets.tets), leaf_cells);
  const auto nodes = combine_kd_stages(stage1, stage2);
  report(clock, "KD stage 2 + combine",
         fmt::format("{} nodes, leaf cells {}", nodes.size(), leaf_cells));
  return gradients.empty() || neighbors.empty() ? 1 : 0;
}
