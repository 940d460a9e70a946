#include "store/store_lock.h"

#include "core/error.h"

namespace hv {

WriterLock lock_store(const std::string& dir, const std::string& role, const std::string& tool) {
  WriterLock lock = WriterLock::acquire(dir, role, tool);
  for (const LockOwner& other : WriterLock::owners(dir)) {
    if (other.role == role) continue;  // ours
    const bool conflict = role == kWholeStoreRole || other.role == kWholeStoreRole;
    if (conflict && other.may_be_alive())
      fail(ExitCode::usage,
           "{}: another writer is at work there ({}, role {}); wait for it to finish, or remove "
           "{}/{}{} once that process is known to be gone",
           dir, other.describe(), other.role, dir, kLockPrefix, other.role);
    // A whole-store writer leaves no dead shard's lock behind: taking that role breaks the
    // stale lock (under its break lock, core/writer_lock.h), and giving it back removes it.
    if (role == kWholeStoreRole && !other.host.empty() && !other.may_be_alive())
      WriterLock::acquire(dir, other.role, tool).release();
  }
  return lock;
}

}  // namespace hv
