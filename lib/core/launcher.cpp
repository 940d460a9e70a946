#include "core/launcher.h"

#include <charconv>
#include <cstdlib>

#include <fmt/format.h>

#include "core/error.h"

namespace hv {

namespace {

// A non-negative decimal integer, all of `text`.
std::optional<int64_t> parse_count(const std::string& text) {
  int64_t value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || value < 0) return std::nullopt;
  return value;
}

// The variable as a number, nullopt when unset, Error(usage) naming it when it is no number.
std::optional<int64_t> number_variable(const Environment& env, const std::string& name) {
  const std::optional<std::string> text = env(name);
  if (!text) return std::nullopt;
  const std::optional<int64_t> value = parse_count(*text);
  if (!value)
    fail(ExitCode::usage,
         "{}={}: not a non-negative integer (set by the launcher; unset it or "
         "pass --shard I/N)",
         name, *text);
  return value;
}

// A rank R of a size N from two variables, both set or neither.
std::optional<Shard> rank_pair(const Environment& env, const std::string& rank_name,
                               const std::string& size_name) {
  const std::optional<int64_t> rank = number_variable(env, rank_name);
  const std::optional<int64_t> size = number_variable(env, size_name);
  if (!rank && !size) return std::nullopt;
  if (!rank || !size)
    fail(ExitCode::usage,
         "{} is set without {}: cannot tell this process's shard (pass --shard "
         "I/N)",
         rank ? rank_name : size_name, rank ? size_name : rank_name);
  if (*size < 1 || *rank >= *size)
    fail(ExitCode::usage, "{}={} with {}={}: the rank must be below the size", rank_name, *rank,
         size_name, *size);
  return Shard{*rank, *size, fmt::format("{}={} of {}={}", rank_name, *rank, size_name, *size)};
}

std::optional<Shard> task_in_step(const Environment& env) {
  if (auto s = rank_pair(env, "OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE")) return s;
  if (auto s = rank_pair(env, "PMI_RANK", "PMI_SIZE")) return s;
  if (env("SLURM_PROCID")) {
    // srun's step may be smaller than the job (srun -n 2 in a job of 4 tasks).
    if (env("SLURM_STEP_NUM_TASKS")) return rank_pair(env, "SLURM_PROCID", "SLURM_STEP_NUM_TASKS");
    return rank_pair(env, "SLURM_PROCID", "SLURM_NTASKS");
  }
  return std::nullopt;
}

std::optional<Shard> array_task(const Environment& env) {
  const std::optional<int64_t> id = number_variable(env, "SLURM_ARRAY_TASK_ID");
  if (!id) return std::nullopt;
  const std::optional<int64_t> min = number_variable(env, "SLURM_ARRAY_TASK_MIN");
  const std::optional<int64_t> max = number_variable(env, "SLURM_ARRAY_TASK_MAX");
  const std::optional<int64_t> step = number_variable(env, "SLURM_ARRAY_TASK_STEP");
  const std::optional<int64_t> count = number_variable(env, "SLURM_ARRAY_TASK_COUNT");
  Shard shard;
  if (min && max) {
    const int64_t stride = step.value_or(1);
    if (stride < 1 || *max < *min)
      fail(ExitCode::usage, "SLURM_ARRAY_TASK_MIN={} MAX={} STEP={}: not an array range", *min,
           *max, stride);
    if (*id < *min || *id > *max || (*id - *min) % stride != 0)
      fail(ExitCode::usage, "SLURM_ARRAY_TASK_ID={} is not one of the array {}-{}:{}", *id, *min,
           *max, stride);
    shard.index = (*id - *min) / stride;
    shard.count = (*max - *min) / stride + 1;
    // An array of a list (--array=1,4,9) or with a gap has fewer tasks than its range: its
    // tasks cannot be told apart from a range's, so it is refused rather than leaving work out.
    if (count && *count != shard.count)
      fail(ExitCode::usage,
           "SLURM_ARRAY_TASK_COUNT={} but the array {}-{}:{} has {} tasks: hv shards a job "
           "array given as a range (sbatch --array=0-{}); pass --shard I/N for others",
           *count, *min, *max, stride, shard.count, shard.count - 1);
    shard.source =
        fmt::format("SLURM_ARRAY_TASK_ID={} of SLURM_ARRAY_TASK_MIN..MAX={}..{}{}", *id, *min, *max,
                    stride > 1 ? fmt::format(" step {}", stride) : std::string());
  } else if (count) {
    if (*count < 1 || *id >= *count)
      fail(ExitCode::usage,
           "SLURM_ARRAY_TASK_ID={} with SLURM_ARRAY_TASK_COUNT={} (and no _MIN/_MAX): the "
           "task id must be below the count",
           *id, *count);
    shard = Shard{*id, *count,
                  fmt::format("SLURM_ARRAY_TASK_ID={} of SLURM_ARRAY_TASK_COUNT={}", *id, *count)};
  } else {
    fail(ExitCode::usage,
         "SLURM_ARRAY_TASK_ID={} is set without SLURM_ARRAY_TASK_COUNT or "
         "SLURM_ARRAY_TASK_MIN/MAX: cannot tell the array's size (pass --shard I/N)",
         *id);
  }
  return shard;
}

}  // namespace

Environment process_environment() {
  return [](const std::string& name) -> std::optional<std::string> {
    const char* value = std::getenv(name.c_str());
    if (value == nullptr) return std::nullopt;
    return std::string(value);
  };
}

std::string Shard::text() const {
  return fmt::format("{}/{}", index, count);
}

Shard parse_shard(const std::string& text, const std::string& where) {
  const size_t slash = text.find('/');
  const std::optional<int64_t> index =
      slash == std::string::npos ? std::nullopt : parse_count(text.substr(0, slash));
  const std::optional<int64_t> count =
      slash == std::string::npos ? std::nullopt : parse_count(text.substr(slash + 1));
  if (!index || !count)
    fail(ExitCode::usage, "{} {}: expected I/N, shard I (from 0) of N, e.g. 0/4", where, text);
  if (*count < 1) fail(ExitCode::usage, "{} {}: N must be at least 1", where, text);
  if (*index >= *count)
    fail(ExitCode::usage, "{} {}: shards count from 0, so I is 0 to {}", where, text, *count - 1);
  return Shard{*index, *count, fmt::format("{} {}", where, text)};
}

std::optional<Shard> shard_from_environment(const Environment& env) {
  const std::optional<Shard> array = array_task(env);
  const std::optional<Shard> task = task_in_step(env);
  if (array && task && task->count > 1) {
    return Shard{array->index * task->count + task->index, array->count * task->count,
                 array->source + ", " + task->source};
  }
  if (array) return array;
  return task;
}

Shard resolve_shard(const std::string& flag, const Environment& env) {
  if (!flag.empty()) return parse_shard(flag);
  if (std::optional<Shard> shard = shard_from_environment(env)) return *shard;
  return Shard{};
}

IndexBlock shard_block(int64_t items, const Shard& shard) {
  HV_CHECK(items >= 0 && shard.count >= 1 && shard.index >= 0 && shard.index < shard.count);
  const int64_t base = items / shard.count, extra = items % shard.count;
  const int64_t first = shard.index * base + std::min(shard.index, extra);
  return {first, base + (shard.index < extra ? 1 : 0)};
}

std::optional<LocalRank> local_rank_from_environment(const Environment& env) {
  for (const char* name : {"OMPI_COMM_WORLD_LOCAL_RANK", "MPI_LOCALRANKID", "SLURM_LOCALID"}) {
    if (const std::optional<int64_t> rank = number_variable(env, name))
      return LocalRank{*rank, fmt::format("{}={}", name, *rank)};
  }
  return std::nullopt;
}

DeviceChoice choose_cuda_device(std::optional<int> requested, int visible, const Environment& env) {
  const std::optional<std::string> mask = env("CUDA_VISIBLE_DEVICES");
  const std::string seen = mask ? fmt::format(" (CUDA_VISIBLE_DEVICES={})", *mask) : std::string();
  if (visible < 1) fail(ExitCode::runtime, "--device cuda: no visible CUDA device{}", seen);
  if (requested) {
    if (*requested < 0 || *requested >= visible)
      fail(ExitCode::usage, "--device cuda:{}: this process sees {} CUDA device{}{}, 0 to {}",
           *requested, visible, visible == 1 ? "" : "s", seen, visible - 1);
    return {*requested, fmt::format("--device cuda:{}", *requested), false};
  }
  const std::optional<LocalRank> local = local_rank_from_environment(env);
  if (!local) return {0, fmt::format("the first of {} visible{}", visible, seen), false};
  DeviceChoice choice;
  choice.device = static_cast<int>(local->rank % visible);
  // With a mask each rank may see devices of its own (Slurm's binding): sharing cannot be told.
  choice.shared = !mask && local->rank >= visible;
  choice.reason =
      visible == 1 ? fmt::format("the one visible device{} for local rank {}", seen, local->source)
                   : fmt::format("{} of {} visible devices{}", local->source, visible, seen);
  return choice;
}

}  // namespace hv
