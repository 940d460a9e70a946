#include "synth/turbine_series.h"

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "synth/cgns_writer.h"
#include "synth/plotfile_writer.h"
#include "synth/synth_writer.h"

namespace fs = std::filesystem;

namespace hv {

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string human_bytes(uint64_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double value = static_cast<double>(bytes);
  int unit = 0;
  while (value >= 1024 && unit < 4) {
    value /= 1024;
    ++unit;
  }
  return fmt::format("{:.1f} {}", value, units[unit]);
}

}  // namespace

std::string describe_step(const HybridStep& step) {
  std::string text = fmt::format("step {} (time {:.6g})\n", step.index, step.time);
  text += fmt::format("  {:<10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>11}\n", "block", "points",
                      "tetra", "pyramid", "wedge", "hexahedron", "cells");
  uint64_t totals[5] = {0, 0, 0, 0, 0};
  uint64_t total_points = 0;
  for (const NearBodyBlock& block : step.blocks) {
    std::map<int, uint64_t> counts;
    for (uint8_t t : block.cell_types) ++counts[t];
    const uint64_t row[5] = {counts[10], counts[14], counts[13], counts[12], block.cell_count()};
    for (int i = 0; i < 5; ++i) totals[i] += row[i];
    total_points += block.points.size();
    text += fmt::format("  {:<10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>11}\n", block.name,
                        block.points.size(), row[0], row[1], row[2], row[3], row[4]);
  }
  text += fmt::format("  {:<10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>11}\n", "total", total_points,
                      totals[0], totals[1], totals[2], totals[3], totals[4]);
  if (!step.amr.empty()) {
    text +=
        fmt::format("  {:<10} {:>10} {:>12} {:>14}\n", "AMR level", "patches", "cells", "spacing");
    const int levels = step.amr.level_count();
    uint64_t all_patches = 0, all_cells = 0;
    for (int l = 0; l < levels; ++l) {
      uint64_t patches = 0, cells = 0;
      for (const AmrPatch& p : step.amr.patches)
        if (p.level == l) {
          ++patches;
          cells += static_cast<uint64_t>(p.box.cell_count());
        }
      all_patches += patches;
      all_cells += cells;
      text += fmt::format("  {:<10} {:>10} {:>12} {:>14.6g}\n", l, patches, cells,
                          step.amr.level_spacing(l).x);
    }
    text += fmt::format("  {:<10} {:>10} {:>12}\n", "total", all_patches, all_cells);
  }
  return text;
}

SynthReport write_turbine_series(const SynthOptions& options) {
  if (options.output_dir.empty()) fail(ExitCode::usage, "no output directory (-o DIR)");
  if (options.steps < 1) fail(ExitCode::usage, "--steps {}: need at least one step", options.steps);
  if (!(options.seam_mismatch >= 0 && options.seam_mismatch < 1))
    fail(ExitCode::usage, "--seam-mismatch {}: expected a value in [0, 1)", options.seam_mismatch);
  const fs::path dir(options.output_dir);
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      fail(ExitCode::usage, "{}: exists and is not a directory", options.output_dir);
    if (!fs::is_empty(dir, ec) && !options.force)
      fail(ExitCode::usage, "{}: directory is not empty (--force writes into it)",
           options.output_dir);
  }
  fs::create_directories(dir, ec);
  if (ec)
    fail(ExitCode::runtime, "{}: cannot create the directory: {}", options.output_dir,
         ec.message());
  const fs::path staging = dir / ".hv-synth-staging";
  fs::remove_all(staging, ec);
  fs::create_directories(staging, ec);
  if (ec) fail(ExitCode::runtime, "{}: cannot create: {}", staging.string(), ec.message());

  const TurbineCase turbine = turbine_case(options.size);
  const auto setup_start = std::chrono::steady_clock::now();
  const TurbineGenerator generator(turbine, options.seed, options.seam_mismatch);
  spdlog::debug("hv-synth: built the near-body blocks in {:.2f} s", seconds_since(setup_start));

  SynthReport report;
  const bool cgns = options.format == SynthFormat::cgns;
  report.pvd_path = (dir / (cgns ? "near_body.cgns" : "series.pvd")).string();
  report.command = cgns ? fmt::format("hv-preprocess {} --offbody '{}' -o run.hvs", report.pvd_path,
                                      (dir / "plt*").string())
                        : fmt::format("hv-preprocess {} -o run.hvs", report.pvd_path);
  std::vector<PvdDataSet> entries;
  std::unique_ptr<CgnsSeriesWriter> cgns_writer;
  Progress progress("hv-synth", static_cast<uint64_t>(options.steps), options.progress);
  std::string first_table;
  for (int s = 0; s < options.steps; ++s) {
    SynthStepReport r;
    r.step = s;
    const auto start = std::chrono::steady_clock::now();
    uint64_t blanked = 0;
    std::vector<std::vector<uint8_t>> holes;
    const HybridStep step = generator.make_step(s, &blanked, cgns ? &holes : nullptr);
    r.time = step.time;
    r.blanked_cells = blanked;
    for (const NearBodyBlock& b : step.blocks) r.near_body_cells += b.cell_count();
    if (cgns) r.near_body_cells -= blanked;  // the CGNS blocks keep their hole cells, blanked
    r.amr_patches = step.amr.patches.size();
    r.amr_cells = step.amr.cell_count();
    r.amr_levels = step.amr.level_count();
    r.generate_seconds = seconds_since(start);
    if (s == 0) first_table = describe_step(step);

    // Stage, then rename into place: a reader never sees half a step.
    const auto write_start = std::chrono::steady_clock::now();
    auto move_into_place = [&](const std::string& name) {
      std::error_code move_ec;
      fs::remove_all(dir / name, move_ec);
      fs::rename(staging / name, dir / name, move_ec);
      if (move_ec)
        fail(ExitCode::runtime, "{}: cannot move into place: {}", (dir / name).string(),
             move_ec.message());
    };
    if (cgns) {
      // The mesh once (step 0 is the rotor at angle 0, the reference), then each step's motion,
      // fields and blanking; one plotfile per step.
      if (s == 0) {
        HV_CHECK(step.time == 0.0);
        cgns_writer =
            std::make_unique<CgnsSeriesWriter>((staging / "near_body.cgns").string(), step.blocks);
      }
      std::vector<CgnsSeriesWriter::BlockStep> block_steps;
      for (size_t b = 0; b < step.blocks.size(); ++b)
        block_steps.push_back(
            {{0.0, 0.0, turbine.mesh.rotor.omega * step.time}, &step.blocks[b].arrays, &holes[b]});
      cgns_writer->add_step(step.time, block_steps);
      const std::string plotfile = fmt::format("plt{:05d}", s);
      r.bytes += write_plotfile(step.amr, step.time, s, (staging / plotfile).string());
      move_into_place(plotfile);
      r.write_seconds = seconds_since(write_start);
      report.steps.push_back(r);
      progress.advance();
      continue;
    }
    std::vector<std::string> names;
    int part = 0;
    for (const NearBodyBlock& b : step.blocks) {
      const std::string name = fmt::format("{}_{:04d}.vtu", b.name, s);
      r.bytes += write_block_vtu(b, (staging / name).string());
      names.push_back(name);
      entries.push_back({step.time, part++, name, b.name});
    }
    const std::string amr_name = fmt::format("amr_{:04d}", s);
    r.bytes += write_amr_vthb(step.amr, (staging / (amr_name + ".vthb")).string());
    entries.push_back({step.time, part, amr_name + ".vthb", "amr"});
    move_into_place(amr_name);  // the patches before the index that names them
    move_into_place(amr_name + ".vthb");
    for (const std::string& name : names) move_into_place(name);
    r.write_seconds = seconds_since(write_start);
    report.steps.push_back(r);
    progress.advance();
  }
  if (cgns) {
    const uint64_t cgns_bytes = cgns_writer->finish();
    if (!report.steps.empty()) report.steps.back().bytes += cgns_bytes;  // counted once, at the end
    std::error_code move_ec;
    fs::rename(staging / "near_body.cgns", report.pvd_path, move_ec);
    if (move_ec)
      fail(ExitCode::runtime, "{}: cannot move into place: {}", report.pvd_path, move_ec.message());
  } else {
    write_pvd(report.pvd_path, entries);
  }
  progress.finish();
  fs::remove_all(staging, ec);

  std::string& t = report.table;
  t += fmt::format("hv-synth: turbine, size {}, seed {}, seam mismatch {}, {} steps -> {}\n",
                   synth_size_name(options.size), options.seed, options.seam_mismatch,
                   options.steps, report.pvd_path);
  t += first_table;
  t += fmt::format("  {:>5} {:>10} {:>11} {:>8} {:>8} {:>12} {:>7} {:>11} {:>8} {:>8}\n", "step",
                   "time", "near cells", "blanked", "patches", "AMR cells", "levels", "bytes",
                   "gen s", "write s");
  uint64_t total_bytes = 0;
  for (const SynthStepReport& r : report.steps) {
    total_bytes += r.bytes;
    t += fmt::format("  {:>5} {:>10.5f} {:>11} {:>8} {:>8} {:>12} {:>7} {:>11} {:>8.2f} {:>8.2f}\n",
                     r.step, r.time, r.near_body_cells, r.blanked_cells, r.amr_patches, r.amr_cells,
                     r.amr_levels, human_bytes(r.bytes), r.generate_seconds, r.write_seconds);
  }
  uint64_t files = 1;  // the .pvd or the CGNS file
  for (const SynthStepReport& r : report.steps)
    files += cgns ? 1 + 2 * static_cast<uint64_t>(r.amr_levels)
                  : static_cast<uint64_t>(turbine.mesh.rotor.blade_count) + 2 + r.amr_patches;
  t += fmt::format("  total {} in {} files\n", human_bytes(total_bytes), files);
  t += fmt::format("  preprocess with: {}\n", report.command);
  return report;
}

}  // namespace hv
