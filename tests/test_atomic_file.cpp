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
#include "core/process_identity.h"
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
  CHECK(fs::path(a).filename().string().rfind(".f.0001.exr.tmp-" + this_host() + "-", 0) == 0);
  const auto parsed = parse_temporary_name(fs::path(a).filename().string());
  REQUIRE(parsed);
  CHECK(parsed->final_name == "f.0001.exr");
  CHECK(parsed->host == this_host());
  CHECK(parsed->pid == ::getpid());
  CHECK(parsed->is_own());
  CHECK_FALSE(parsed->writer_is_dead());
  const auto other = parse_temporary_name(".manifest.json.tmp-node17-12-0");
  REQUIRE(other);
  CHECK(other->final_name == "manifest.json");
  CHECK(other->host == "node17");
  CHECK(other->pid == 12);
  // The form before hosts were named: the host is unknown.
  const auto older = parse_temporary_name(".manifest.json.tmp-12-0");
  REQUIRE(older);
  CHECK(older->final_name == "manifest.json");
  CHECK(older->host.empty());
  CHECK(older->pid == 12);
  for (const char* bad : {"f.0001.exr", "manifest.json.tmp", ".f.tmp-", ".f.tmp-12", ".f.tmp-x-1",
                          ".f.tmp--1", "f.tmp-12-1", ".tmp-12-1", ".f.tmp-h-x-1", ".f.tmp--12-1",
                          ".f.tmp-a-b-12-1", ".f.tmp-h-12-", ".f.tmp-h-99999999999999999999-1"}) {
    INFO(bad);
    CHECK(!parse_temporary_name(bad));
  }
}

TEST_CASE("only what dead writers of this host left is stale", "[core][atomic]") {
  const fs::path dir = hv::test::fresh_dir("atomic_stale");
  // A pid above the kernel's largest (2^22) never exists.
  const std::string dead = ".f.0001.exr.tmp-" + this_host() + "-4194305-3";
  const std::string own = fs::path(temporary_path_for((dir / "f.0002.exr").string())).filename();
  const std::string live = ".f.0003.exr.tmp-" + this_host() + "-1-0";  // init lives
  const std::string other_host = ".f.0004.exr.tmp-elsewhere-4194305-3";
  const std::string unknown_host = ".f.0005.exr.tmp-4194305-3";
  for (const std::string& name : {dead, own, live, other_host, unknown_host, std::string("f.png")})
    std::ofstream(dir / name) << "x";
  CHECK(parse_temporary_name(dead)->writer_is_dead());
  CHECK_FALSE(parse_temporary_name(live)->writer_is_dead());
  CHECK_FALSE(parse_temporary_name(other_host)->writer_is_dead());
  CHECK_FALSE(parse_temporary_name(unknown_host)->writer_is_dead());
  CHECK(remove_stale_temporaries(dir.string()) == 1);
  CHECK(!fs::exists(dir / dead));
  CHECK(entries_in(dir) == 5);
  CHECK(remove_own_temporaries(dir.string()) == 1);
  CHECK(!fs::exists(dir / own));
  CHECK(fs::exists(dir / live));
  CHECK(fs::exists(dir / other_host));
  CHECK(fs::exists(dir / "f.png"));
  CHECK(remove_stale_temporaries((dir / "absent").string()) == 0);  // no directory: nothing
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
