// core/launcher.h: the shard and the GPU a process takes from --shard and the variables of
// Slurm, srun, Open MPI and PMI launchers, every variable set alone and in the combinations
// launchers make, and clear refusals of values that cannot be right.
#include <map>
#include <set>
#include <string>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "core/launcher.h"
#include "render/render_options.h"

using namespace hv;

namespace {

Environment env_of(std::map<std::string, std::string> values) {
  return [values](const std::string& name) -> std::optional<std::string> {
    const auto it = values.find(name);
    if (it == values.end()) return std::nullopt;
    return it->second;
  };
}

// The message of the usage error `fn` throws.
template <typename Fn>
std::string usage_error(Fn&& fn) {
  try {
    fn();
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::usage);
    return e.what();
  }
  FAIL("no error");
  return {};
}

}  // namespace

TEST_CASE("launcher: --shard I/N parses, 0-based, and names what is wrong", "[launcher]") {
  const Shard s = parse_shard("2/8");
  CHECK(s.index == 2);
  CHECK(s.count == 8);
  CHECK(s.text() == "2/8");
  CHECK(s.sharded());
  CHECK_FALSE(parse_shard("0/1").sharded());
  CHECK_THAT(usage_error([] { parse_shard("4/4"); }), Catch::Contains("I is 0 to 3"));
  CHECK_THAT(usage_error([] { parse_shard("0/0"); }), Catch::Contains("at least 1"));
  for (const char* bad : {"3", "a/4", "1/", "/4", "-1/4", "1/4/2", "1 /4", ""})
    CHECK_THAT(usage_error([&] { parse_shard(bad); }), Catch::Contains("expected I/N"));
}

TEST_CASE("launcher: every launcher's variables give the shard and say where it came from",
          "[launcher]") {
  CHECK_FALSE(shard_from_environment(env_of({})));
  CHECK(resolve_shard("", env_of({})).count == 1);

  auto shard_of = [](std::map<std::string, std::string> values) {
    const std::optional<Shard> s = shard_from_environment(env_of(std::move(values)));
    REQUIRE(s);
    return *s;
  };
  Shard s = shard_of({{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_COUNT", "5"}});
  CHECK((s.index == 3 && s.count == 5));
  CHECK_THAT(s.source, Catch::Contains("SLURM_ARRAY_TASK_ID=3"));
  // sbatch --array=1-4: ids 1..4 are shards 0..3.
  s = shard_of({{"SLURM_ARRAY_TASK_ID", "1"},
                {"SLURM_ARRAY_TASK_MIN", "1"},
                {"SLURM_ARRAY_TASK_MAX", "4"},
                {"SLURM_ARRAY_TASK_COUNT", "4"}});
  CHECK((s.index == 0 && s.count == 4));
  // sbatch --array=0-12:4: ids 0, 4, 8, 12.
  s = shard_of({{"SLURM_ARRAY_TASK_ID", "8"},
                {"SLURM_ARRAY_TASK_MIN", "0"},
                {"SLURM_ARRAY_TASK_MAX", "12"},
                {"SLURM_ARRAY_TASK_STEP", "4"}});
  CHECK((s.index == 2 && s.count == 4));
  s = shard_of({{"SLURM_PROCID", "5"}, {"SLURM_NTASKS", "8"}});
  CHECK((s.index == 5 && s.count == 8));
  CHECK(s.source == "SLURM_PROCID=5 of SLURM_NTASKS=8");
  // srun -n 2 inside a job of 8 tasks: the step's size counts.
  s = shard_of({{"SLURM_PROCID", "1"}, {"SLURM_NTASKS", "8"}, {"SLURM_STEP_NUM_TASKS", "2"}});
  CHECK((s.index == 1 && s.count == 2));
  s = shard_of({{"OMPI_COMM_WORLD_RANK", "3"}, {"OMPI_COMM_WORLD_SIZE", "4"}});
  CHECK((s.index == 3 && s.count == 4));
  s = shard_of({{"PMI_RANK", "0"}, {"PMI_SIZE", "2"}});
  CHECK((s.index == 0 && s.count == 2));
  // mpirun inside a Slurm job: the batch step's SLURM_PROCID 0 does not count, MPI's rank does.
  s = shard_of({{"SLURM_PROCID", "0"},
                {"SLURM_NTASKS", "4"},
                {"OMPI_COMM_WORLD_RANK", "2"},
                {"OMPI_COMM_WORLD_SIZE", "4"}});
  CHECK((s.index == 2 && s.count == 4));
  CHECK_THAT(s.source, Catch::StartsWith("OMPI_COMM_WORLD_RANK=2"));
  // An array of 3 tasks of 4 ranks each: 12 shards, task-major.
  s = shard_of({{"SLURM_ARRAY_TASK_ID", "2"},
                {"SLURM_ARRAY_TASK_COUNT", "3"},
                {"SLURM_PROCID", "1"},
                {"SLURM_NTASKS", "4"}});
  CHECK((s.index == 9 && s.count == 12));
  // --shard wins over the environment.
  s = resolve_shard("1/2", env_of({{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_COUNT", "5"}}));
  CHECK((s.index == 1 && s.count == 2 && s.source == "--shard 1/2"));
}

TEST_CASE("launcher: inconsistent or malformed launcher variables are refused by name",
          "[launcher]") {
  auto refused = [](std::map<std::string, std::string> values) {
    return usage_error([&] { shard_from_environment(env_of(std::move(values))); });
  };
  CHECK_THAT(refused({{"SLURM_ARRAY_TASK_ID", "x"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}),
             Catch::Contains("SLURM_ARRAY_TASK_ID=x: not a non-negative integer"));
  CHECK_THAT(refused({{"SLURM_ARRAY_TASK_ID", "4"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}),
             Catch::Contains("below the count"));
  CHECK_THAT(refused({{"SLURM_ARRAY_TASK_ID", "2"}}), Catch::Contains("cannot tell the array"));
  // sbatch --array=1,3,7: 3 tasks over a range of 7 ids.
  CHECK_THAT(refused({{"SLURM_ARRAY_TASK_ID", "3"},
                      {"SLURM_ARRAY_TASK_MIN", "1"},
                      {"SLURM_ARRAY_TASK_MAX", "7"},
                      {"SLURM_ARRAY_TASK_COUNT", "3"}}),
             Catch::Contains("as a range"));
  CHECK_THAT(refused({{"SLURM_ARRAY_TASK_ID", "9"},
                      {"SLURM_ARRAY_TASK_MIN", "0"},
                      {"SLURM_ARRAY_TASK_MAX", "3"}}),
             Catch::Contains("is not one of the array 0-3"));
  CHECK_THAT(refused({{"OMPI_COMM_WORLD_RANK", "4"}, {"OMPI_COMM_WORLD_SIZE", "4"}}),
             Catch::Contains("below the size"));
  CHECK_THAT(refused({{"PMI_RANK", "1"}}), Catch::Contains("PMI_RANK is set without PMI_SIZE"));
  CHECK_THAT(refused({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "0"}}),
             Catch::Contains("below the size"));
}

TEST_CASE("launcher: shard blocks tile the items, contiguous, sizes within one", "[launcher]") {
  for (int64_t items : {0, 1, 5, 7, 24, 263}) {
    for (int64_t count : {1, 2, 3, 4, 8, 300}) {
      int64_t next = 0, smallest = items, largest = 0;
      for (int64_t i = 0; i < count; ++i) {
        const IndexBlock b = shard_block(items, Shard{i, count, ""});
        CHECK(b.first == next);
        next = b.end();
        smallest = std::min(smallest, b.count);
        largest = std::max(largest, b.count);
      }
      CHECK(next == items);
      CHECK(largest - smallest <= 1);
    }
  }
  const IndexBlock b = shard_block(7, Shard{1, 3, ""});  // 3, 2, 2
  CHECK((b.first == 3 && b.count == 2));
}

TEST_CASE("launcher: the local rank picks the GPU unless --device cuda:K or the mask does",
          "[launcher]") {
  CHECK_FALSE(local_rank_from_environment(env_of({})));
  CHECK(local_rank_from_environment(env_of({{"SLURM_LOCALID", "3"}}))->rank == 3);
  CHECK(local_rank_from_environment(env_of({{"MPI_LOCALRANKID", "2"}}))->rank == 2);
  const auto both = local_rank_from_environment(
      env_of({{"SLURM_LOCALID", "0"}, {"OMPI_COMM_WORLD_LOCAL_RANK", "1"}}));
  CHECK(both->rank == 1);  // mpirun's, not the batch step's
  CHECK(both->source == "OMPI_COMM_WORLD_LOCAL_RANK=1");
  CHECK_THAT(usage_error([] {
               local_rank_from_environment(env_of({{"SLURM_LOCALID", "-1"}}));
             }),
             Catch::Contains("SLURM_LOCALID=-1"));

  CHECK(choose_cuda_device(std::nullopt, 4, env_of({})).device == 0);
  DeviceChoice c = choose_cuda_device(std::nullopt, 4, env_of({{"SLURM_LOCALID", "3"}}));
  CHECK((c.device == 3 && !c.shared));
  c = choose_cuda_device(std::nullopt, 2, env_of({{"OMPI_COMM_WORLD_LOCAL_RANK", "3"}}));
  CHECK((c.device == 1 && c.shared));
  // Slurm's --gpus-per-task=1: each task sees one device, its own.
  c = choose_cuda_device(std::nullopt, 1,
                         env_of({{"SLURM_LOCALID", "2"}, {"CUDA_VISIBLE_DEVICES", "2"}}));
  CHECK((c.device == 0 && !c.shared));
  CHECK_THAT(c.reason, Catch::Contains("CUDA_VISIBLE_DEVICES=2"));
  c = choose_cuda_device(1, 2, env_of({{"SLURM_LOCALID", "0"}}));
  CHECK(c.device == 1);
  CHECK(c.reason == "--device cuda:1");
  CHECK_THAT(usage_error([] { choose_cuda_device(2, 2, env_of({})); }),
             Catch::Contains("--device cuda:2: this process sees 2 CUDA devices, 0 to 1"));
}

TEST_CASE("launcher: --device cuda:K parses into the device options", "[launcher]") {
  CHECK_FALSE(parse_device_options("cuda", "", "").cuda_device);
  CHECK(parse_device_options("cuda:3", "", "").cuda_device == 3);
  CHECK(parse_device_options("cuda:3", "", "").device == Device::cuda);
  for (const char* bad : {"cuda:", "cuda:x", "cuda:-1", "cpu:0", "cuda:1:2"})
    CHECK_THAT(usage_error([&] { parse_device_options(bad, "", ""); }),
               Catch::Contains("expected cpu, cuda or cuda:K"));
}
