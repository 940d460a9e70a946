// lib/core/atomic_file.h: files appear whole or not at all, temporaries name their writer.
#include <fcntl.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;

namespace {

std::string contents_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

size_t entries_in(const fs::path& dir) {
  size_t count = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++count;
  return count;
}

}  // namespace

TEST_CASE("temporary names are hidden, unique and name their writer", "[core][atomic]") {
  const std::string a = temporary_path_for("dir/f.0001.exr");
  const std::string b = temporary_path_for("dir/f.0001.exr");
  CHECK(a != b);
  CHECK(fs::path(a).parent_path() == "dir");
  const auto parsed = parse_temporary_name(fs::path(a).filename().string());
  REQUIRE(parsed);
  CHECK(parsed->final_name == "f.0001.exr");
  CHECK(parsed->pid == ::getpid());
  CHECK(parse_temporary_name(".manifest.json.tmp-12-0")->final_name == "manifest.json");
  for (const char* other : {"f.0001.exr", "manifest.json.tmp", ".f.tmp-", ".f.tmp-12", ".f.tmp-x-1",
                            ".f.tmp--1", "f.tmp-12-1", ".tmp-12-1"}) {
    INFO(other);
    CHECK(!parse_temporary_name(other));
  }
}

TEST_CASE("an atomic file replaces the old one only when committed", "[core][atomic]") {
  const fs::path dir = hv::test::fresh_dir("atomic_file");
  const std::string path = (dir / "data.txt").string();
  write_file_atomically(path, "first");
  CHECK(contents_of(path) == "first");
  {
    AtomicFile file(path);
    file.write("second, not committed");
    CHECK(fs::exists(file.temp_path()));
    CHECK(contents_of(path) == "first");  // the old file stays until the rename
  }
  CHECK(contents_of(path) == "first");
  CHECK(entries_in(dir) == 1);  // the abandoned temporary is gone
  {
    AtomicFile file(path);
    file.write("third");
    file.commit();
  }
  CHECK(contents_of(path) == "third");
  CHECK(entries_in(dir) == 1);
}

TEST_CASE("an atomic file in a missing directory names it", "[core][atomic]") {
  const fs::path dir = hv::test::fresh_dir("atomic_missing");
  const std::string path = (dir / "no" / "such" / "f.png").string();
  try {
    AtomicFile file(path);
    FAIL("created a file in a missing directory");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::runtime);
    CHECK_THAT(e.what(), Catch::Contains(path) && Catch::Contains("does not exist"));
  }
}

TEST_CASE("a write that fails keeps the old file", "[core][atomic]") {
  if (!fs::exists("/dev/full")) return;  // Linux: every write to /dev/full fails with ENOSPC
  const fs::path dir = hv::test::fresh_dir("atomic_full");
  const std::string path = (dir / "data.txt").string();
  write_file_atomically(path, "kept");
  {
    AtomicFile file(path);
    // Point the file's descriptor at /dev/full, as a full disk would answer.
    const int full = ::open("/dev/full", O_WRONLY);
    REQUIRE(full >= 0);
    REQUIRE(::dup2(full, file.fd()) >= 0);
    ::close(full);
    try {
      file.write(std::string(1 << 16, 'x'));
      FAIL("a write to a full device succeeded");
    } catch (const Error& e) {
      CHECK_THAT(e.what(), Catch::Contains("No space left on device"));
    }
  }
  CHECK(contents_of(path) == "kept");
  CHECK(entries_in(dir) == 1);
}
