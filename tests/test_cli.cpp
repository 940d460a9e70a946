// The message rules every tool shares (lib/core/cli, suggest, progress): "TOOL: error: ...",
// flags named, the nearest flag for a typo, -q quiet, the bar cleared before a log line, and
// the exit codes of a store path by what is there.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <catch2/catch.hpp>

#include "core/cli.h"
#include "core/error.h"
#include "core/parse.h"
#include "core/progress.h"
#include "core/suggest.h"
#include "store/store_reader.h"
#include "store_fixture.h"
#include "tool_run.h"

using namespace hv;
namespace fs = std::filesystem;
using Catch::Contains;
using Catch::StartsWith;
using hv::test::fresh_dir;
using hv::test::run_tool;
using hv::test::ToolRun;

TEST_CASE("did you mean: the nearest word within a few edits", "[cli]") {
  CHECK(edit_distance("--sene", "--scene") == 1);
  CHECK(edit_distance("--frmaes", "--frames") == 1);  // a swap of neighbours is one edit
  CHECK(edit_distance("abc", "") == 3);
  const std::vector<std::string> flags{"--scene", "--steps", "--size", "--set", "--stats"};
  CHECK(closest_match("--sene", flags) == std::optional<std::string>("--scene"));
  CHECK(closest_match("--stpes", flags) == std::optional<std::string>("--steps"));
  CHECK_FALSE(closest_match("--completely-else", flags));
  CHECK(did_you_mean("viridsi", {"Viridis", "Magma"}) == " (did you mean Viridis?)");
  CHECK(did_you_mean("zzz", {"Viridis"}).empty());
}

TEST_CASE("a parse error names the unknown flag and the nearest one", "[cli]") {
  CLI::App app{"test", "hv-test"};
  std::string scene;
  bool png = false;
  app.add_option("--scene", scene, "");
  app.add_flag("--png", png, "");
  const char* argv[] = {"hv-test", "--sene", "x.toml"};
  try {
    app.parse(3, const_cast<char**>(argv));
    FAIL("parsed");
  } catch (const CLI::ParseError& e) {
    CHECK(parse_error_message(app, e) == "unknown option --sene (did you mean --scene?)");
  }
  const char* argv2[] = {"hv-test", "--pgn=1"};
  try {
    app.parse(2, const_cast<char**>(argv2));
    FAIL("parsed");
  } catch (const CLI::ParseError& e) {
    CHECK(parse_error_message(app, e) == "unknown option --pgn (did you mean --png?)");
  }
}

TEST_CASE("every tool words a mistyped flag the same way", "[cli][apps]") {
  const std::pair<const char*, const char*> cases[] = {{"hv-render", "--sene"},
                                                       {"hv-inspect", "--jsn"},
                                                       {"hv-preprocess", "--fource"},
                                                       {"hv-synth", "--seeed"}};
  const char* nearest[] = {"--scene", "--json", "--force", "--seed"};
  for (size_t i = 0; i < 4; ++i) {
    INFO(cases[i].first);
    const ToolRun run = run_tool(cases[i].first, std::string(cases[i].second) + " x");
    CHECK(run.code == 2);
    CHECK_THAT(run.output, StartsWith(std::string(cases[i].first) + ": error: unknown option " +
                                      cases[i].second + " (did you mean " + nearest[i] + "?)"));
    CHECK_THAT(run.output, Contains("--help"));
  }
}

TEST_CASE("usage errors start with the tool's name and name the flag", "[cli][apps]") {
  const fs::path dir = fresh_dir("cli_flags");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 2, Codec::none);
  const std::string out = " -o " + (dir / "f.%04d.png").string() + " --progress never";
  ToolRun r = run_tool("hv-render", store + out + " --steps 5-2");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, StartsWith("hv-render: error: --steps 5-2: range '5-2' runs backwards"));
  r = run_tool("hv-render", store + out + " --frames 5-2");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, StartsWith("hv-render: error: --frames 5-2: the range runs backwards"));
  r = run_tool("hv-render", store + out + " --frames 0-263:2");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("the store steps a movie shows are --steps"));
  r = run_tool("hv-render", store + out + " --range 4,1");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, StartsWith("hv-render: error: --range 4,1: 4 is not below 1"));
  r = run_tool("hv-preprocess", "some.pvd -o x.hvs --steps 3-1");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, StartsWith("hv-preprocess: error: --steps 3-1:"));
  // An output folder that cannot be made: which folder, and why.
  r = run_tool("hv-render", store + " -o /proc/hv-nope/f.%04d.png --progress never");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("cannot create the output folder /proc/hv-nope: "));
  CHECK(r.output.find("filesystem error") == std::string::npos);
}

TEST_CASE("a store path's exit code says what is there", "[cli][apps]") {
  const fs::path dir = fresh_dir("cli_store_codes");
  const std::string out = " -o " + (dir / "f.%04d.png").string() + " --progress never";
  // Nothing there: a usage error (2), for both tools that read stores.
  for (const char* tool : {"hv-render", "hv-inspect"}) {
    INFO(tool);
    const ToolRun r = run_tool(
        tool, (dir / "nosuch.hvs").string() + (std::string(tool) == "hv-render" ? out : ""));
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Contains("nosuch.hvs: no such store"));
  }
  // A file, or a directory without any store file: not a store (3).
  std::ofstream(dir / "series.pvd") << "<VTKFile/>";
  ToolRun r = run_tool("hv-render", (dir / "series.pvd").string() + out);
  CHECK(r.code == 3);
  CHECK_THAT(r.output, Contains("series.pvd: not a store"));
  fs::create_directories(dir / "empty.hvs");
  r = run_tool("hv-inspect", (dir / "empty.hvs").string());
  CHECK(r.code == 3);
  CHECK_THAT(r.output, Contains("empty.hvs: not a store: the directory has no manifest.json"));
  // Chunks without a manifest: a store whose writing stopped (4).
  const std::string store = (dir / "cut.hvs").string();
  test::write_fixture_store(store, 1, Codec::none);
  fs::remove(fs::path(store) / "manifest.json");
  r = run_tool("hv-inspect", store);
  CHECK(r.code == 4);
  CHECK_THAT(r.output, Contains("an unfinished store"));
  CHECK_THAT(r.output, Contains("--resume"));
}

TEST_CASE("quiet (-q) prints warnings and errors only, and no progress line", "[cli][apps]") {
  const fs::path dir = fresh_dir("cli_quiet");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 2, Codec::none);
  const std::string args = store + " --size 8x6 -o " + (dir / "f.%04d.png").string();
  const ToolRun loud = run_tool("hv-render", args);
  REQUIRE(loud.code == 0);
  CHECK_THAT(loud.output, Contains("info: "));
  CHECK_THAT(loud.output, Contains("frames: 2/2"));
  const ToolRun quiet = run_tool("hv-render", args + " -q");  // every frame kept now
  CHECK(quiet.code == 0);
  CHECK(quiet.output.empty());
  const ToolRun asked = run_tool("hv-render", args + " -q --progress always");
  CHECK_THAT(asked.output, Contains("frames"));  // asked for explicitly
}

TEST_CASE("a log line clears the progress bar and the bar is drawn again after it",
          "[cli][progress]") {
  std::FILE* file = std::tmpfile();
  REQUIRE(file != nullptr);
  {
    Progress bar("frames", 4, ProgressMode::always, file);
    REQUIRE(bar.uses_bar());
    bar.advance();
    std::this_thread::sleep_for(std::chrono::milliseconds(120));
    bar.advance();  // drawn (at most every 0.1 s)
    write_above_progress([&] { std::fputs("info: a log line\n", file); });
  }
  write_above_progress([&] { std::fputs("after\n", file); });  // no bar: written as is
  std::rewind(file);
  std::string text;
  char buffer[512];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, file)) > 0) text.append(buffer, n);
  std::fclose(file);
  const size_t line = text.find("info: a log line\n");
  REQUIRE(line != std::string::npos);
  CHECK(text.compare(line - 4, 4, "\r\x1b[K") == 0);        // the bar cleared first
  CHECK(text.find("frames [", line) != std::string::npos);  // and drawn again
  CHECK(text.find("\r\x1b[Kafter") == std::string::npos);
  CHECK_THAT(text, Contains("after\n"));
}

TEST_CASE("index lists keep repeats when asked and name their flag", "[cli][parse]") {
  CHECK(parse_index_list("0,0,0", Repeats::keep) == std::vector<int64_t>{0, 0, 0});
  CHECK(parse_index_list("0,0,0") == std::vector<int64_t>{0});
  CHECK(parse_index_list("2-3,2", Repeats::keep) == std::vector<int64_t>{2, 3, 2});
  CHECK_THROWS_WITH(parse_index_list("5-2", Repeats::keep, "--steps"),
                    "--steps 5-2: range '5-2' runs backwards");
  CHECK_THROWS_WITH(parse_index_list("5-2"), "index list '5-2': range '5-2' runs backwards");
}
