#include "import/cgns_library.h"

#include <cgnslib.h>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "import/cgns_file_check.h"

namespace hv {

namespace {

// Warnings (0) are logged; errors (1) stay in cg_get_error() for cgns_fail; -1 comes only
// from cg_error_exit, which hv never calls.
void on_cgns_message(int is_error, char* message) {
  if (is_error == 0) spdlog::debug("CGNS: {}", message != nullptr ? message : "");
}

void install_handler() {
  static std::once_flag once;
  std::call_once(once, [] { cg_error_handler(&on_cgns_message); });
}

}  // namespace

std::unique_lock<std::recursive_mutex> cgns_lock() {
  static std::recursive_mutex mutex;
  std::unique_lock<std::recursive_mutex> lock(mutex);
  install_handler();
  return lock;
}

void cgns_fail(const std::string& file, const std::string& node, const std::string& what) {
  fail(ExitCode::invalid_input, "{}: {}: {}", file, node.empty() ? "/" : node, what);
}

void cgns_library_fail(const std::string& file, const std::string& node, const std::string& what) {
  const char* library = cg_get_error();
  const std::string detail =
      library != nullptr && *library != '\0' && std::string(library) != "no CGNS error reported"
          ? fmt::format(" (CGNS: {})", library)
          : std::string();
  fail(ExitCode::invalid_input, "{}: {}: {}{}", file, node.empty() ? "/" : node, what, detail);
}

CgnsFile::CgnsFile(const std::string& path, Mode mode) : path_(path) {
  auto lock = cgns_lock();
  if (mode == Mode::read) {
    check_cgns_file(path);
    scan_cgns_tree(path);
  }
  const int cg_mode = mode == Mode::read ? CG_MODE_READ : CG_MODE_WRITE;
  if (mode == Mode::write) cg_set_file_type(CG_FILE_HDF5);
  if (cg_open(path.c_str(), cg_mode, &handle_) != CG_OK) {
    handle_ = -1;
    if (mode == Mode::write)
      fail(ExitCode::runtime, "{}: cannot create the CGNS file: {}", path, cg_get_error());
    cgns_library_fail(path, "/", "the CGNS library cannot open the file");
  }
}

CgnsFile::~CgnsFile() {
  if (handle_ < 0) return;
  auto lock = cgns_lock();
  cg_close(handle_);
}

void CgnsFile::close() {
  if (handle_ < 0) return;
  auto lock = cgns_lock();
  const int rc = cg_close(handle_);
  handle_ = -1;
  if (rc != CG_OK)
    fail(ExitCode::runtime, "{}: cannot close the CGNS file: {}", path_, cg_get_error());
}

}  // namespace hv
