// Many processes, one result (issue 21, docs/cluster.md): hv-preprocess and hv-render split
// by --shard I/N, by emulated Slurm array variables and by mpirun give, together, exactly what
// one process gives, bit for bit; a shard that dies is rerun alone and completes the set; the
// shards' stats merge into one file; a whole-store writer is kept out while shards write.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/writer_lock.h"
#include "fault_fixture.h"
#include "store/store_lock.h"

namespace fs = std::filesystem;
using namespace hv;
using hv::test::files_of;
using hv::test::run_tool;
using hv::test::spawn_tool;
using hv::test::store_problems;
using hv::test::ToolRun;
using hv::test::wait_tool;

namespace {

constexpr int kShards = 4;

// The emulated variables of task `i` of `sbatch --array=0-3`.
std::vector<std::string> slurm_array_task(int i) {
  return {"SLURM_ARRAY_TASK_ID=" + std::to_string(i), "SLURM_ARRAY_TASK_MIN=0",
          "SLURM_ARRAY_TASK_MAX=" + std::to_string(kShards - 1),
          "SLURM_ARRAY_TASK_COUNT=" + std::to_string(kShards)};
}

// Runs the four shards at once, each with its own variables, and returns how each ended.
std::vector<ToolRun> run_shards(const std::string& tool,
                                const std::vector<std::vector<std::string>>& args,
                                const std::vector<std::vector<std::string>>& env,
                                const fs::path& logs) {
  std::vector<test::Spawned> spawned;
  for (size_t i = 0; i < args.size(); ++i)
    spawned.push_back(spawn_tool(tool, args[i],
                                 (logs / ("shard" + std::to_string(i) + ".log")).string(),
                                 env.empty() ? std::vector<std::string>{} : env[i]));
  std::vector<ToolRun> runs;
  for (const test::Spawned& s : spawned) runs.push_back(wait_tool(s));
  return runs;
}

// Every file of a store (no lock or part may be left).
std::map<std::string, std::string> store_files(const fs::path& dir) {
  return files_of(dir);
}

// The frames a render wrote (PNG), by name.
std::map<std::string, std::string> frames_of(const fs::path& dir) {
  std::map<std::string, std::string> frames;
  for (auto& [name, bytes] : files_of(dir))
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".png") == 0) frames[name] = bytes;
  return frames;
}

bool has_mpirun() {
  return std::system("command -v mpirun >/dev/null 2>&1") == 0;
}

}  // namespace

TEST_CASE(
    "sharded preprocessing: four shards at once give the single-process store, byte "
    "for byte",
    "[shards][preprocess]") {
  const std::string series = test::tiny_series(5);
  const fs::path dir = test::fresh_dir("shards_preprocess");
  const fs::path single = dir / "single.hvs";
  const ToolRun one =
      run_tool("hv-preprocess", series + " -q --progress never -o " + single.string());
  INFO(one.output);
  REQUIRE(one.code == 0);
  const auto expected = store_files(single);

  SECTION("emulated Slurm array tasks: the last to finish writes the manifest") {
    const fs::path store = dir / "array.hvs";
    std::vector<std::vector<std::string>> args, env;
    for (int i = 0; i < kShards; ++i) {
      args.push_back({series, "-o", store.string(), "--progress", "never", "-j", "1"});
      env.push_back(slurm_array_task(i));
    }
    const std::vector<ToolRun> runs = run_shards("hv-preprocess", args, env, dir);
    int wrote_manifest = 0;
    for (const ToolRun& r : runs) {
      INFO(r.output);
      CHECK(r.code == 0);
      CHECK_THAT(r.output, Catch::Contains("from SLURM_ARRAY_TASK_ID="));
      if (r.output.find("manifest written") != std::string::npos) ++wrote_manifest;
    }
    CHECK(wrote_manifest >= 1);
    CHECK(store_files(store) == expected);
    CHECK(store_problems(store.string()).empty());
  }

  SECTION("one shard killed: --finalize names it, and rerun alone it completes the store") {
    const fs::path store = dir / "killed.hvs";
    std::vector<std::vector<std::string>> args, env;
    for (int i = 0; i < kShards; ++i) {
      args.push_back({series, "-o", store.string(), "-q", "--progress", "never", "-j", "1",
                      "--shard", std::to_string(i) + "/" + std::to_string(kShards)});
      // Shard 0 (steps 0 and 1, and the base) dies after its first chunk.
      env.push_back(i == 0 ? std::vector<std::string>{"HV_TEST_KILL_AFTER_CHUNKS=1"}
                           : std::vector<std::string>{});
    }
    const std::vector<ToolRun> runs = run_shards("hv-preprocess", args, env, dir);
    CHECK(runs[0].code == 128 + 9);
    for (int i = 1; i < kShards; ++i) CHECK(runs[size_t(i)].code == 0);
    CHECK_FALSE(fs::exists(store / "manifest.json"));

    const ToolRun finalize = run_tool("hv-preprocess", "--finalize -q -o " + store.string());
    CHECK(finalize.code == 4);
    CHECK_THAT(finalize.output, Catch::Contains("shard 0/4"));

    // A part record whose counts would size the finalizer's tables past any store is refused
    // before they are sized (the audit of allocations sized by input).
    {
      const fs::path part = store / "shard_0001_of_0004.part";
      REQUIRE(fs::exists(part));
      std::ifstream in(part);
      const nlohmann::json saved = nlohmann::json::parse(in);
      in.close();
      nlohmann::json huge = saved;
      huge["steps"] = uint64_t(1) << 40;
      std::ofstream(part) << huge.dump();
      const ToolRun refused = run_tool("hv-preprocess", "--finalize -q -o " + store.string());
      CHECK(refused.code == 4);
      CHECK_THAT(refused.output, Catch::Contains("not a shard's part record"));
      std::ofstream(part) << saved.dump();
    }

    // A whole-store writer is refused while a shard is at work (its lock is held).
    {
      const WriterLock shard_lock = lock_store(store.string(), "shard-2-of-4", "tests");
      const ToolRun whole = run_tool("hv-preprocess", series + " -q --resume -o " + store.string());
      CHECK(whole.code == 2);
      CHECK_THAT(whole.output, Catch::Contains("role shard-2-of-4"));
    }

    std::vector<std::string> rerun = args[0];
    rerun.push_back("--resume");
    const ToolRun again =
        wait_tool(spawn_tool("hv-preprocess", rerun, (dir / "rerun.log").string()));
    INFO(again.output);
    REQUIRE(again.code == 0);
    CHECK(store_files(store) == expected);
    // Finalizing a finished store again changes nothing.
    CHECK(run_tool("hv-preprocess", "--finalize -q -o " + store.string()).code == 0);
    CHECK(store_files(store) == expected);
  }

  SECTION("a killed shard's steps finished by one whole-store --resume, its lock removed") {
    const fs::path store = dir / "whole.hvs";
    for (int i = 0; i < kShards; ++i) {
      const std::vector<std::string> env{i == 1 ? "HV_TEST_KILL_AFTER_CHUNKS=1" : "HV_UNUSED=1"};
      const ToolRun r = wait_tool(spawn_tool("hv-preprocess",
                                             {series, "-q", "--progress", "never", "-o",
                                              store.string(), "--shard", std::to_string(i) + "/4"},
                                             (dir / "whole.log").string(), env));
      CHECK(r.code == (i == 1 ? 128 + 9 : 0));
    }
    CHECK(fs::exists(store / ".hv-lock.shard-1-of-4"));  // the killed shard's
    const ToolRun whole = run_tool("hv-preprocess", series + " -q --resume -o " + store.string());
    INFO(whole.output);
    REQUIRE(whole.code == 0);
    CHECK(store_files(store) == expected);  // no part, no lock left
  }

  SECTION("a shard rerun with --resume after the store is finished keeps it as it is") {
    const fs::path store = dir / "again.hvs";
    for (int i = kShards - 1; i >= 0; --i) {  // one after the other, the last one first
      const ToolRun r =
          run_tool("hv-preprocess", series + " -q --progress never -o " + store.string() +
                                        " --shard " + std::to_string(i) + "/4");
      INFO(r.output);
      REQUIRE(r.code == 0);
      CHECK(fs::exists(store / "manifest.json") == (i == 0));
    }
    CHECK(store_files(store) == expected);
    const ToolRun fresh =
        run_tool("hv-preprocess", series + " -q -o " + store.string() + " --shard 2/4");
    CHECK(fresh.code == 2);  // a store is there: --resume or --force
    const ToolRun resumed =
        run_tool("hv-preprocess", series + " -q -o " + store.string() + " --shard 2/4 --force");
    INFO(resumed.output);
    CHECK(resumed.code == 0);
    CHECK(store_files(store) == expected);
  }
}

TEST_CASE(
    "sharded rendering: Slurm array tasks and mpirun ranks render disjoint blocks whose "
    "union is one run's frames, bit for bit",
    "[shards][render]") {
  const std::string series = test::tiny_series(3);
  const fs::path dir = test::fresh_dir("shards_render");
  const fs::path store = dir / "run.hvs";
  REQUIRE(run_tool("hv-preprocess", series + " -q -o " + store.string()).code == 0);
  // 7 frames orbiting the data (blocks of 2, 2, 2 and 1), over 3 steps that wrap.
  const fs::path scene = dir / "orbit.toml";
  std::ofstream(scene) << "[image]\nsize = [40, 30]\n[camera.orbit]\naxis = [0, 0, 1]\n"
                          "period = 1.0\n[animation]\nframe_rate = 7\nframes = 7\n";
  auto args_for = [&](const fs::path& frames, const std::string& stats) {
    return std::vector<std::string>{store.string(),
                                    "--scene",
                                    scene.string(),
                                    "-o",
                                    (frames / "f.%02d.png").string(),
                                    "--stats",
                                    stats,
                                    "--progress",
                                    "never",
                                    "-j",
                                    "1"};
  };
  const fs::path single = dir / "single";
  const ToolRun one =
      wait_tool(spawn_tool("hv-render", args_for(single, (dir / "single.json").string()),
                           (dir / "single.log").string()));
  INFO(one.output);
  REQUIRE(one.code == 0);
  const auto expected = frames_of(single);
  REQUIRE(expected.size() == 7);

  SECTION("emulated Slurm array tasks, stats merged, one shard's loss found and mended") {
    const fs::path frames = dir / "array";
    const std::string stats = (dir / "array.json").string();
    std::vector<std::vector<std::string>> args, env;
    for (int i = 0; i < kShards; ++i) {
      args.push_back(args_for(frames, stats));
      env.push_back(slurm_array_task(i));
    }
    std::set<std::string> seen;
    const std::vector<ToolRun> runs = run_shards("hv-render", args, env, dir);
    for (int i = 0; i < kShards; ++i) {
      INFO(runs[size_t(i)].output);
      CHECK(runs[size_t(i)].code == 0);
      CHECK_THAT(runs[size_t(i)].output,
                 Catch::Contains("shard " + std::to_string(i) + "/4 (from SLURM_ARRAY_TASK_ID"));
      // Each shard's stats list its own block; together every frame once.
      std::ifstream in(dir / ("array.shard_000" + std::to_string(i) + "_of_0004.json"));
      const nlohmann::json j = nlohmann::json::parse(in);
      for (const auto& f : j["frames"]) {
        CHECK(f["status"] == "rendered");
        CHECK(seen.insert(f["files"][0].get<std::string>()).second);
      }
    }
    CHECK(seen.size() == 7);
    CHECK(frames_of(frames) == expected);

    const ToolRun merged = run_tool("hv-render", "--merge-stats " + stats);
    INFO(merged.output);
    REQUIRE(merged.code == 0);
    std::ifstream in(stats);
    const nlohmann::json j = nlohmann::json::parse(in);
    REQUIRE(j["frames"].size() == 7);
    for (int f = 0; f < 7; ++f) CHECK(j["frames"][size_t(f)]["frame"] == f);
    CHECK(j["totals"]["rendered"] == 7);
    CHECK(j["shards"].size() == 4);

    // Shard 2's frame is lost (a node died after the fact): the merge says so, the shard
    // rerun alone renders just that frame again.
    fs::remove(frames / "f.04.png");
    const ToolRun broken = run_tool("hv-render", "--merge-stats " + stats);
    CHECK(broken.code == 2);
    CHECK_THAT(broken.output, Catch::Contains("f.04.png"));
    std::vector<std::string> rerun = args_for(frames, stats);
    rerun.insert(rerun.end(), {"--shard", "2/4"});
    const ToolRun again = wait_tool(spawn_tool("hv-render", rerun, (dir / "rerun.log").string()));
    INFO(again.output);
    REQUIRE(again.code == 0);
    CHECK(run_tool("hv-render", "--merge-stats " + stats).code == 0);
    CHECK(frames_of(frames) == expected);
  }

  SECTION("mpirun -np 4") {
    if (!has_mpirun()) FAIL("mpirun is not installed (scripts/deps installs openmpi-bin)");
    const fs::path frames = dir / "mpi";
    std::string command =
        "mpirun --oversubscribe --allow-run-as-root -np 4 " + test::tool_path("hv-render");
    for (const std::string& a : args_for(frames, (dir / "mpi.json").string()))
      command += " '" + a + "'";
    // Open MPI's own launcher, without whatever scheduler variables the test runs under.
    const ToolRun run =
        test::run_command("env -u SLURM_ARRAY_TASK_ID -u SLURM_PROCID -u SLURM_JOB_ID " + command);
    INFO(run.output);
    REQUIRE(run.code == 0);
    for (int i = 0; i < kShards; ++i)
      CHECK_THAT(run.output,
                 Catch::Contains("shard " + std::to_string(i) + "/4 (from OMPI_COMM_WORLD_RANK="));
    CHECK(frames_of(frames) == expected);
    CHECK(run_tool("hv-render", "--merge-stats " + (dir / "mpi.json").string()).code == 0);
  }
}
