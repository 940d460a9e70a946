// Who a process is, in terms that outlive it in a file name or a lock file: the host (several
// machines may share one filesystem, and a pid means something only on its own host), the
// pid, when that pid's process started (a pid is reused once its process is gone) and the
// boot (after a reboot every earlier process is gone). Used to tell a writer that is still at
// work from one that died and left files behind (core/atomic_file.h, core/writer_lock.h).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace hv {

// This host's name, reduced to [A-Za-z0-9_] (other characters become '_', at most 64), so that
// it can go into file names and be compared with what another process wrote there.
const std::string& this_host();

// Whether a process with this pid exists on this host (a process of another user counts).
bool process_exists(int64_t pid);

// When the process started, in clock ticks since boot (/proc/PID/stat field 22); nullopt when
// there is no such process or no /proc.
std::optional<uint64_t> process_start_ticks(int64_t pid);

// This boot's identity (/proc/sys/kernel/random/boot_id); empty when unknown.
const std::string& this_boot_id();

}  // namespace hv
