// Who may write a store at the same time (core/writer_lock.h has the lock-file mechanism).
// Each writer takes the lock of its role in the store directory, DIR/.hv-lock.ROLE:
//   "store"   a writer of the whole store (hv-preprocess): it shares the store with no one;
//   any other role, e.g. "shard-3" or "manifest" for a store written by several processes,
//             shares it with writers of other roles but not with a whole-store writer.
// A writer takes its own lock first and then looks at the others; on a conflict it gives its
// lock back and is refused, so two conflicting writers starting together may both be refused,
// never both admitted.
#pragma once

#include <string>

#include "core/writer_lock.h"

namespace hv {

inline constexpr const char* kWholeStoreRole = "store";

// Takes the lock of `role` in `dir` (which exists) for `tool`. Throws Error(usage) naming the
// other writer when one that may be alive holds this role, or a conflicting one.
WriterLock lock_store(const std::string& dir, const std::string& role, const std::string& tool);

}  // namespace hv
