// hv-render --movie out.mp4: the movie made from the PNG frames by ffmpeg, found on PATH, with
// the demo's codec options (H.264 in yuv420p, sides padded to even sizes, which that needs) at
// the scene's frame rate. The movie is written to a temporary name beside it and renamed, as
// the frames are.
#pragma once

#include <cstdint>
#include <string>

namespace hv {

// The executable `name` on PATH (or `name` itself when it holds a '/' and is executable);
// empty when there is none.
std::string find_program(const std::string& name);

struct MovieJob {
  std::string ffmpeg;         // the executable (find_program("ffmpeg"))
  std::string frame_pattern;  // the PNG frames, printf-style as hv-render's -o (%04d, %d)
  int64_t frame_count = 0;    // frames 0 .. frame_count-1
  double frame_rate = 24.0;
  std::string output;  // .mp4, .mov, .mkv, ...: ffmpeg picks the container by the extension
};

// Checks that ffmpeg can read the pattern (it zero-pads every %Nd, so "%3d" is refused) and
// that the output's folder is writable; Error(usage) naming --movie otherwise.
void check_movie_job(const MovieJob& job);

// Runs ffmpeg; Error(runtime) with the end of its messages when it fails.
void make_movie(const MovieJob& job);

}  // namespace hv
