// lib/core/writer_lock.h and lib/store/store_lock.h: one writer per role, stale locks broken,
// another host's lock never judged, roles that conflict refused.
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "core/process_identity.h"
#include "core/writer_lock.h"
#include "store/store_lock.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;

namespace {

ExitCode code_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.code();
  }
  return ExitCode::ok;
}

std::string error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

// A lock file as another process would have left it.
void write_lock(const fs::path& path, const LockOwner& owner) {
  std::ofstream(path) << format_lock_owner(owner);
}

// The pid of a child that has exited and been reaped: no process has it (until reused).
int64_t dead_pid() {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  int status = 0;
  waitpid(child, &status, 0);
  return child;
}

size_t entries_in(const fs::path& dir) {
  size_t count = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++count;
  return count;
}

}  // namespace

TEST_CASE("a lock owner survives its file format", "[core][lock]") {
  LockOwner owner;
  owner.role = "shard-3";
  owner.host = "node17";
  owner.pid = 4242;
  owner.start_ticks = 987654321;
  owner.boot_id = "b00t";
  owner.tool = "hv-preprocess";
  owner.since = "2025-01-02 03:04:05 UTC";
  const auto parsed = parse_lock_owner(format_lock_owner(owner));
  REQUIRE(parsed);
  CHECK(parsed->role == owner.role);
  CHECK(parsed->host == owner.host);
  CHECK(parsed->pid == owner.pid);
  CHECK(parsed->start_ticks == owner.start_ticks);
  CHECK(parsed->boot_id == owner.boot_id);
  CHECK(parsed->tool == owner.tool);
  CHECK(parsed->since == owner.since);
  CHECK(!parse_lock_owner(""));
  CHECK(!parse_lock_owner("host node17\n"));           // no pid
  CHECK(!parse_lock_owner("host node17\npid 12x\n"));  // not a number
  CHECK(!parse_lock_owner("host node17\npid -3\n"));
  CHECK(!parse_lock_owner("host node17\npid 99999999999999999999999\n"));
}

TEST_CASE("a lock has one holder; a second taker is refused and names it", "[core][lock]") {
  const fs::path dir = test::fresh_dir("lock_once");
  {
    WriterLock lock = WriterLock::acquire(dir.string(), "store", "tests");
    CHECK(lock.held());
    CHECK(fs::path(lock.path()) == dir / ".hv-lock.store");
    const auto owner = parse_lock_owner([&] {
      std::ifstream in(lock.path());
      return std::string(std::istreambuf_iterator<char>(in), {});
    }());
    REQUIRE(owner);
    CHECK(owner->pid == ::getpid());
    CHECK(owner->host == this_host());
    CHECK(owner->may_be_alive());
    const std::string refused =
        error_of([&] { WriterLock::acquire(dir.string(), "store", "tests"); });
    CHECK_THAT(refused, Catch::Contains("another writer") &&
                            Catch::Contains(std::to_string(::getpid())) &&
                            Catch::Contains(".hv-lock.store"));
    CHECK(code_of([&] { WriterLock::acquire(dir.string(), "store", "tests"); }) == ExitCode::usage);
    // Another role is another lock.
    WriterLock other = WriterLock::acquire(dir.string(), "shard-0", "tests");
    CHECK(WriterLock::owners(dir.string()).size() == 2);
    // Moving hands the lock on; release is idempotent.
    WriterLock moved = std::move(lock);
    CHECK(!lock.held());
    CHECK(moved.held());
    moved.release();
    moved.release();
    CHECK(!fs::exists(dir / ".hv-lock.store"));
  }
  CHECK(entries_in(dir) == 0);  // no private files left either
}

TEST_CASE("a lock whose owner is gone is broken", "[core][lock]") {
  const fs::path dir = test::fresh_dir("lock_stale");
  LockOwner gone;
  gone.role = "store";
  gone.host = this_host();
  gone.tool = "hv-preprocess";
  SECTION("the pid no longer exists") {
    gone.pid = dead_pid();
  }
  SECTION("the pid is another process now") {
    gone.pid = ::getpid();
    gone.start_ticks = process_start_ticks(::getpid()).value_or(1) + 12345;
  }
  SECTION("the host was rebooted since") {
    gone.pid = ::getpid();
    gone.boot_id = "another-boot";
  }
  CHECK_FALSE(gone.may_be_alive());
  write_lock(dir / ".hv-lock.store", gone);
  WriterLock lock = WriterLock::acquire(dir.string(), "store", "tests");
  const auto owners = WriterLock::owners(dir.string());
  REQUIRE(owners.size() == 1);
  CHECK(owners[0].pid == ::getpid());
  CHECK(!fs::exists(dir / ".hv-lock.store.break"));
}

TEST_CASE("a lock of another host or an unreadable lock is never broken", "[core][lock]") {
  const fs::path dir = test::fresh_dir("lock_foreign");
  LockOwner remote;
  remote.role = "store";
  remote.host = "some_other_node";
  remote.pid = dead_pid();  // dead here, but it is the other host's pid
  remote.tool = "hv-preprocess";
  CHECK(remote.may_be_alive());
  write_lock(dir / ".hv-lock.store", remote);
  const std::string refused = error_of([&] { WriterLock::acquire(dir.string(), "store", "t"); });
  CHECK_THAT(refused, Catch::Contains("host some_other_node") &&
                          Catch::Contains(std::to_string(remote.pid)));
  CHECK(fs::exists(dir / ".hv-lock.store"));

  std::ofstream(dir / ".hv-lock.shard-1") << "garbage";
  CHECK_THAT(error_of([&] { WriterLock::acquire(dir.string(), "shard-1", "t"); }),
             Catch::Contains("unreadable lock file"));
  CHECK(fs::exists(dir / ".hv-lock.shard-1"));
}

TEST_CASE("a stale break lock does not block for ever", "[core][lock]") {
  const fs::path dir = test::fresh_dir("lock_break");
  LockOwner gone;
  gone.role = "store";
  gone.host = this_host();
  gone.pid = dead_pid();
  write_lock(dir / ".hv-lock.store", gone);
  std::ofstream(dir / ".hv-lock.store.break") << "";
  const auto old = fs::file_time_type::clock::now() - std::chrono::minutes(5);
  fs::last_write_time(dir / ".hv-lock.store.break", old);
  WriterLock lock = WriterLock::acquire(dir.string(), "store", "tests");
  CHECK(lock.held());
  CHECK(!fs::exists(dir / ".hv-lock.store.break"));
}

TEST_CASE("a lock that cannot be made names the file and the reason", "[core][lock]") {
  const fs::path dir = test::fresh_dir("lock_missing") / "absent";
  const std::string message = error_of([&] { WriterLock::acquire(dir.string(), "store", "t"); });
  CHECK_THAT(message,
             Catch::Contains(".hv-lock.store") && Catch::Contains("No such file or directory"));
  CHECK(code_of([&] { WriterLock::acquire(dir.string(), "store", "t"); }) == ExitCode::runtime);
}

TEST_CASE("a whole-store writer shares the store with no other role", "[store][lock]") {
  const fs::path dir = test::fresh_dir("store_roles");
  {
    // Writers of two shards share the store; a whole-store writer is refused meanwhile.
    WriterLock shard0 = lock_store(dir.string(), "shard-0", "tests");
    WriterLock shard1 = lock_store(dir.string(), "shard-1", "tests");
    CHECK_THAT(error_of([&] { lock_store(dir.string(), kWholeStoreRole, "tests"); }),
               Catch::Contains("role shard-"));
    CHECK(!fs::exists(dir / ".hv-lock.store"));  // given back on refusal
  }
  WriterLock whole = lock_store(dir.string(), kWholeStoreRole, "tests");
  CHECK(code_of([&] { lock_store(dir.string(), "shard-0", "tests"); }) == ExitCode::usage);
  CHECK(!fs::exists(dir / ".hv-lock.shard-0"));
  // A dead shard writer's lock does not keep the whole-store writer out.
  whole.release();
  LockOwner gone;
  gone.role = "shard-2";
  gone.host = this_host();
  gone.pid = dead_pid();
  write_lock(dir / ".hv-lock.shard-2", gone);
  CHECK(lock_store(dir.string(), kWholeStoreRole, "tests").held());
}
