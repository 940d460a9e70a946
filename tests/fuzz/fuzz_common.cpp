#include "fuzz_common.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string_view>

#include <spdlog/spdlog.h>

#include "core/error.h"

namespace hv::fuzz {

namespace fs = std::filesystem;

namespace {
std::string g_harness = "harness";
}

void init_harness(const char* name) {
  g_harness = name;
  spdlog::set_level(spdlog::level::off);
}

const std::string& scratch_dir() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    const fs::path path = fs::path(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") /
                          ("hv_fuzz_" + g_harness + "_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
    return path.string();
  }();
  return dir;
}

void write_file(const std::string& path, const uint8_t* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) {
    std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.c_str());
    std::abort();
  }
}

std::vector<std::string> write_files(const std::string& dir, const uint8_t* data, size_t size) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view kOpen = "==> ", kClose = " <==\n";
  std::vector<std::string> names;
  size_t at = text.find(kOpen);
  while (at != std::string_view::npos && (at == 0 || text[at - 1] == '\n')) {
    const size_t name_begin = at + kOpen.size();
    const size_t name_end = text.find(kClose, name_begin);
    if (name_end == std::string_view::npos) break;
    const std::string name(text.substr(name_begin, name_end - name_begin));
    const bool plain = !name.empty() && name.size() < 200 && name[0] != '/' &&
                       name.find("..") == std::string::npos &&
                       name.find_first_not_of(
                           "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                           "0123456789_.-/") == std::string::npos &&
                       name.back() != '/';
    if (!plain) break;
    const size_t body = name_end + kClose.size();
    size_t next = body;
    while (true) {
      next = text.find(kOpen, next);
      if (next == std::string_view::npos || text[next - 1] == '\n') break;
      next += 1;
    }
    // The newline before the next header belongs to the header.
    const size_t end = next == std::string_view::npos ? text.size() : next - 1;
    const fs::path path = fs::path(dir) / name;
    fs::create_directories(path.parent_path(), ec);
    if (ec || fs::is_directory(path, ec)) break;
    write_file(path.string(), data + body, end > body ? end - body : 0);
    names.push_back(name);
    at = next;
  }
  return names;
}

void expect_clean(const char* what, void (*body)(void*), void* context) {
  try {
    body(context);
  } catch (const Error& e) {
    // HV_CHECK's errors are runtime errors that start "internal check failed: " (a wrapper may
    // put the file in front). The code matters: the fuzzer learns the phrase and puts it into
    // inputs that refusals then quote (exit 2, 3, 4), which are clean.
    const std::string message = e.what();
    if (e.code() == ExitCode::runtime &&
        message.find("internal check failed: ") != std::string::npos) {
      std::fprintf(stderr, "%s: an invariant check failed on this input: %s\n", what,
                   message.c_str());
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: an exception that is not hv::Error: %s\n", what, e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "%s: an unknown exception\n", what);
    std::abort();
  }
}

}  // namespace hv::fuzz
