// Files that appear whole or not at all: every file hv writes (chunks, manifests, frames, stats,
// series indexes) is written under a hidden temporary name in its own directory, flushed to
// disk, renamed over the final name, and the directory flushed, so a crash, a kill or a full
// disk leaves either the old file or the new one, never a torn one.
//
// Temporary names are `.NAME.tmp-PID-N` (N counts per process): unique per writer, so two
// processes never share one, and recognizable, so a later run can tell its own leftovers from
// another process's (temporary_owner).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace hv {

// `.NAME.tmp-PID-N` beside `path`, unique per process and call.
std::string temporary_path_for(const std::string& path);

// Whether a file name (no directory) has the form temporary_path_for gives, and of which
// final name and process id.
struct TemporaryName {
  std::string final_name;
  int64_t pid = 0;
};
std::optional<TemporaryName> parse_temporary_name(std::string_view file_name);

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
