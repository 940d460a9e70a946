#include "render/movie.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <fmt/format.h>

#include "core/error.h"

extern char** environ;

namespace hv {
namespace {

namespace fs = std::filesystem;

bool executable(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

// The conversion of hv's frame pattern ("%04d"): its width and whether it pads with zeros.
struct PatternNumber {
  bool found = false;
  bool zero_pad = false;
  int width = 0;
};

PatternNumber pattern_number(const std::string& pattern) {
  PatternNumber n;
  for (size_t i = 0; i + 1 < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (pattern[i + 1] == '%') {
      ++i;
      continue;
    }
    size_t j = i + 1;
    n.zero_pad = pattern[j] == '0';
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j])))
      n.width = n.width * 10 + (pattern[j++] - '0');
    n.found = j < pattern.size() && pattern[j] == 'd';
    return n;
  }
  return n;
}

std::string temporary_name(const fs::path& output) {
  // The extension stays last: ffmpeg chooses the container by it.
  return (output.parent_path() / fmt::format(".{}.tmp-{}{}", output.stem().string(), ::getpid(),
                                             output.extension().string()))
      .string();
}

}  // namespace

std::string find_program(const std::string& name) {
  if (name.find('/') != std::string::npos) return executable(name) ? name : std::string();
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / name;
    if (executable(candidate)) return candidate.string();
  }
  return {};
}

void check_movie_job(const MovieJob& job) {
  const PatternNumber n = pattern_number(job.frame_pattern);
  if (!n.found || (n.width > 1 && !n.zero_pad))
    fail(ExitCode::usage,
         "--movie: ffmpeg reads frames numbered with %d or %0Nd (e.g. f.%04d.png), not \"{}\"",
         job.frame_pattern);
  if (fs::path(job.output).extension().empty())
    fail(ExitCode::usage, "--movie {}: needs an extension that names the container (.mp4, .mov)",
         job.output);
  const fs::path dir = fs::path(job.output).parent_path();
  std::error_code ec;
  if (!dir.empty() && !fs::is_directory(dir, ec))
    fail(ExitCode::usage, "--movie {}: the folder {} does not exist", job.output, dir.string());
  if (::access(dir.empty() ? "." : dir.c_str(), W_OK) != 0)
    fail(ExitCode::usage, "--movie {}: the folder {} is not writable", job.output,
         dir.empty() ? "." : dir.string());
}

void make_movie(const MovieJob& job) {
  check_movie_job(job);
  const std::string temp = temporary_name(job.output);
  const std::string log = temp + ".log";
  std::vector<std::string> args{job.ffmpeg,
                                "-hide_banner",
                                "-loglevel",
                                "error",
                                "-y",
                                "-framerate",
                                fmt::format("{}", job.frame_rate),
                                "-start_number",
                                "0",
                                "-i",
                                job.frame_pattern,
                                "-frames:v",
                                std::to_string(job.frame_count),
                                "-pix_fmt",
                                "yuv420p",
                                "-vf",
                                "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                                temp};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    std::filesystem::remove(log);
    fail(ExitCode::runtime, "--movie: cannot run {}: {}", job.ffmpeg, std::strerror(spawned));
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  std::ifstream in(log);
  std::string messages((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::error_code ec;
  fs::remove(log, ec);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !fs::exists(temp, ec)) {
    fs::remove(temp, ec);
    if (messages.size() > 2000) messages = "..." + messages.substr(messages.size() - 2000);
    fail(ExitCode::runtime, "--movie {}: ffmpeg failed ({}){}{}", job.output,
         WIFEXITED(status) ? fmt::format("exit {}", WEXITSTATUS(status)) : "killed",
         messages.empty() ? "" : ": ", messages);
  }
  fs::rename(temp, job.output, ec);
  if (ec) {
    fs::remove(temp);
    fail(ExitCode::runtime, "--movie {}: cannot rename into place: {}", job.output, ec.message());
  }
}

}  // namespace hv
