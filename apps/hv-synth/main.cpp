// hv-synth: Write a synthetic hybrid-grid time series (a rotating turbine).
#include <cstdio>

#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"
#include "synth/turbine_series.h"

int main(int argc, char** argv) {
  CLI::App app{"Write a synthetic hybrid-grid time series (a rotating turbine)", "hv-synth"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  std::string case_name = "turbine", size = "tiny", format = "vtk";
  hv::SynthOptions options;
  app.add_option("--case", case_name, "Dataset to synthesize")
      ->check(CLI::IsMember({"turbine"}))
      ->capture_default_str();
  app.add_option("--size", size, "tiny (tests, demo), small, or large (the paper's Large)")
      ->check(CLI::IsMember({"tiny", "small", "large"}))
      ->capture_default_str();
  app.add_option("--steps", options.steps, "Number of time steps")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  // Checked after parsing (not ->required()), so that an unknown flag is what CLI11 reports.
  app.add_option("-o,--output", options.output_dir, "Output directory (gets series.pvd)");
  app.add_option("--seed", options.seed, "Seed of the field's small scales")->capture_default_str();
  app.add_option("--seam-mismatch", options.seam_mismatch,
                 "Relative difference between near- and off-body values (0: identical)")
      ->check(CLI::Range(0.0, 0.99))
      ->capture_default_str();
  app.add_option("--format", format,
                 "vtk: series.pvd of .vtu blocks and .vthb AMR; cgns: near_body.cgns with AMReX "
                 "plotfiles plt<NNNNN> of the AMR")
      ->check(CLI::IsMember({"vtk", "cgns"}))
      ->capture_default_str();
  app.add_flag("--force", options.force, "Write into a non-empty output directory");
  return hv::run_app(app, common, argc, argv, [&]() -> int {
    options.size = hv::parse_synth_size(size);
    options.format = format == "cgns" ? hv::SynthFormat::cgns : hv::SynthFormat::vtk;
    options.progress = common.progress_mode();
    const hv::SynthReport report = hv::write_turbine_series(options);
    if (!common.quiet) std::fputs(report.table.c_str(), stdout);
    return 0;
  });
}
