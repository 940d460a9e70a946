// bench_preprocess: per-step preprocessing time by stage and stored bytes by section, the
// columns of the paper's Table 2, for one or more thread counts.
//
//   bench_preprocess SERIES.pvd OUT_DIR [--threads 1,16] [--steps 0-9] [--fields a,b]
//                    [--magnitudes velocity] [--kd-leaf-cells 16] [--compress none|zstd]
//
// Each thread count writes OUT_DIR/j<N>.hvs (overwritten). Prints one block per run and a
// markdown row for bench/NOTES.md.
#include <cstdio>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "import/vtk_source.h"
#include "store/chunk_format.h"

namespace {

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> items;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    std::string item = text.substr(start, comma == std::string::npos ? comma : comma - start);
    if (!item.empty()) items.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return items;
}

double mb(uint64_t bytes) {
  return double(bytes) / 1e6;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Preprocessing benchmark (the paper's Table 2 columns)", "bench_preprocess"};
  std::string series, out, threads = "1,0", steps, fields, magnitudes, compress = "none";
  int kd_leaf_cells = 16;
  app.add_option("series", series)->required();
  app.add_option("out", out)->required();
  app.add_option("--threads", threads, "Comma-separated thread counts (0: all cores)");
  app.add_option("--steps", steps);
  app.add_option("--fields", fields);
  app.add_option("--magnitudes", magnitudes);
  app.add_option("--kd-leaf-cells", kd_leaf_cells);
  app.add_option("--compress", compress)->check(CLI::IsMember({"zstd", "none"}));
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);
  try {
    for (const std::string& t : split(threads)) {
      const int thread_count = std::stoi(t);
      hv::set_thread_count(thread_count);
      hv::PreprocessOptions options;
      options.series_path = series;
      options.output = out + "/j" + t + ".hvs";
      options.steps = steps;
      options.import.fields = split(fields);
      options.import.magnitudes = split(magnitudes);
      options.settings.kd_leaf_cells = kd_leaf_cells;
      options.codec = compress == "zstd" ? hv::Codec::zstd : hv::Codec::none;
      options.mode = hv::StoreOpenMode::force;
      const hv::PreprocessReport r = hv::preprocess_series(options);
      const double n = double(r.steps_written);
      const auto& s = r.section_bytes;
      auto per_step = [&](hv::SectionKind k) { return mb(s[uint32_t(k)]) / n; };
      const hv::StageTimes& tm = r.times;
      std::printf("threads %d (%d in use), %llu steps, wall %.3f s = %.3f s per step\n",
                  thread_count, hv::thread_count(), static_cast<unsigned long long>(r.steps),
                  r.wall_s, r.wall_s / n);
      std::printf(
          "  stage seconds per step (summed over concurrent steps): import %.3f, "
          "cell-to-point %.3f, tetrahedralize %.3f, connectivity %.3f, rigid %.3f, "
          "gradients %.3f, AMR %.3f, KD %.3f, write %.3f\n",
          tm.import_s / n, tm.cell_to_point_s / n, tm.tetrahedralize_s / n, tm.connectivity_s / n,
          tm.rigid_s / n, tm.gradients_s / n, tm.amr_s / n, tm.kd_s / n, tm.write_s / n);
      std::printf(
          "  MB per step: AMR values %.3f (patch tables %.3f), base chunk %.3f (once), "
          "positions %.3f, topology delta %.3f, values %.3f, gradients %.3f, "
          "KD stage 1 %.3f, KD stage 2 %.3f; store %.3f MB\n",
          per_step(hv::SectionKind::amr_values), per_step(hv::SectionKind::amr_patches),
          mb(r.base_bytes), per_step(hv::SectionKind::positions),
          per_step(hv::SectionKind::topology), per_step(hv::SectionKind::values),
          per_step(hv::SectionKind::gradients), per_step(hv::SectionKind::kd_stage1),
          per_step(hv::SectionKind::kd_stage2), mb(r.store_bytes));
      std::printf(
          "| -j%s | off-body solution %.2f MB | near-body grid (first step) %.2f MB | "
          "grid delta %.2f MB | solution %.2f MB (+ gradients %.2f) | KD %.2f MB | "
          "%.3f s/step |\n",
          t.c_str(), per_step(hv::SectionKind::amr_values), mb(r.base_bytes),
          per_step(hv::SectionKind::positions) + per_step(hv::SectionKind::topology),
          per_step(hv::SectionKind::values), per_step(hv::SectionKind::gradients),
          per_step(hv::SectionKind::kd_stage1) + per_step(hv::SectionKind::kd_stage2),
          r.wall_s / n);
    }
  } catch (const hv::Error& e) {
    std::fprintf(stderr, "bench_preprocess: %s\n", e.what());
    return static_cast<int>(e.code());
  }
  return 0;
}
