// The one door to the CGNS mid-level library. The library keeps global state (its table of
// open files, the cg_goto position, the last error message), so every call runs under one
// process-wide lock; its warnings go to hv's log instead of stdout; and a failed call becomes
// Error(invalid_input) naming the file and the node path together with the library's message.
// Files are checked (cgns_file_check.h) before the library opens them.
#pragma once

#include <mutex>
#include <string>

namespace hv {

// Held around every CGNS call (and around any sequence that relies on cg_goto's position).
std::unique_lock<std::recursive_mutex> cgns_lock();

// Throws Error(invalid_input) "<file>: <node>: <what>" for a defect hv found.
[[noreturn]] void cgns_fail(const std::string& file, const std::string& node,
                            const std::string& what);
// The same for a library call that failed, with "(CGNS: <the library's message>)".
[[noreturn]] void cgns_library_fail(const std::string& file, const std::string& node,
                                    const std::string& what);

// An open CGNS file (read or write), closed on destruction. Opening for reading checks the
// file first (check_cgns_file). Callers hold cgns_lock() while using it.
class CgnsFile {
 public:
  enum class Mode { read, write };
  CgnsFile(const std::string& path, Mode mode);
  ~CgnsFile();
  CgnsFile(const CgnsFile&) = delete;
  CgnsFile& operator=(const CgnsFile&) = delete;

  int handle() const { return handle_; }
  const std::string& path() const { return path_; }
  // Closes now (a writer's last step, so that a failed close is reported).
  void close();

 private:
  std::string path_;
  int handle_ = -1;
};

}  // namespace hv
