// hv-render --movie: ffmpeg found on PATH (a clear error without it), run with the demo's codec
// options at the scene's frame rate, the movie written atomically; a real movie where ffmpeg is
// installed.
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "render/movie.h"
#include "skip.h"
#include "store_fixture.h"
#include "tool_run.h"

using namespace hv;
namespace fs = std::filesystem;
using Catch::Contains;
using hv::test::fresh_dir;
using hv::test::run_tool;
using hv::test::ToolRun;

namespace {

// A stand-in ffmpeg that records its arguments and writes its last one (the output).
fs::path fake_ffmpeg(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path path = dir / "ffmpeg";
  std::ofstream(path) << "#!/bin/sh\necho \"$@\" > \"" << (dir / "args.txt").string()
                      << "\"\nfor last; do :; done\necho movie > \"$last\"\n";
  fs::permissions(path, fs::perms::owner_all);
  return path;
}

}  // namespace

TEST_CASE("programs are found on PATH", "[movie]") {
  CHECK_FALSE(find_program("sh").empty());
  CHECK(find_program("hv-no-such-program").empty());
  CHECK(find_program("/bin/sh") == "/bin/sh");
}

TEST_CASE("hv-render --movie without ffmpeg is a clear error before any frame", "[movie][apps]") {
  const fs::path dir = fresh_dir("movie_absent");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 2, Codec::none);
  // A PATH without ffmpeg (the tool is run by its full path).
  const ToolRun run =
      run_tool("hv-render",
               store + " --size 8x6 --progress never -o " + (dir / "f.%04d.png").string() +
                   " --movie " + (dir / "m.mp4").string(),
               "PATH=/nonexistent");
  CHECK(run.code == 1);
  CHECK_THAT(run.output,
             Contains("--movie " + (dir / "m.mp4").string() + ": ffmpeg is not on PATH"));
  CHECK_FALSE(fs::exists(dir / "f.0000.png"));
  // A pattern ffmpeg cannot read is refused as well.
  MovieJob job{"/bin/true", (dir / "f.%3d.png").string(), 2, 12.0, (dir / "m.mp4").string()};
  CHECK_THROWS_WITH(check_movie_job(job), Contains("%0Nd"));
}

TEST_CASE("hv-render --movie runs ffmpeg on the PNG frames at the scene's frame rate",
          "[movie][apps]") {
  const fs::path dir = fresh_dir("movie_fake");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::none);
  const fs::path bin = dir / "bin";
  fake_ffmpeg(bin);
  const std::string args = store + " --size 8x6 --set animation.frame_rate=12 --progress never " +
                           "-o " + (dir / "frames" / "f.%04d.exr").string() + " --movie " +
                           (dir / "m.mp4").string();
  ToolRun run = run_tool("hv-render", args, "PATH=" + bin.string() + ":/usr/bin:/bin");
  INFO(run.output);
  REQUIRE(run.code == 0);
  CHECK(fs::exists(dir / "frames" / "f.0002.png"));  // --movie writes the PNGs it needs
  std::ifstream in(bin / "args.txt");
  std::string recorded((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK_THAT(recorded, Contains("-framerate 12 -start_number 0 -i " +
                                (dir / "frames" / "f.%04d.png").string() + " -frames:v 3"));
  CHECK_THAT(recorded, Contains("-pix_fmt yuv420p -vf pad=ceil(iw/2)*2:ceil(ih/2)*2"));
  CHECK(fs::exists(dir / "m.mp4"));
  for (const auto& e : fs::directory_iterator(dir))  // the temporary name is gone
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
  // With frames missing (a piece of the movie), no movie: a warning says what is missing.
  fs::remove(dir / "m.mp4");
  run = run_tool("hv-render", args + " --frames 0-1 --set animation.frames=5",
                 "PATH=" + bin.string() + ":/usr/bin:/bin");
  CHECK(run.code == 0);
  CHECK_THAT(run.output, Contains("not made: 2 of the movie's 5 frames are not there yet"));
  CHECK_FALSE(fs::exists(dir / "m.mp4"));
}

TEST_CASE("a real movie from hv-render's frames", "[movie][apps]") {
  if (find_program("ffmpeg").empty()) return hv::test::skip("ffmpeg is not installed");
  const fs::path dir = fresh_dir("movie_real");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::none);
  const ToolRun run = run_tool("hv-render", store + " --size 33x17 --progress never -o " +
                                                (dir / "f.%04d.png").string() + " --movie " +
                                                (dir / "m.mp4").string());
  INFO(run.output);
  REQUIRE(run.code == 0);
  REQUIRE(fs::exists(dir / "m.mp4"));
  CHECK(fs::file_size(dir / "m.mp4") > 200);
  const std::string probe_command =
      "ffprobe -v error -count_frames -select_streams v:0 "
      "-show_entries stream=width,nb_read_frames -of "
      "default=noprint_wrappers=1 " +
      (dir / "m.mp4").string();
  std::FILE* pipe = popen(probe_command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string probe;
  char buffer[256];
  while (std::fgets(buffer, sizeof buffer, pipe)) probe += buffer;
  pclose(pipe);
  CHECK_THAT(probe, Contains("width=34"));  // padded to an even width
  CHECK_THAT(probe, Contains("nb_read_frames=3"));
}
