// What the end-to-end tests of the tools share: running one of the built hv tools through the
// shell and capturing its exit code and output, and a fresh scratch directory under the build
// tree. The tools are found in $HV_BIN_DIR (ctest sets it) or else the build's bin/.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <catch2/catch.hpp>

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

// Runs `env tool args` through the shell (env: VAR=value assignments, may be empty) and
// returns its exit code and everything it printed.
inline ToolRun run_tool(const std::string& tool, const std::string& args,
                        const std::string& env = {}) {
  const std::string command =
      (env.empty() ? "" : env + " ") + tool_path(tool) + " " + args + " 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string output;
  char buffer[4096];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) output.append(buffer, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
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
