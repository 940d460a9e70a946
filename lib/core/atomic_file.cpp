#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "core/process_identity.h"

namespace hv {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kMarker = ".tmp-";

void fsync_directory(const std::string& file_path) {
  std::string dir = fs::path(file_path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // the rename happened; a directory we cannot open is flushed by the OS
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

std::string temporary_path_for(const std::string& path) {
  static std::atomic<uint64_t> counter{0};
  const fs::path p(path);
  const std::string name = fmt::format(".{}{}{}-{}-{}", p.filename().string(), kMarker, this_host(),
                                       ::getpid(), counter.fetch_add(1));
  return (p.parent_path() / name).string();
}

std::optional<TemporaryName> parse_temporary_name(std::string_view name) {
  if (name.size() < 2 || name[0] != '.') return std::nullopt;
  const size_t marker = name.rfind(kMarker);
  if (marker == std::string_view::npos || marker < 2) return std::nullopt;
  // HOST-PID-N or PID-N: fields split at '-', which a host name (this_host) never holds.
  std::string_view rest = name.substr(marker + kMarker.size());
  std::string_view fields[3];
  int count = 0;
  while (true) {
    if (count == 3) return std::nullopt;
    const size_t dash = rest.find('-');
    fields[count++] = rest.substr(0, dash);
    if (dash == std::string_view::npos) break;
    rest = rest.substr(dash + 1);
  }
  if (count < 2) return std::nullopt;
  auto all_digits = [](std::string_view s) {
    return !s.empty() && s.find_first_not_of("0123456789") == std::string_view::npos;
  };
  const std::string_view pid = fields[count - 2];
  if (!all_digits(pid) || !all_digits(fields[count - 1]) || pid.size() > 18) return std::nullopt;
  TemporaryName parsed;
  if (count == 3) {
    if (fields[0].empty()) return std::nullopt;
    parsed.host = std::string(fields[0]);
  }
  parsed.final_name = std::string(name.substr(1, marker - 1));
  std::from_chars(pid.data(), pid.data() + pid.size(), parsed.pid);
  return parsed;
}

bool TemporaryName::is_own() const {
  return host == this_host() && pid == ::getpid();
}

bool TemporaryName::writer_is_dead() const {
  return host == this_host() && pid != ::getpid() && !process_exists(pid);
}

size_t remove_temporaries(const std::string& dir,
                          const std::function<bool(const TemporaryName&)>& remove) {
  size_t removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const auto temporary = parse_temporary_name(it->path().filename().string());
    if (!temporary || !remove(*temporary)) continue;
    std::error_code remove_error;
    if (fs::remove(it->path(), remove_error)) ++removed;
  }
  return removed;
}

size_t remove_own_temporaries(const std::string& dir) {
  return remove_temporaries(dir, [](const TemporaryName& t) { return t.is_own(); });
}

size_t remove_stale_temporaries(const std::string& dir) {
  const size_t removed =
      remove_temporaries(dir, [](const TemporaryName& t) { return t.writer_is_dead(); });
  if (removed > 0)
    spdlog::info("{}: removed {} temporary files that killed runs left", dir, removed);
  return removed;
}

AtomicFile::AtomicFile(std::string path)
    : path_(std::move(path)), temp_path_(temporary_path_for(path_)) {
  fd_ = ::open(temp_path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const fs::path parent = fs::path(path_).parent_path();
    std::error_code ec;
    if (!parent.empty() && !fs::is_directory(parent, ec))
      fail(ExitCode::runtime, "{}: directory {} does not exist", path_, parent.string());
    fail(ExitCode::runtime, "{}: cannot create {}: {}", path_, temp_path_, std::strerror(errno));
  }
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  if (fd_ >= 0) ::close(fd_);
  ::unlink(temp_path_.c_str());
}

void AtomicFile::write(const void* data, uint64_t size) {
  HV_CHECK_MSG(fd_ >= 0 && !committed_, "{}: write after commit", path_);
  const auto* p = static_cast<const uint8_t*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd_, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(ExitCode::runtime, "{}: write failed: {}", temp_path_, std::strerror(errno));
    }
    p += n;
    size -= static_cast<uint64_t>(n);
  }
}

void AtomicFile::commit() {
  HV_CHECK_MSG(fd_ >= 0 && !committed_, "{}: committed twice", path_);
  if (::fsync(fd_) != 0)
    fail(ExitCode::runtime, "{}: fsync failed: {}", temp_path_, std::strerror(errno));
  const int closed = ::close(fd_);
  fd_ = -1;
  if (closed != 0)
    fail(ExitCode::runtime, "{}: close failed: {}", temp_path_, std::strerror(errno));
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0)
    fail(ExitCode::runtime, "{}: cannot rename into place: {}", path_, std::strerror(errno));
  committed_ = true;
  fsync_directory(path_);
}

void write_file_atomically(const std::string& path, std::string_view contents) {
  AtomicFile file(path);
  file.write(contents);
  file.commit();
}

}  // namespace hv
