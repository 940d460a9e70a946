// hv-render over the cache, end to end on a tiny store: --host-cache and its errors, the cache
// columns of --stats, and a real SIGINT to a running hv-render followed by a rerun.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "image/image_output.h"
#include "store/store_reader.h"
#include "store_fixture.h"
#include "tool_run.h"

extern char** environ;

using namespace hv;
namespace fs = std::filesystem;

namespace {

using hv::test::fresh_dir;
using hv::test::ToolRun;

std::string tool_path() {
  return hv::test::tool_path("hv-render");
}

ToolRun run_render(const std::string& args) {
  return hv::test::run_tool("hv-render", args);
}

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

std::vector<std::string> file_names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

TEST_CASE("hv-render streams through the cache and reports it per frame", "[stream][stream_app]") {
  const fs::path dir = fresh_dir("stream_app");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::zstd);
  {
    std::ofstream scene(dir / "shot.toml");
    scene << "[image]\nsize = [16, 12]\n[animation]\nframes = 4\n";  // steps 0, 1, 2, 0
  }
  const std::string common = store + " --scene " + (dir / "shot.toml").string() +
                             " --progress never -o " + (dir / "f.%02d.png").string();
  const ToolRun run =
      run_render(common + " --host-cache 64MiB --stats " + (dir / "stats.json").string());
  INFO(run.output);
  REQUIRE(run.code == 0);
  const nlohmann::json stats = read_json(dir / "stats.json");
  REQUIRE(stats["frames"].size() == 4);
  for (const auto& frame : stats["frames"]) {
    CHECK(frame.contains("source"));
    CHECK(frame.contains("wait_ms"));
    CHECK(frame.contains("read_ms"));
    CHECK(frame.contains("upload_ms"));
  }
  CHECK(stats["frames"][0]["bytes_read"].get<uint64_t>() > 0);
  // The automatic colour range is the field's over every step of the store, not step 0's.
  CHECK_THAT(run.output, Catch::Contains("over every step of the store"));
  const auto range = StoreReader::open(store).value_quantiles(0, 0.005, 0.995);
  REQUIRE(range);
  CHECK(stats["range"][0].get<float>() == range->first);
  CHECK(stats["range"][1].get<float>() == range->second);
  CHECK(stats["frames"][3]["source"] == "L2");  // step 0 kept for its second use
  const double hidden = stats["totals"]["load_hidden_share"];
  CHECK(hidden >= 0.0);
  CHECK(hidden <= 1.0);

  // A host cache smaller than a step: every frame fails with both sizes named (exit 2).
  const ToolRun small = run_render(common + " --force --host-cache 1KiB");
  CHECK(small.code == 2);
  CHECK_THAT(small.output, Catch::Contains("--host-cache"));
  CHECK_THAT(small.output, Catch::Contains("1.00 KiB"));
  const ToolRun bad = run_render(common + " --force --host-cache lots");
  CHECK(bad.code == 2);
  CHECK_THAT(bad.output, Catch::Contains("lots"));
}

TEST_CASE("SIGINT stops hv-render between frames and a rerun finishes the run",
          "[stream][stream_app][interrupt]") {
  const fs::path dir = fresh_dir("stream_app_interrupt");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::zstd);
  const fs::path frames = dir / "frames";
  fs::create_directories(frames);
  auto scene_with = [&](int frame_count) {
    const fs::path path = dir / fmt::format("shot{}.toml", frame_count);
    std::ofstream scene(path);
    scene << "[image]\nsize = [48, 32]\n[animation]\nframes = " << frame_count << "\n";
    return path.string();
  };
  // Far more frames than can be rendered before the signal arrives.
  const std::string long_scene = scene_with(2000);
  const std::string pattern = (frames / "f.%04d.png").string();
  const std::string log = (dir / "interrupted.log").string();
  std::vector<std::string> args{tool_path(),  store,   "--scene",    long_scene,
                                "-o",         pattern, "--stats",    (dir / "stats.json").string(),
                                "--progress", "never", "--log-file", log};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  REQUIRE(posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) == 0);
  posix_spawn_file_actions_destroy(&actions);
  // Wait for the second frame, so that the run is well inside the loop.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(frames / "f.0001.png") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  REQUIRE(fs::exists(frames / "f.0001.png"));
  REQUIRE(kill(pid, SIGINT) == 0);
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 130);  // 128 + SIGINT, as a shell reports it

  // Only complete frames, numbered from 0 without a gap, and no temporary file.
  const std::vector<std::string> names = file_names(frames);
  REQUIRE(names.size() >= 2);
  CHECK(names.size() < 2000);
  for (size_t i = 0; i < names.size(); ++i) {
    CHECK(names[i] == fmt::format("f.{:04d}.png", i));
    const LoadedImage image = read_image((frames / names[i]).string());
    CHECK(image.width == 48);
    CHECK(image.height == 32);
  }
  const nlohmann::json stats = read_json(dir / "stats.json");
  CHECK(stats["interrupted_by_signal"] == SIGINT);
  CHECK(stats["totals"]["rendered"] == names.size());

  // The rerun (a shorter animation of the same frames) skips what is there.
  const int64_t total = static_cast<int64_t>(names.size()) + 3;
  const ToolRun rerun =
      run_render(store + " --scene " + scene_with(static_cast<int>(total)) + " -o " + pattern +
                 " --progress never --stats " + (dir / "rerun.json").string());
  INFO(rerun.output);
  CHECK(rerun.code == 0);
  const nlohmann::json again = read_json(dir / "rerun.json");
  CHECK(again["totals"]["skipped"] == names.size());
  CHECK(again["totals"]["rendered"] == 3);
  CHECK(file_names(frames).size() == static_cast<size_t>(total));
}
