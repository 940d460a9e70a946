// One writer per role in a directory, on a local disk and on the shared filesystems of
// clusters (NFS, Lustre, GPFS), where flock() is not reliable everywhere: the lock is a file
// DIR/.hv-lock.ROLE that holds its owner (host, pid, the pid's start time, the boot), made by
// writing a private file whole and link()ing it to the lock name. link() is atomic and fails
// when the name exists, also over NFS (the classic lock-file method; a lost reply is told
// apart from a refusal by the private file's link count), and a second process never sees a
// half-written owner.
//
// A lock whose owner is gone is stale: on this host, when the boot differs, the pid does not
// exist, or the pid now belongs to a process that started at another time. A stale lock is
// broken under a second, short-lived lock (DIR/.hv-lock.ROLE.break), after reading the owner
// again, so that two processes breaking one stale lock never remove a live one. A lock of
// another host is never judged here (its pid means nothing on this host): the refusal names
// the host and pid and says which file to remove once that writer is known to be gone.
//
// Roles let several writers share a directory where their work does not overlap (the store's
// roles are in store/store_lock.h).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hv {

inline constexpr std::string_view kLockPrefix = ".hv-lock.";

// Who holds a lock, as its file says.
struct LockOwner {
  std::string role;
  std::string host;
  int64_t pid = 0;
  uint64_t start_ticks = 0;  // 0: unknown
  std::string boot_id;       // empty: unknown
  std::string tool;          // the program, for messages
  std::string since;         // UTC time the lock was taken, for messages

  // Whether the owner is still running: false only when this host can tell it is gone.
  bool may_be_alive() const;
  // "hv-preprocess, pid 1234 on this host, since 2025-01-02 10:11:12 UTC"
  std::string describe() const;
};

// Whether a file name (no directory) is a lock of this scheme, or its break lock.
bool is_lock_file_name(std::string_view file_name);

class WriterLock {
 public:
  // Takes DIR/.hv-lock.ROLE for this process (`tool` names it in other processes' messages).
  // A stale lock is broken (and logged). Throws Error(usage) naming the owner when a writer
  // that may be alive holds it, Error(runtime) naming the file and the errno when the lock file
  // cannot be made (a read-only or full filesystem).
  static WriterLock acquire(const std::string& dir, const std::string& role,
                            const std::string& tool);
  WriterLock() = default;
  WriterLock(WriterLock&& other) noexcept;
  WriterLock& operator=(WriterLock&& other) noexcept;
  WriterLock(const WriterLock&) = delete;
  WriterLock& operator=(const WriterLock&) = delete;
  ~WriterLock();

  // Removes the lock file (if it is still this process's own). Idempotent.
  void release();
  bool held() const { return !path_.empty(); }
  const std::string& path() const { return path_; }
  const std::string& role() const { return role_; }

  // The locks now in `dir` (any role), with their owners; an unreadable lock file comes back
  // with an empty host (owner unknown, so possibly alive).
  static std::vector<LockOwner> owners(const std::string& dir);

 private:
  std::string path_;
  std::string role_;
  std::string content_;  // what this process wrote, to release only its own lock
};

// The owner file text and back (key value lines), exposed for tests.
std::string format_lock_owner(const LockOwner& owner);
std::optional<LockOwner> parse_lock_owner(const std::string& text);

}  // namespace hv
