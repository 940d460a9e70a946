#include "core/writer_lock.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <sstream>
#include <thread>

#include <spdlog/spdlog.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process_identity.h"

namespace hv {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kBreakSuffix = ".break";
// A break lock is held for the microseconds it takes to read and remove one file; one older
// than this was left by a process that died in between.
constexpr auto kStaleBreakAge = std::chrono::seconds(30);
constexpr int kAttempts = 200;

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm parts{};
  gmtime_r(&now, &parts);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", &parts);
  return text;
}

// The whole file, or nullopt when it cannot be opened (errno says why).
std::optional<std::string> read_small_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  std::string text;
  char buffer[1024];
  while (text.size() < 64 * 1024) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  return text;
}

// Writes `text` to a new file at `path` and flushes it; false with errno set on failure.
bool write_new_file(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  const char* p = text.data();
  size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int saved = errno;
      ::close(fd);
      ::unlink(path.c_str());
      errno = saved;
      return false;
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int saved = errno;
    ::unlink(path.c_str());
    errno = saved;
    return false;
  }
  return true;
}

// Removes the stale lock `lock_path` whose text was `stale_text`, under the break lock. Returns
// after one try either way; the caller tries to take the lock again.
void break_stale_lock(const std::string& lock_path, const std::string& stale_text,
                      const LockOwner& owner) {
  const std::string break_path = lock_path + std::string(kBreakSuffix);
  const int fd = ::open(break_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno != EEXIST)
      fail(ExitCode::runtime, "{}: cannot break the stale lock of {}: {}", lock_path,
           owner.describe(), std::strerror(errno));
    struct stat info {};
    if (::stat(break_path.c_str(), &info) == 0) {
      const auto age =
          std::chrono::system_clock::now() - std::chrono::system_clock::from_time_t(info.st_mtime);
      if (age > kStaleBreakAge) ::unlink(break_path.c_str());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return;
  }
  ::close(fd);
  // Read again under the break lock: only a lock that still holds the stale owner goes.
  const std::optional<std::string> now = read_small_file(lock_path);
  if (now && *now == stale_text && ::unlink(lock_path.c_str()) == 0)
    spdlog::warn("{}: removed the stale lock of {}", lock_path, owner.describe());
  ::unlink(break_path.c_str());
}

}  // namespace

bool LockOwner::may_be_alive() const {
  if (host != this_host()) return true;
  if (!boot_id.empty() && !this_boot_id().empty() && boot_id != this_boot_id()) return false;
  if (!process_exists(pid)) return false;
  if (start_ticks != 0) {
    const std::optional<uint64_t> started = process_start_ticks(pid);
    if (started && *started != start_ticks) return false;  // the pid was reused
  }
  return true;
}

std::string LockOwner::describe() const {
  const std::string where = host == this_host() ? "this host" : "host " + host;
  return fmt::format("{}, pid {} on {}{}", tool.empty() ? "a writer" : tool, pid, where,
                     since.empty() ? "" : ", since " + since);
}

bool is_lock_file_name(std::string_view name) {
  return name.size() > kLockPrefix.size() && name.substr(0, kLockPrefix.size()) == kLockPrefix;
}

std::string format_lock_owner(const LockOwner& o) {
  return fmt::format("role {}\nhost {}\npid {}\nstart {}\nboot {}\ntool {}\nsince {}\n", o.role,
                     o.host, o.pid, o.start_ticks, o.boot_id.empty() ? "-" : o.boot_id,
                     o.tool.empty() ? "-" : o.tool, o.since.empty() ? "-" : o.since);
}

std::optional<LockOwner> parse_lock_owner(const std::string& text) {
  LockOwner owner;
  bool has_host = false, has_pid = false;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    const size_t space = line.find(' ');
    if (space == std::string::npos) continue;
    const std::string key = line.substr(0, space);
    std::string value = line.substr(space + 1);
    if (value == "-") value.clear();
    try {
      if (key == "role") {
        owner.role = value;
      } else if (key == "host") {
        owner.host = value;
        has_host = !value.empty();
      } else if (key == "pid") {
        size_t used = 0;
        owner.pid = std::stoll(value, &used);
        has_pid = used == value.size() && owner.pid > 0;
      } else if (key == "start") {
        owner.start_ticks = std::stoull(value);
      } else if (key == "boot") {
        owner.boot_id = value;
      } else if (key == "tool") {
        owner.tool = value;
      } else if (key == "since") {
        owner.since = value;
      }
    } catch (const std::exception&) {
      return std::nullopt;  // a number that is none
    }
  }
  if (!has_host || !has_pid) return std::nullopt;
  return owner;
}

WriterLock WriterLock::acquire(const std::string& dir, const std::string& role,
                               const std::string& tool) {
  HV_CHECK(!role.empty() && role.find('/') == std::string::npos);
  const std::string lock_path = (fs::path(dir) / (std::string(kLockPrefix) + role)).string();
  LockOwner me;
  me.role = role;
  me.host = this_host();
  me.pid = ::getpid();
  me.start_ticks = process_start_ticks(me.pid).value_or(0);
  me.boot_id = this_boot_id();
  me.tool = tool;
  me.since = utc_now();
  const std::string content = format_lock_owner(me);

  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    const std::string mine = temporary_path_for(lock_path);
    if (!write_new_file(mine, content))
      fail(ExitCode::runtime, "{}: cannot take the lock: cannot write {}: {}", lock_path, mine,
           std::strerror(errno));
    const int linked = ::link(mine.c_str(), lock_path.c_str());
    const int link_error = errno;
    bool taken = linked == 0;
    if (!taken && link_error != EEXIST) {
      // Over NFS the reply to a link that happened can be lost: the link count tells.
      struct stat info {};
      taken = ::stat(mine.c_str(), &info) == 0 && info.st_nlink == 2;
    }
    ::unlink(mine.c_str());
    if (!taken && link_error == ENOENT) continue;  // the private file went (a cleanup): again
    if (taken) {
      WriterLock lock;
      lock.path_ = lock_path;
      lock.role_ = role;
      lock.content_ = content;
      return lock;
    }
    if (link_error != EEXIST)
      fail(ExitCode::runtime, "{}: cannot take the lock: {}", lock_path, std::strerror(link_error));

    const std::optional<std::string> text = read_small_file(lock_path);
    if (!text) continue;  // released in between
    const std::optional<LockOwner> owner = parse_lock_owner(*text);
    if (!owner)
      fail(ExitCode::usage,
           "{}: is locked by {} (an unreadable lock file); remove it if no hv tool writes there",
           dir, lock_path);
    if (owner->may_be_alive())
      fail(ExitCode::usage,
           "{}: another writer is at work there ({}); wait for it to finish, or remove {} once "
           "that process is known to be gone",
           dir, owner->describe(), lock_path);
    break_stale_lock(lock_path, *text, *owner);
  }
  fail(ExitCode::runtime,
       "{}: cannot take the lock after {} attempts (other processes keep "
       "taking and breaking it)",
       lock_path, kAttempts);
}

WriterLock::WriterLock(WriterLock&& other) noexcept
    : path_(std::move(other.path_)),
      role_(std::move(other.role_)),
      content_(std::move(other.content_)) {
  other.path_.clear();
}

WriterLock& WriterLock::operator=(WriterLock&& other) noexcept {
  if (this != &other) {
    release();
    path_ = std::move(other.path_);
    role_ = std::move(other.role_);
    content_ = std::move(other.content_);
    other.path_.clear();
  }
  return *this;
}

WriterLock::~WriterLock() {
  release();
}

void WriterLock::release() {
  if (path_.empty()) return;
  // Only this process's own lock goes (a lock broken by mistake and retaken by another stays).
  const std::optional<std::string> text = read_small_file(path_);
  if (text && *text == content_) ::unlink(path_.c_str());
  path_.clear();
}

std::vector<LockOwner> WriterLock::owners(const std::string& dir) {
  std::vector<LockOwner> found;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!is_lock_file_name(name) || parse_temporary_name(name)) continue;
    if (name.size() >= kBreakSuffix.size() &&
        name.compare(name.size() - kBreakSuffix.size(), kBreakSuffix.size(), kBreakSuffix) == 0)
      continue;
    const std::optional<std::string> text = read_small_file(it->path().string());
    if (!text) continue;  // released in between
    LockOwner owner = parse_lock_owner(*text).value_or(LockOwner{});
    if (owner.role.empty()) owner.role = name.substr(kLockPrefix.size());
    found.push_back(std::move(owner));
  }
  return found;
}

}  // namespace hv
