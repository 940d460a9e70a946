// Generation and import time per step of hv-synth's turbine (bench/NOTES.md keeps results).
//   bench_import --size tiny|small|large [--steps N] [--dir DIR] [--plan]
// Without --plan: writes the series to DIR (default: a fresh directory under /tmp), then reads
// every step back with read_step and reports generation, write and import seconds per step.
// --plan: builds step 0 in memory only and prints its tables (for sizing a case).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "core/error.h"
#include "import/vtk_series.h"
#include "synth/turbine_series.h"

int main(int argc, char** argv) {
  CLI::App app{"hv-synth generation and VTK import timing", "bench_import"};
  std::string size = "tiny", dir;
  int steps = 4;
  bool plan = false;
  app.add_option("--size", size)->check(CLI::IsMember({"tiny", "small", "large"}));
  app.add_option("--steps", steps)->check(CLI::Range(1, 10000));
  app.add_option("--dir", dir, "Output directory (replaced)");
  app.add_flag("--plan", plan, "Only build step 0 in memory and print its tables");
  CLI11_PARSE(app, argc, argv);
  try {
    const hv::SynthSize synth_size = hv::parse_synth_size(size);
    if (plan) {
      const auto start = std::chrono::steady_clock::now();
      const hv::TurbineGenerator generator(hv::turbine_case(synth_size), 1, 0.0);
      const double setup =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const auto step_start = std::chrono::steady_clock::now();
      const hv::HybridStep step = generator.make_step(0);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - step_start).count();
      fmt::print("{}blocks built in {:.2f} s, step 0 generated in {:.2f} s\n",
                 hv::describe_step(step), setup, seconds);
      return 0;
    }
    if (dir.empty()) dir = fmt::format("/tmp/bench_import_{}", size);
    std::filesystem::remove_all(dir);
    hv::SynthOptions options;
    options.output_dir = dir;
    options.size = synth_size;
    options.steps = steps;
    options.progress = hv::ProgressMode::never;
    const hv::SynthReport report = hv::write_turbine_series(options);
    std::fputs(report.table.c_str(), stdout);

    const hv::Series series = hv::open_series(report.pvd_path);
    double generate = 0, write = 0, import = 0;
    fmt::print("  {:>5} {:>10} {:>10} {:>10}\n", "step", "import s", "cells", "patches");
    for (size_t s = 0; s < series.steps.size(); ++s) {
      hv::ImportStats stats;
      const hv::HybridStep step = hv::read_step(series, s, {}, &stats);
      uint64_t cells = 0;
      for (const auto& b : step.blocks) cells += b.cell_count();
      fmt::print("  {:>5} {:>10.3f} {:>10} {:>10}\n", s, stats.seconds,
                 cells + step.amr.cell_count(), step.amr.patches.size());
      generate += report.steps[s].generate_seconds;
      write += report.steps[s].write_seconds;
      import += stats.seconds;
    }
    const double n = static_cast<double>(series.steps.size());
    fmt::print("mean per step: generate {:.3f} s, write {:.3f} s, import {:.3f} s ({} steps)\n",
               generate / n, write / n, import / n, series.steps.size());
    return 0;
  } catch (const hv::Error& e) {
    std::fprintf(stderr, "bench_import: %s\n", e.what());
    return static_cast<int>(e.code());
  }
}
