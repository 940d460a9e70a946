// Files that appear whole or not at all: every file hv writes (chunks, manifests, frames, stats,
// series indexes) is written under a hidden temporary name in its own directory, flushed to
// disk, renamed over the final name, and the directory flushed, so a crash, a kill or a full
// disk leaves either the old file or the new one, never a torn one.
//
// Temporary names are `.NAME.tmp-HOST-PID-N` (N counts per process): unique per writer, so two
// processes never share one, even on two hosts of a shared filesystem, and recognizable, so a
// later run can tell its own leftovers from another process's, and a dead writer's from a live
// one's (HOST is this_host() of core/process_identity.h, so a pid is only judged on its host).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace hv {

// `.NAME.tmp-HOST-PID-N` beside `path`, unique per process and call.
std::string temporary_path_for(const std::string& path);

// Whether a file name (no directory) has the form temporary_path_for gives, and of which
// final name, host and process id. The older form `.NAME.tmp-PID-N` (hv before the host was
// added) parses with an empty host: its writer's host is unknown.
struct TemporaryName {
  std::string final_name;
  std::string host;
  int64_t pid = 0;

  bool is_own() const;  // written by this process
  // Written by a process of this host that no longer exists. A temporary of another host (or
  // of unknown host) is never judged dead here: its pid means nothing on this host.
  bool writer_is_dead() const;
};
std::optional<TemporaryName> parse_temporary_name(std::string_view file_name);

// Removes the temporaries directly in `dir` for which `remove` says yes, and returns how many
// went. Errors (a directory that cannot be listed, a file that cannot be removed) are ignored:
// cleanup never turns a run's outcome into another failure.
size_t remove_temporaries(const std::string& dir,
                          const std::function<bool(const TemporaryName&)>& remove);
// This process's own temporaries in `dir` (a failed run's cleanup).
size_t remove_own_temporaries(const std::string& dir);
// Temporaries in `dir` that dead writers of this host left (a killed run's leftovers), logged.
size_t remove_stale_temporaries(const std::string& dir);

class AtomicFile {
 public:
  // Creates the temporary file (Error(runtime) naming `path` when it cannot).
  explicit AtomicFile(std::string path);
  // Removes the temporary file unless commit() ran.
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& path() const { return path_; }            // the final name
  const std::string& temp_path() const { return temp_path_; }  // where the bytes go until commit
  int fd() const { return fd_; }

  // Writes all of `data` (Error(runtime) naming the file and the reason, e.g. a full disk).
  void write(const void* data, uint64_t size);
  void write(std::string_view text) { write(text.data(), text.size()); }

  // fsync, close, rename over path(), fsync of the directory. Bytes written to temp_path() by
  // another library (an image writer opening it by name) are flushed too.
  void commit();

 private:
  std::string path_;
  std::string temp_path_;
  int fd_ = -1;
  bool committed_ = false;
};

// The whole of `contents` into `path`, atomically.
void write_file_atomically(const std::string& path, std::string_view contents);

}  // namespace hv
