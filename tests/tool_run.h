// What the end-to-end tests of the tools share: running one of the built hv tools through the
// shell and capturing its exit code and output, and a fresh scratch directory under the build
// tree. The tools are found in $HV_BIN_DIR (ctest sets it) or else the build's bin/.
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

extern char** environ;

namespace hv::test {

struct ToolRun {
  int code;            // the exit status; a shell reports death by signal S as 128 + S
  std::string output;  // stdout and stderr together
};

// Where a built tool is: $HV_BIN_DIR/<tool>, else <build>/bin/<tool>.
inline std::string tool_path(const std::string& tool) {
  const char* bin = std::getenv("HV_BIN_DIR");
  const std::string dir = bin != nullptr ? bin : std::string(HV_TEST_BINARY_DIR) + "/bin";
  return dir + "/" + tool;
}

// Runs a shell command and returns its exit code and everything it printed (stdout and
// stderr).
inline ToolRun run_command(const std::string& command) {
  std::FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string output;
  char buffer[4096];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) output.append(buffer, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

// Runs `env tool args` through the shell (env: VAR=value assignments, may be empty) and
// returns its exit code and everything it printed.
inline ToolRun run_tool(const std::string& tool, const std::string& args,
                        const std::string& env = {}) {
  return run_command((env.empty() ? "" : env + " ") + tool_path(tool) + " " + args);
}

// A tool started in the background (its output into `log`), for tests that kill it or run two
// at once.
struct Spawned {
  pid_t pid = -1;
  std::string log;
};

// Starts `tool args` with `env` (VAR=value entries) added to this process's environment.
inline Spawned spawn_tool(const std::string& tool, const std::vector<std::string>& args,
                          const std::string& log, const std::vector<std::string>& env = {}) {
  std::vector<std::string> argv_text{tool_path(tool)};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_text(env);
  for (char** e = environ; *e != nullptr; ++e) env_text.emplace_back(*e);
  std::vector<char*> envp;
  for (std::string& e : env_text) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  Spawned spawned;
  spawned.log = log;
  const int started =
      posix_spawn(&spawned.pid, argv[0], &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(started == 0);
  return spawned;
}

// Waits for a spawned tool: its exit status, or 128 + S when signal S ended it (as a shell
// reports it), and its output.
inline ToolRun wait_tool(const Spawned& spawned) {
  int status = 0;
  REQUIRE(waitpid(spawned.pid, &status, 0) == spawned.pid);
  std::ifstream in(spawned.log, std::ios::binary);
  std::string output((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const int code =
      WIFEXITED(status) ? WEXITSTATUS(status) : (WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1);
  return {code, output};
}

// An empty directory <build>/test_out/<name>, whatever an earlier run left there. Kept after
// the test, so that a failure's files can be looked at.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(HV_TEST_BINARY_DIR) / "test_out" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace hv::test
