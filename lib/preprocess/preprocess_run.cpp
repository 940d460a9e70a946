// preprocess_source: a series of steps, wherever they come from, into a store. Step 0 first
// (the base), then the others in parallel with a bounded number in flight; chunks are renamed
// into place as they finish and the manifest is written last. No VTK here: the VTK series
// reader is one StepSource (preprocess_series in preprocess.cpp), a generator in memory another.
#include <tbb/parallel_pipeline.h>
#include <tbb/task_group.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/parallel.h"
#include "core/parse.h"
#include "preprocess/preprocess.h"
#include "store/chunk_io.h"
#include "store/manifest.h"
#include "store/store_sections.h"
#include "store/store_shards.h"

namespace hv {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Runs a step's work in a task context of its own. When another step fails, the pipeline's
// context is cancelled, and a parallel loop inside a step under way would then return early
// without an error: the step would be written incomplete, its checksums right, and --resume
// would keep it. In its own context the step finishes whole (and --resume keeps it rightly).
template <typename Work>
void run_whole(Work&& work) {
  tbb::task_group_context own(tbb::task_group_context::isolated);
  tbb::task_group group(own);
  group.run_and_wait(std::forward<Work>(work));
}

const char* signal_name(int signal_number) {
  return signal_number == SIGINT ? "SIGINT" : signal_number == SIGTERM ? "SIGTERM" : "a signal";
}

// Whether any step chunk is in the directory (what --resume could reuse).
bool has_step_chunk(const std::string& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind("step_", 0) == 0 && name.size() > 6 &&
        name.compare(name.size() - 6, 6, ".chunk") == 0)
      return true;
  }
  return false;
}

}  // namespace

PreprocessReport preprocess_source(const StepSource& source, const PreprocessOptions& options) {
  const auto run_start = Clock::now();
  const std::vector<int64_t>& source_steps = source.source_steps;
  if (source_steps.empty()) fail(ExitCode::invalid_input, "{}: no time steps", source.name);
  for (int64_t s : source_steps) {
    HV_CHECK(s >= 0 && size_t(s) < source.times.size());
  }
  StepSettings settings = options.settings;
  settings.variables = source.variables;
  if (settings.kd_leaf_cells < 2) fail(ExitCode::usage, "--kd-leaf-cells must be at least 2");

  nlohmann::json settings_json = source.settings;
  settings_json.update({{"format_version", kStoreFormatVersion},
                        {"source_steps", source_steps},
                        {"kd_leaf_cells", settings.kd_leaf_cells},
                        {"rigid_relative_tolerance", settings.rigid_relative_tolerance},
                        {"gradients", settings.gradients},
                        {"compress", options.codec == Codec::zstd ? "zstd" : "none"}});
  const std::string settings_text = settings_json.dump();
  const uint64_t fingerprint = xxhash64(settings_text.data(), settings_text.size());

  std::optional<InterruptGuard> interrupts;
  if (options.handle_interrupts) {
    reset_interrupt();
    interrupts.emplace();
  }
  auto stop_requested = [&] { return interrupts && interrupt_requested(); };

  // This process's steps: all of them, or a shard's block (the base goes with step 0).
  const Shard& shard = options.shard;
  const bool sharded = shard.sharded();
  const IndexBlock block = shard_block(int64_t(source_steps.size()), shard);
  const bool with_base = block.contains(0);
  if (sharded && block.count == 0) {
    spdlog::info("{}: shard {} has no steps (the store has {}); nothing to do", options.output,
                 shard.text(), source_steps.size());
    return PreprocessReport{};
  }
  PreparedStore prepared = sharded ? prepare_shard_directory(options.output, options.mode, shard,
                                                             block, with_base, fingerprint)
                                   : prepare_store_directory(options.output, options.mode);
  const bool created = prepared.created;
  const StoreWriter writer(options.output, fingerprint, options.codec);
  PreprocessReport report;
  report.steps = uint64_t(block.count);
  std::mutex report_mutex;
  std::atomic<uint64_t> chunks_written{0};
  auto note_chunk = [&] {
    const uint64_t count = ++chunks_written;
    if (options.after_chunk) options.after_chunk(count);
  };
  auto add_sections = [&](const std::vector<std::pair<uint32_t, uint64_t>>& sizes) {
    std::lock_guard<std::mutex> lock(report_mutex);
    for (const auto& [kind, bytes] : sizes) report.section_bytes[kind & 15u] += bytes;
  };

  const std::string& source_name = source.name;
  const std::vector<double>& times_of = source.times;
  const auto& read = source.read;
  BaseReuse reuse;  // filled by step 0, read by the others
  auto compute = [&](size_t index, const StepProduct* base, StageTimes& times) {
    const int64_t source = source_steps[index];
    const std::string where =
        fmt::format("{} step {} (t={})", source_name, source, times_of[size_t(source)]);
    auto start = Clock::now();
    uint64_t flipped_cells = 0;
    const HybridStep step = read(source, &flipped_cells);
    times.import_s += seconds_since(start);
    StepProduct product = preprocess_step(step, settings, base, where, &times, &reuse);
    product.step = int64_t(index);
    product.counters.flipped_cells = flipped_cells;
    return product;
  };
  auto write = [&](const StepProduct& product, const StepProduct& base, StageTimes& times) {
    const auto start = Clock::now();
    const ChunkBuilder builder = encode_step_chunk(product, base, fingerprint, options.codec);
    std::vector<std::pair<uint32_t, uint64_t>> sizes;
    for (const auto& s : builder.sections()) sizes.emplace_back(s.entry.kind, s.entry.size);
    const std::string name = step_chunk_name(size_t(product.step));
    const ChunkWriteResult result = builder.write((fs::path(options.output) / name).string());
    times.write_s += seconds_since(start);
    add_sections(sizes);
    return ManifestChunk{name, result.file_size, result.file_checksum};
  };
  auto log_step = [&](const StepProduct& p, const StageTimes& t, const ManifestChunk& chunk) {
    uint64_t tets = 0;
    std::string modes;
    for (const StepBlock& b : p.blocks) {
      tets += b.tets.size();
      modes += fmt::format("{}{}={}", modes.empty() ? "" : " ", b.name,
                           p.step == 0 ? "base" : position_mode_name(b.position_mode));
    }
    spdlog::debug(
        "step {}: import {:.3f}s, cell-to-point {:.3f}s ({} arrays), tetrahedralize {:.3f}s ({} "
        "tets, {} Steiner points), connectivity {:.3f}s, rigid {:.3f}s, gradients {:.3f}s ({} "
        "widened, {} fallbacks), AMR {:.3f}s, KD {:.3f}s ({} + {} nodes), write {:.3f}s",
        p.source_index, t.import_s, t.cell_to_point_s, p.counters.cell_to_point_arrays,
        t.tetrahedralize_s, tets, p.counters.steiner_points, t.connectivity_s, t.rigid_s,
        t.gradients_s, p.counters.gradient_widened, p.counters.gradient_fallbacks, t.amr_s, t.kd_s,
        p.kd_stage1.nodes.size(), p.kd_stage2.nodes.size(), t.write_s);
    spdlog::info(
        "step {} (t={}): {} tets, {} flipped cells, {} cell-to-point arrays, {} gradient "
        "fallbacks, blocks {}, {} in {:.2f}s",
        p.source_index, p.time, tets, p.counters.flipped_cells, p.counters.cell_to_point_arrays,
        p.counters.gradient_fallbacks, modes, format_bytes(chunk.bytes), t.total());
  };

  Manifest manifest;
  manifest.source = source.name;
  manifest.created_by = options.created_by;
  manifest.fingerprint = fingerprint;
  manifest.settings = settings_json;
  for (const PreprocessVariable& v : settings.variables) {
    const Association a = v.in_blocks ? v.near_body : v.amr;
    manifest.variables.push_back({v.name, association_name(a)});
  }
  manifest.steps.resize(source_steps.size());

  // --resume: what is there already and verifies with this run's settings stays as it is.
  std::optional<ManifestChunk> kept_base;
  std::vector<std::optional<ManifestChunk>> kept(source_steps.size());
  if (options.mode == StoreOpenMode::resume) {
    const std::optional<Manifest> existing = writer.existing_manifest();
    if (existing && existing->fingerprint != fingerprint)
      fail(ExitCode::usage,
           "{}: the store was made with other settings (fingerprint {}, this run {}); --resume "
           "finishes a store with the same input and settings; pass --force to rebuild it",
           options.output, checksum_hex(existing->fingerprint), checksum_hex(fingerprint));
    if (with_base) kept_base = writer.verified_base_chunk();
    parallel_for(block.first, block.end(), [&](int64_t i) {
      if (!stop_requested()) kept[size_t(i)] = writer.verified_step_chunk(size_t(i));
    });
    // Complete: a manifest of this run's steps that lists exactly the chunks that verify (of
    // this shard's block, for a shard).
    bool complete =
        existing && (kept_base || !with_base) && existing->steps.size() == source_steps.size();
    if (complete) {
      const auto same = [](const ManifestChunk& a, const ManifestChunk& b) {
        return a.file == b.file && a.bytes == b.bytes && a.checksum == b.checksum;
      };
      complete = !with_base || same(existing->base, *kept_base);
      for (int64_t b = block.first; complete && b < block.end(); ++b) {
        const size_t i = size_t(b);
        complete = kept[i] && same(existing->steps[i].chunk, *kept[i]) &&
                   existing->steps[i].source_index == source_steps[i];
      }
    }
    if (complete) {
      spdlog::info("{}: complete, every chunk {}verifies; nothing to do", options.output,
                   sharded ? fmt::format("of shard {} ", shard.text()) : std::string());
      report.steps_kept = uint64_t(block.count);
      report.base_bytes = existing->base.bytes;
      report.store_bytes = existing->total_bytes();
      report.wall_s = seconds_since(run_start);
      return report;
    }
  }

  auto throw_interrupted = [&] {
    const int signal_number = interrupt_signal();
    fail(exit_code_for_signal(signal_number),
         "interrupted by {}: {} of {} steps are in the store; run again with --resume to finish "
         "it",
         signal_name(signal_number), report.steps_written + report.steps_kept, block.count);
  };

  Progress progress("preprocess", uint64_t(block.count), options.progress);
  try {
    // Step 0 first: it is the base every other step is a delta against. It is computed on
    // --resume too (deterministic, the same bytes), but written only where its chunks do not
    // verify.
    if (stop_requested()) throw_interrupted();
    StageTimes times0;
    const StepProduct base = compute(0, nullptr, times0);
    if (!with_base) {
      // Another shard writes the base; this one needs it in memory for its deltas.
    } else if (kept_base) {
      // A base that verifies but differs from this build's would make every new delta wrong.
      const ChunkWriteResult again =
          encode_base_chunk(base, fingerprint, options.codec).file_checksum();
      if (again.file_size != kept_base->bytes || again.file_checksum != kept_base->checksum)
        fail(ExitCode::usage,
             "{}/{}: verifies, but differs from the base this build computes for step 0 (made by "
             "another hv version?); pass --force to rebuild the store",
             options.output, kBaseChunkName);
      manifest.base = *kept_base;
    } else {
      const auto start = Clock::now();
      manifest.base = writer.write_base(base);
      times0.write_s += seconds_since(start);
    }
    const int64_t source0 = source_steps[0];
    if (!with_base) {
    } else if (kept[0]) {
      manifest.steps[0] = {0, source0, source.times[size_t(source0)], *kept[0]};
      ++report.steps_kept;
    } else {
      const ManifestChunk chunk0 = write(base, base, times0);
      manifest.steps[0] = {0, source0, source.times[size_t(source0)], chunk0};
      log_step(base, times0, chunk0);
      report.steps_written = 1;
      note_chunk();
    }
    if (with_base) {
      report.times.add(times0);
      report.counters = base.counters;
      progress.advance();
    }

    for (const StepBlock& b : base.blocks) {
      uint64_t cells = 0;
      for (uint64_t c : b.cell_type_counts) cells += c;
      manifest.blocks.push_back({b.name, b.source_point_count, cells, b.tets.size()});
    }
    manifest.domain = base.domain;
    manifest.amr_patches = base.variables.empty() ? 0 : base.variables[0].patches.size();
    int32_t levels = 0;
    if (!base.variables.empty()) {
      for (const AmrPatchView& p : base.variables[0].patches)
        levels = std::max(levels, p.level + 1);
    }
    manifest.amr_levels = levels;

    int tokens =
        options.steps_in_flight > 0 ? options.steps_in_flight : std::clamp(thread_count(), 1, 3);
    size_t next = size_t(std::max<int64_t>(1, block.first));
    const size_t end = size_t(block.end());
    auto keep = [&](size_t index) {
      const int64_t from = source_steps[index];
      manifest.steps[index] = {int64_t(index), from, source.times[size_t(from)], *kept[index]};
      ++report.steps_kept;
      spdlog::info("step {}: kept the verified chunk {}", from, kept[index]->file);
      progress.advance();
    };
    struct Done {
      size_t index = 0;
      ManifestChunk chunk;
      StageTimes times;
      StepCounters counters;
    };
    tbb::parallel_pipeline(
        static_cast<size_t>(tokens),
        tbb::make_filter<void, size_t>(tbb::filter_mode::serial_in_order,
                                       [&](tbb::flow_control& fc) -> size_t {
                                         while (next < end && kept[next]) keep(next++);
                                         // After a signal no step is started.
                                         if (next >= end || stop_requested()) {
                                           fc.stop();
                                           return 0;
                                         }
                                         return next++;
                                       }) &
            tbb::make_filter<size_t, Done>(tbb::filter_mode::parallel,
                                           [&](size_t index) {
                                             Done done;
                                             done.index = index;
                                             run_whole([&] {
                                               const StepProduct product =
                                                   compute(index, &base, done.times);
                                               done.chunk = write(product, base, done.times);
                                               done.counters = product.counters;
                                               log_step(product, done.times, done.chunk);
                                             });
                                             return done;
                                           }) &
            tbb::make_filter<Done, void>(tbb::filter_mode::serial_in_order, [&](Done done) {
              const int64_t from = source_steps[done.index];
              manifest.steps[done.index] = {int64_t(done.index), from, source.times[size_t(from)],
                                            done.chunk};
              ++report.steps_written;
              report.times.add(done.times);
              StepCounters& c = report.counters;
              c.flipped_cells += done.counters.flipped_cells;
              c.steiner_points += done.counters.steiner_points;
              c.gradient_widened += done.counters.gradient_widened;
              c.gradient_fallbacks += done.counters.gradient_fallbacks;
              c.cell_to_point_arrays += done.counters.cell_to_point_arrays;
              note_chunk();
              progress.advance();
            }));
    if (stop_requested()) throw_interrupted();
    if (sharded) {
      Manifest part = manifest;
      part.steps.assign(manifest.steps.begin() + block.first, manifest.steps.begin() + block.end());
      if (!with_base) part.base = ManifestChunk{};
      write_shard_part(options.output, shard, part, source_steps.size());
      const FinalizeResult finished = finalize_sharded_store(options.output);
      report.manifest_written = finished.complete;
      if (finished.complete)
        spdlog::info("{}: shard {} was the last; every part is there, manifest written",
                     options.output, shard.text());
      else
        spdlog::info(
            "{}: shard {} done; {} of {} steps in the store, waiting for {}; the last shard to "
            "finish writes the manifest (or hv-preprocess --finalize)",
            options.output, shard.text(), finished.steps_done, finished.steps,
            finished.describe_missing());
    } else {
      writer.finish(manifest);
      remove_shard_parts(options.output);  // of an unfinished sharded run, now finished whole
    }
  } catch (...) {
    progress.finish();
    std::error_code ec;
    remove_own_temporaries(options.output);
    const bool any_chunk = has_step_chunk(options.output);
    if (sharded) {
      spdlog::warn(
          "{}: shard {} unfinished; its finished chunks are kept: rerun it with --shard "
          "{} --resume",
          options.output, shard.text(), shard.text());
    } else if (created && !any_chunk) {
      fs::remove(fs::path(options.output) / kBaseChunkName, ec);
      prepared.lock.release();
      fs::remove(options.output, ec);  // only when empty: another process may have come since
    } else if (any_chunk && !fs::exists(fs::path(options.output) / kManifestName, ec)) {
      spdlog::warn("{}: unfinished store (no manifest); finished chunks are kept for --resume",
                   options.output);
    }
    throw;
  }
  progress.finish();
  report.base_bytes = with_base ? manifest.base.bytes : 0;
  report.store_bytes = manifest.total_bytes();  // of this run's chunks, for a shard
  report.wall_s = seconds_since(run_start);
  spdlog::info(
      "{}{}: {} steps ({} computed, {} kept), {} in {:.2f}s; {} flipped cells, {} "
      "Steiner points, {} cell-to-point arrays, {} gradient fallbacks ({} widened)",
      options.output, sharded ? " shard " + shard.text() : std::string(), report.steps,
      report.steps_written, report.steps_kept, format_bytes(report.store_bytes), report.wall_s,
      report.counters.flipped_cells, report.counters.steiner_points,
      report.counters.cell_to_point_arrays, report.counters.gradient_fallbacks,
      report.counters.gradient_widened);
  return report;
}

}  // namespace hv
