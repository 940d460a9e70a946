// What the fault tests share (tests/test_fault_*.cpp, test_two_writers.cpp): hv-synth's tiny
// turbine as the input, made once per test run; the files of a directory and their bytes, to
// prove that a failed run changed nothing; and the LD_PRELOAD fault library
// (tests/fault/fault_inject.c).
#pragma once

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <unistd.h>

#include <catch2/catch.hpp>

#include "core/atomic_file.h"
#include "core/writer_lock.h"
#include "store/store_reader.h"
#include "tool_run.h"

namespace hv::test {

// DIR/series.pvd of hv-synth's tiny turbine with `steps` steps, made on first use in this
// process (ctest runs test cases as parallel processes: each makes its own).
inline std::string tiny_series(int steps) {
  const std::filesystem::path dir =
      std::filesystem::path(HV_TEST_BINARY_DIR) / "test_out" /
      ("fault_series_" + std::to_string(steps) + "_" + std::to_string(::getpid()));
  struct Made {  // removed again when the process ends
    std::map<int, std::filesystem::path> dirs;
    ~Made() {
      std::error_code ec;
      for (const auto& [n, d] : dirs) std::filesystem::remove_all(d, ec);
    }
  };
  static Made made;
  if (!made.dirs.count(steps)) {
    std::filesystem::remove_all(dir);
    const ToolRun synth =
        run_tool("hv-synth", "--case turbine --size tiny --steps " + std::to_string(steps) +
                                 " -q -o " + dir.string());
    INFO(synth.output);
    REQUIRE(synth.code == 0);
    made.dirs[steps] = dir;
  }
  return (dir / "series.pvd").string();
}

// Every file directly in `dir` (hidden ones too) and its bytes.
inline std::map<std::string, std::string> files_of(const std::filesystem::path& dir) {
  std::map<std::string, std::string> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    files[entry.path().filename().string()] =
        std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return files;
}

// The names in `dir` that are temporaries (core/atomic_file.h) or locks (core/writer_lock.h).
inline std::vector<std::string> leftovers_in(const std::filesystem::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (parse_temporary_name(name) || is_lock_file_name(name)) found.push_back(name);
  }
  std::sort(found.begin(), found.end());
  return found;
}

// The problems StoreReader::verify finds (hv-inspect --verify runs the same); a store that
// cannot be opened is one problem.
inline std::vector<std::string> store_problems(const std::string& store) {
  std::vector<std::string> problems;
  try {
    for (const StoreProblem& p : StoreReader::open(store).verify())
      problems.push_back(p.file + ": " + p.message);
  } catch (const Error& e) {
    problems.push_back(e.what());
  }
  return problems;
}

// LD_PRELOAD=<the fault library> plus the given fault settings, for run_tool's `env`.
inline std::string with_faults(const std::string& settings) {
  return std::string("LD_PRELOAD=") + HV_FAULT_INJECT_LIB + " " + settings;
}

}  // namespace hv::test
