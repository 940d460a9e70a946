// hv-preprocess: Preprocess a hybrid-grid time series into a chunked store.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"
#include "core/launcher.h"
#include "core/parse.h"
#include "import/paired_series.h"
#include "import/vtk_series.h"
#include "import/vtk_source.h"
#include "store/store_lock.h"
#include "store/store_shards.h"

namespace {

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> items;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!item.empty()) items.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return items;
}

int list_fields_of(const std::vector<hv::FieldInfo>& fields) {
  std::printf("%-32s %-6s %-10s %s\n", "field", "data", "components", "where");
  for (const hv::FieldInfo& f : fields) {
    std::string where = f.near_body ? "near-body" : "";
    if (f.amr) where += where.empty() ? "amr" : ", amr";
    if (f.blanking) where += " (blanking)";
    std::printf("%-32s %-6s %-10d %s\n", f.name.c_str(), hv::association_name(f.association),
                f.components, where.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Preprocess a hybrid-grid time series into a chunked store", "hv-preprocess"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  std::string series_path, output, steps, fields, magnitudes, compress = "none", pair = "time",
                                                              shard;
  std::vector<std::string> offbody;
  bool resume = false, force = false, list = false, skip_unsupported = false, no_gradients = false,
       strict_cells = false, finalize = false;
  int kd_leaf_cells = 16, in_flight = 0;
  // Checked in the body, so that CLI11 reports an unknown flag before a missing positional.
  app.add_option("series", series_path,
                 "The series: a .pvd, or a CGNS file (.cgns) of near-body steps");
  app.add_option("--offbody", offbody,
                 "Off-body steps paired with the series: AMReX plotfile directories or a glob of "
                 "them ('plt*'), or one .pvd of .vthb files");
  app.add_option("--pair", pair, "How --offbody steps pair with the series' steps")
      ->check(CLI::IsMember({"time", "index"}))
      ->capture_default_str();
  app.add_option("-o,--output", output, "The store directory to write (e.g. run.hvs)");
  app.add_option("--steps", steps, "Source steps to store, e.g. 0-263:1 (default: all)");
  app.add_option("--fields", fields, "Comma-separated scalar fields (default: all scalars)");
  app.add_option("--magnitudes", magnitudes,
                 "Comma-separated vector fields stored as <name>_magnitude");
  auto* resume_flag =
      app.add_flag("--resume", resume, "Keep the chunks that verify, redo the rest");
  app.add_flag("--force", force, "Overwrite an existing store")->excludes(resume_flag);
  app.add_option("--kd-leaf-cells", kd_leaf_cells,
                 "KD stage 2 splits leaves until fewer tetrahedra than this remain")
      ->check(CLI::Range(2, 1 << 30));
  app.add_option("--compress", compress, "Section codec")->check(CLI::IsMember({"zstd", "none"}));
  app.add_option("--in-flight", in_flight, "Steps in memory at once (0: min(threads, 3))")
      ->check(CLI::Range(0, 64));
  app.add_flag("--no-gradients", no_gradients,
               "Store no vertex gradients (smaller steps; the renderer then needs lighting off)");
  app.add_flag("--list-fields", list, "List the fields of the series and exit");
  app.add_option("--shard", shard,
                 "Write shard I of N (from 0) of the store's steps, e.g. 2/8, beside the other "
                 "shards; default from Slurm or MPI variables (docs/cluster.md), else the whole "
                 "store");
  app.add_flag("--finalize", finalize,
               "Write the manifest of a store whose shards have all finished (the last shard "
               "does it too), or say which shards are missing");
  app.add_flag("--skip-unsupported-cells", skip_unsupported,
               "Drop cells of unsupported types instead of rejecting the input");
  app.add_flag("--strict-cells", strict_cells,
               "Reject warped cells that the conforming rule cannot split into positive "
               "tetrahedra, instead of splitting them otherwise or leaving them out");
  return hv::run_app(app, common, argc, argv, [&]() -> int {
    if (finalize) {
      if (output.empty())
        hv::fail(hv::ExitCode::usage, "--finalize: -o/--output names the store to finish");
      std::error_code ec;
      if (!std::filesystem::is_directory(output, ec))
        hv::fail(hv::ExitCode::usage, "--finalize -o {}: no such store directory", output);
      // No whole-store writer may be at work meanwhile; shards may (their parts are read once).
      const hv::WriterLock lock = hv::lock_store(output, "finalize", "hv-preprocess --finalize");
      const hv::FinalizeResult result = hv::finalize_sharded_store(output);
      if (!result.complete)
        hv::fail(hv::ExitCode::corrupt_store,
                 "{}: unfinished: {} of {} steps are there; missing {}: rerun those shards with "
                 "--resume",
                 output, result.steps_done, result.steps, result.describe_missing());
      spdlog::info("{}: every step is there ({}); the manifest is written", output, result.steps);
      return 0;
    }
    if (series_path.empty())
      hv::fail(hv::ExitCode::usage, "the series (.pvd or .cgns) is required");
    // A .pvd alone is read as it always was; anything else through the paired reader.
    const bool paired = !offbody.empty() || hv::is_cgns_path(series_path);
    hv::InputSpec spec{series_path, offbody,
                       pair == "index" ? hv::PairBy::index : hv::PairBy::time};
    if (list)
      return list_fields_of(paired ? hv::list_paired_fields(hv::open_paired_series(spec))
                                   : hv::list_fields(hv::open_series(series_path), 0));
    if (output.empty())
      hv::fail(hv::ExitCode::usage, "-o/--output: the store directory is required");
    // Checked here so that a malformed list names the flag; the run parses it again.
    if (!steps.empty()) hv::parse_index_list(steps, hv::Repeats::drop, "--steps");
    hv::PreprocessOptions options;
    options.series_path = series_path;
    options.output = output;
    options.steps = steps;
    options.import.fields = split_list(fields);
    options.import.magnitudes = split_list(magnitudes);
    options.import.skip_unsupported_cells = skip_unsupported;
    options.settings.kd_leaf_cells = kd_leaf_cells;
    options.settings.gradients = !no_gradients;
    options.settings.strict_cells = strict_cells;
    options.codec = compress == "zstd" ? hv::Codec::zstd : hv::Codec::none;
    options.mode = resume ? hv::StoreOpenMode::resume
                          : (force ? hv::StoreOpenMode::force : hv::StoreOpenMode::fresh);
    options.steps_in_flight = in_flight;
    options.progress = common.progress_mode();
    options.handle_interrupts = true;  // SIGINT/SIGTERM: finish the steps in flight, exit 130/143
    options.shard = hv::resolve_shard(shard, hv::process_environment());
    if (options.shard.sharded())
      spdlog::info("shard {} of the steps (from {})", options.shard.text(), options.shard.source);
    // Failure injection for the tests: a real signal once N chunks are written, SIGKILL
    // (nothing is cleaned up) unless HV_TEST_SIGNAL names INT or TERM; HV_TEST_SIGNAL_TWICE
    // sends it twice at once, as an impatient user does.
    if (const char* kill_after = std::getenv("HV_TEST_KILL_AFTER_CHUNKS")) {
      const uint64_t limit = std::strtoull(kill_after, nullptr, 10);
      const std::string name = std::getenv("HV_TEST_SIGNAL") ? std::getenv("HV_TEST_SIGNAL") : "";
      const int signal_number = name == "INT" ? SIGINT : name == "TERM" ? SIGTERM : SIGKILL;
      const bool twice = std::getenv("HV_TEST_SIGNAL_TWICE") != nullptr;
      options.after_chunk = [=](uint64_t written) {
        if (written != limit) return;
        std::raise(signal_number);
        if (twice) std::raise(signal_number);
      };
    }
    if (paired)
      hv::preprocess_paired(spec, options);
    else
      hv::preprocess_series(options);
    return 0;
  });
}
