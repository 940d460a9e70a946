// Where this process sits among the processes a launcher started: which shard of the work it
// does (--shard I/N, or Slurm job arrays, srun, mpirun and other PMI launchers through the
// variables they set) and which GPU of its node it uses (the local rank). No MPI library is
// involved: the launchers' environment says all of it. docs/cluster.md lists the variables.
//
// A shard is 0-based: shard I of N, 0 <= I < N. The work is split into N contiguous blocks
// whose sizes differ by at most one, the first blocks the larger (shard_block), so that every
// item is done exactly once and a shard's items are neighbours (steps that share cache lines,
// frames whose steps follow each other).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace hv {

// A variable's value, or nullopt when it is not set. Tests pass a map; the tools the process's
// environment (process_environment()).
using Environment = std::function<std::optional<std::string>(const std::string& name)>;
Environment process_environment();

struct Shard {
  int64_t index = 0;
  int64_t count = 1;
  std::string source = "default";  // what decided it, for the log: "--shard 2/4", "SLURM_..."

  bool sharded() const { return count > 1; }
  std::string text() const;  // "2/4"
};

// "I/N" with 0 <= I < N (Error(usage) naming `where` and the text otherwise).
Shard parse_shard(const std::string& text, const std::string& where = "--shard");

// The shard the launcher's variables give, or nullopt when none is set. A job array's task and
// a task within the job step combine: array task A of NA, rank R of NR is shard A*NR+R of
// NA*NR. Ranks: OMPI_COMM_WORLD_RANK/SIZE (Open MPI), PMI_RANK/PMI_SIZE (MPICH, Intel MPI,
// srun --mpi=pmi2), SLURM_PROCID with SLURM_STEP_NUM_TASKS or SLURM_NTASKS (srun), the first
// set wins (mpirun inside a Slurm job sees the batch step's SLURM_PROCID 0 too). Arrays:
// SLURM_ARRAY_TASK_ID with SLURM_ARRAY_TASK_MIN/MAX (and _STEP) or SLURM_ARRAY_TASK_COUNT.
// A value that is no number, out of range or inconsistent is Error(usage) naming the variable.
std::optional<Shard> shard_from_environment(const Environment& env);

// --shard when given (not empty), else the environment, else shard 0 of 1.
Shard resolve_shard(const std::string& flag, const Environment& env);

// Shard `shard`'s block of `items` items: [first, first + count).
struct IndexBlock {
  int64_t first = 0;
  int64_t count = 0;
  int64_t end() const { return first + count; }
  bool contains(int64_t i) const { return i >= first && i < end(); }
};
IndexBlock shard_block(int64_t items, const Shard& shard);

// The process's rank among those of its node: OMPI_COMM_WORLD_LOCAL_RANK, MPI_LOCALRANKID,
// SLURM_LOCALID (the first set wins); nullopt when none is set.
struct LocalRank {
  int64_t rank = 0;
  std::string source;  // "SLURM_LOCALID=1"
};
std::optional<LocalRank> local_rank_from_environment(const Environment& env);

// Which CUDA device (an index among the visible ones) a process uses. `requested` is the K of
// --device cuda:K. Otherwise the local rank picks one of the `visible` devices (rank modulo
// visible, so ranks share GPUs round-robin when there are more ranks than GPUs); a node whose
// CUDA_VISIBLE_DEVICES leaves one device (Slurm's --gpus-per-task=1) gives every rank device 0.
// Error(usage) when `requested` is not among the visible devices.
struct DeviceChoice {
  int device = 0;
  std::string reason;  // for the log
  // This GPU serves several ranks: no CUDA_VISIBLE_DEVICES, and a local rank past the devices.
  bool shared = false;
};
DeviceChoice choose_cuda_device(std::optional<int> requested, int visible, const Environment& env);

}  // namespace hv
