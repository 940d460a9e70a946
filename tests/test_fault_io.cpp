// The tools meet real I/O failures, injected by tests/fault/fault_inject.c under the tools'
// own code: a full disk and a quota while preprocessing (fresh and --resume), a read-only
// store, EIO while rendering, a full disk while writing frames. Each time: a message naming
// the file and the errno, a non-zero exit, no temporary or lock left, and what was there
// before unchanged.
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "fault_fixture.h"

namespace fs = std::filesystem;
using namespace hv;
using hv::test::files_of;
using hv::test::leftovers_in;
using hv::test::run_tool;
using hv::test::store_problems;
using hv::test::ToolRun;
using hv::test::with_faults;

namespace {

const char* kOptions = " -q --progress never -j 2";

ToolRun preprocess(const std::string& series, const fs::path& store, const std::string& flags,
                   const std::string& env = {}) {
  return run_tool("hv-preprocess", series + " -o " + store.string() + kOptions + flags, env);
}

// A complete store of `series` at `store`, the same bytes as `whole`.
void copy_store(const fs::path& whole, const fs::path& store) {
  fs::remove_all(store);
  fs::copy(whole, store);
}

}  // namespace

TEST_CASE("a full disk while preprocessing names the file and leaves a resumable store",
          "[fault][io]") {
  const std::string series = test::tiny_series(3);
  const fs::path dir = test::fresh_dir("fault_full_fresh");
  REQUIRE(preprocess(series, dir / "whole.hvs", "").code == 0);

  // Room for the lock and part of the store, then ENOSPC.
  const fs::path part = dir / "part.hvs";
  const ToolRun full =
      preprocess(series, part, "", with_faults("HV_FAULT_WRITE=ENOSPC:3000000:part.hvs/"));
  INFO(full.output);
  CHECK(full.code == 1);
  CHECK_THAT(full.output,
             Catch::Contains("No space left on device") && Catch::Contains("part.hvs/"));
  if (fs::exists(part)) {
    CHECK(!fs::exists(part / "manifest.json"));
    CHECK(leftovers_in(part).empty());
  }
  const ToolRun resumed = preprocess(series, part, " --resume");
  INFO(resumed.output);
  REQUIRE(resumed.code == 0);
  CHECK(files_of(part) == files_of(dir / "whole.hvs"));
}

TEST_CASE("resume (--resume) on a full disk or over quota leaves the previous store as it was",
          "[fault][io]") {
  const std::string series = test::tiny_series(3);
  const fs::path dir = test::fresh_dir("fault_full_resume");
  const fs::path whole = dir / "whole.hvs";
  REQUIRE(preprocess(series, whole, "").code == 0);
  const fs::path store = dir / "store.hvs";
  copy_store(whole, store);
  fs::remove(store / "step_000002.chunk");  // one chunk to redo: the run has to write
  const auto before = files_of(store);

  // ENOSPC once the lock is taken (a few hundred bytes), EDQUOT where NFS and quotas report it.
  for (const std::string& fault : {std::string("HV_FAULT_WRITE=ENOSPC:1000:store.hvs/"),
                                   std::string("HV_FAULT_FSYNC=EDQUOT:step_000002"),
                                   std::string("HV_FAULT_WRITE=EDQUOT:1000:store.hvs/")}) {
    INFO(fault);
    const ToolRun run = preprocess(series, store, " --resume", with_faults(fault));
    INFO(run.output);
    CHECK(run.code == 1);
    CHECK_THAT(run.output, Catch::Contains("step_000002.chunk"));
    CHECK_THAT(run.output,
               Catch::Contains(fault.find("ENOSPC") != std::string::npos ? "No space left on device"
                                                                         : "Disk quota exceeded"));
    CHECK(files_of(store) == before);  // manifest and every chunk as they were, nothing added
  }
  // A disk with no room at all: not even the lock can be made; still nothing changes.
  const ToolRun none =
      preprocess(series, store, " --resume", with_faults("HV_FAULT_WRITE=ENOSPC:0:store.hvs/"));
  CHECK(none.code == 1);
  CHECK_THAT(none.output,
             Catch::Contains(".hv-lock.store") && Catch::Contains("No space left on device"));
  CHECK(files_of(store) == before);

  const ToolRun resumed = preprocess(series, store, " --resume");
  INFO(resumed.output);
  REQUIRE(resumed.code == 0);
  CHECK(files_of(store) == files_of(whole));
  CHECK(store_problems(store.string()).empty());
}

TEST_CASE("a read-only store is read but never changed", "[fault][io]") {
  const std::string series = test::tiny_series(2);
  const fs::path dir = test::fresh_dir("fault_readonly");
  const fs::path store = dir / "ro.hvs";
  REQUIRE(preprocess(series, store, "").code == 0);
  const auto before = files_of(store);
  const std::string readonly = with_faults("HV_FAULT_READONLY=" + store.string());

  for (const std::string& flags :
       {std::string(""), std::string(" --resume"), std::string(" --force")}) {
    INFO(flags);
    const ToolRun run = preprocess(series, store, flags, readonly);
    INFO(run.output);
    CHECK(run.code == 1);
    CHECK_THAT(run.output,
               Catch::Contains("Read-only file system") && Catch::Contains(".hv-lock.store"));
    CHECK(files_of(store) == before);
  }
  const ToolRun verify = run_tool("hv-inspect", store.string() + " --verify", readonly);
  INFO(verify.output);
  CHECK(verify.code == 0);
  const ToolRun render = run_tool("hv-render",
                                  store.string() + " --size 16x12 --progress never -o " +
                                      (dir / "frames" / "f.%02d.png").string(),
                                  readonly);
  INFO(render.output);
  CHECK(render.code == 0);
  CHECK(fs::exists(dir / "frames" / "f.01.png"));
  CHECK(files_of(store) == before);
}

TEST_CASE("EIO while rendering fails the frames of that step alone", "[fault][io]") {
  const std::string series = test::tiny_series(3);
  const fs::path dir = test::fresh_dir("fault_eio");
  const fs::path store = dir / "run.hvs";
  REQUIRE(preprocess(series, store, "").code == 0);
  const fs::path frames = dir / "frames";
  const std::string eio = with_faults("HV_FAULT_READ=EIO:step_000001.chunk");
  const ToolRun render =
      run_tool("hv-render",
               store.string() + " --size 16x12 --progress never --stats " +
                   (dir / "stats.json").string() + " -o " + (frames / "f.%02d.png").string(),
               eio);
  INFO(render.output);
  CHECK(render.code == 5);
  CHECK_THAT(render.output,
             Catch::Contains("step_000001.chunk") && Catch::Contains("Input/output error"));
  CHECK(fs::exists(frames / "f.00.png"));
  CHECK(!fs::exists(frames / "f.01.png"));
  CHECK(fs::exists(frames / "f.02.png"));
  CHECK(leftovers_in(frames).empty());
  std::ifstream in(dir / "stats.json");
  const nlohmann::json stats = nlohmann::json::parse(in);
  CHECK(stats["totals"]["failed"] == 1);
  CHECK(stats["failed"] == nlohmann::json::array({1}));

  // Verification names the file and the errno too.
  const ToolRun verify = run_tool("hv-inspect", store.string() + " --verify", eio);
  CHECK(verify.code != 0);
  CHECK_THAT(verify.output,
             Catch::Contains("step_000001.chunk") && Catch::Contains("Input/output error"));
}

TEST_CASE("a full disk while writing frames keeps the frames there and leaves no temporary",
          "[fault][io]") {
  const std::string series = test::tiny_series(2);
  const fs::path dir = test::fresh_dir("fault_full_frames");
  const fs::path store = dir / "run.hvs";
  REQUIRE(preprocess(series, store, "").code == 0);
  const fs::path frames = dir / "frames";
  const std::string args =
      store.string() + " --size 16x12 --progress never -o " + (frames / "f.%02d.png").string();
  REQUIRE(run_tool("hv-render", args + " --frames 0").code == 0);
  const auto before = files_of(frames);
  REQUIRE(before.size() == 1);
  // Image libraries write through stdio or streams; whichever call meets the full disk first.
  const ToolRun full =
      run_tool("hv-render", args + " --force",
               with_faults("HV_FAULT_WRITE=ENOSPC:0:frames/ HV_FAULT_FSYNC=ENOSPC:frames/"));
  INFO(full.output);
  CHECK(full.code == 1);  // no frame could be written: the failure's own code
  CHECK_THAT(full.output, Catch::Contains("No space left on device") && Catch::Contains("f.0"));
  CHECK(files_of(frames) == before);
}
