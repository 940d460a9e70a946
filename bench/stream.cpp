// bench_stream: does the step cache hide loading behind rendering? An animation over a series
// larger than the host cache, timed three ways for the same frames:
//   load-only    every frame's step read one after another, nothing rendered;
//   render-only  every frame rendered on a step already in memory;
//   pipelined    the StepCache with the frame schedule: the cache thread reads ahead while the
//                frame renders.
// The goal (issue 6) is a steady pipelined frame time within 10% of max(render, load).
// Steps are synthetic (--step-mib of values, --read-ms of simulated disk latency on top of the
// real work of filling them) or read from a store (--store, --field). "Rendering" is a CPU pass
// over the step's values that lasts --render-ms, standing in for the ray caster so that the
// benchmark measures the cache and not the renderer.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <numeric>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "core/error.h"
#include "core/parse.h"
#include "store/store_reader.h"
#include "stream/step_cache.h"
#include "stream/store_loader.h"

using namespace hv;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Touches the step's values for `duration`, like a renderer sampling the field; or, with
// `sleep`, waits that long, as the render thread does while the GPU renders.
double fake_render(const StepView& view, std::chrono::duration<double> duration, bool sleep) {
  const auto start = Clock::now();
  if (sleep) {
    std::this_thread::sleep_for(duration);
    return view.vertex_values.empty() ? 0.0 : view.vertex_values[0];
  }
  double sum = 0.0;
  uint64_t index = 0;
  const uint64_t count = std::max<uint64_t>(view.vertex_values.size(), 1);
  while (Clock::now() - start < duration) {
    for (int i = 0; i < 4096; ++i) {
      if (!view.vertex_values.empty()) sum += view.vertex_values[index % count];
      index = index * 6364136223846793005ull + 1442695040888963407ull;
    }
  }
  return sum;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Step cache benchmark: pipelined frames against render-only and load-only",
               "bench_stream"};
  int64_t steps = 24, frames = 48;
  double step_mib = 64, read_ms = 30, render_ms = 40;
  std::string host_cache, store, field;
  bool render_sleep = false;
  app.add_option("--steps", steps, "synthetic series length")->check(CLI::Range(2, 100000));
  app.add_option("--frames", frames, "frames (frame i shows step i mod steps)");
  app.add_option("--step-mib", step_mib, "synthetic step size (MiB)");
  app.add_option("--read-ms", read_ms, "simulated disk latency per synthetic step (ms)");
  app.add_option("--render-ms", render_ms, "render time per frame (ms)");
  app.add_flag("--render-sleep", render_sleep,
               "the render thread waits instead of computing (as with a GPU renderer)");
  app.add_option("--host-cache", host_cache, "L2 capacity (default: 4 steps)");
  app.add_option("--store", store, "read the steps from this store instead");
  app.add_option("--field", field, "the variable to read from --store");
  CLI11_PARSE(app, argc, argv);
  try {
    StepLoader loader;
    uint64_t step_bytes = 0;
    if (!store.empty()) {
      const StoreReader reader = StoreReader::open(store);
      steps = static_cast<int64_t>(reader.step_count());
      if (field.empty()) field = reader.manifest().variables.at(0).name;
      loader = make_store_loader(reader, StepNeeds{field, false, true});
      LoadTimes times;
      step_bytes = loader(0, times, false).bytes();
    } else {
      const uint64_t values = static_cast<uint64_t>(step_mib * 1024 * 1024 / sizeof(float));
      const auto latency = std::chrono::duration<double, std::milli>(read_ms);
      StepCounts counts{};
      counts[step_array::vertex_values] = values;
      loader = [counts, values, latency](int64_t step, LoadTimes& times, bool page_locked) {
        const auto start = Clock::now();
        HostStep host = HostStep::allocate(counts, page_locked);  // filled in place
        host.step_index = step;
        Span<float> filled = host.arrays().vertex_values;
        std::iota(filled.begin(), filled.end(), static_cast<float>(step));
        std::this_thread::sleep_until(start + latency);
        times.read_s = seconds_since(start);
        times.bytes_read = values * sizeof(float);
        return host;
      };
      step_bytes = StepLayout::plan(counts).bytes;
    }
    const uint64_t capacity = host_cache.empty() ? 4 * step_bytes : parse_byte_size(host_cache);
    std::vector<int64_t> schedule(static_cast<size_t>(frames));
    for (int64_t f = 0; f < frames; ++f) schedule[static_cast<size_t>(f)] = f % steps;
    const auto render_time = std::chrono::duration<double, std::milli>(render_ms);
    fmt::print("series: {} steps of {} ({} in all), host cache {}, {} frames\n", steps,
               format_bytes(step_bytes), format_bytes(step_bytes * static_cast<uint64_t>(steps)),
               format_bytes(capacity), frames);

    // load-only: the same frames' steps read in order (a step held over several frames is read
    // once, as the cache would).
    auto start = Clock::now();
    for (int64_t f = 0; f < frames; ++f) {
      if (f > 0 && schedule[f] == schedule[f - 1]) continue;
      LoadTimes times;
      const HostStep loaded = loader(schedule[static_cast<size_t>(f)], times, false);
      if (loaded.bytes() == 0) fail(ExitCode::runtime, "empty step");
    }
    const double load_per_frame = seconds_since(start) / static_cast<double>(frames);

    // render-only: every frame on one resident step.
    LoadTimes times;
    const HostStep resident = loader(0, times, false);
    start = Clock::now();
    double checksum = 0.0;
    for (int64_t f = 0; f < frames; ++f)
      checksum += fake_render(resident.view(), render_time, render_sleep);
    const double render_per_frame = seconds_since(start) / static_cast<double>(frames);

    // pipelined: through the cache, which starts reading at construction; the clock starts at
    // the first frame's acquire, and the steady state leaves out that first frame's wait.
    StepCache cache(loader, StepPriority::for_schedule(schedule, steps),
                    {.host_capacity = capacity});
    start = Clock::now();
    double first_frame = 0.0, wait = 0.0, load = 0.0;
    for (int64_t f = 0; f < frames; ++f) {
      const auto frame_start = Clock::now();
      StepLease lease = cache.acquire_frame(f);
      checksum += fake_render(lease.view(), render_time, render_sleep);
      wait += lease.stats().wait_s;
      load += lease.stats().load_s();
      if (f == 0) first_frame = seconds_since(frame_start);
    }
    const double total = seconds_since(start);
    const double steady =
        (total - first_frame) / static_cast<double>(std::max<int64_t>(frames - 1, 1));
    const double bound = std::max(render_per_frame, load_per_frame);
    const CacheCounters counters = cache.counters();
    fmt::print("load-only    {:8.2f} ms/frame\n", load_per_frame * 1e3);
    fmt::print("render-only  {:8.2f} ms/frame\n", render_per_frame * 1e3);
    fmt::print(
        "pipelined    {:8.2f} ms/frame steady ({:.2f} ms first frame), {:.1f}% of "
        "max(render, load)\n",
        steady * 1e3, first_frame * 1e3, 100.0 * steady / bound);
    fmt::print(
        "load hidden  {:.1f}% (wait {:.1f} ms of {:.1f} ms load); {} loads, {} evictions, "
        "peak L2 {}\n",
        load > 0 ? 100.0 * std::clamp(1.0 - wait / load, 0.0, 1.0) : 100.0, wait * 1e3, load * 1e3,
        counters.loads, counters.host_evictions, format_bytes(counters.peak_host_bytes));
    if (checksum == 42.0) std::puts("");  // keeps the render loop from being optimised away
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_stream: %s\n", e.what());
    return static_cast<int>(e.code());
  }
}
