// Errors in three tiers (CONVENTIONS.md habit 10):
//  - bad input: hv::Error with the exit code of DESIGN.md ("Interfaces"), a message naming the
//    file/element/key and what is wrong;
//  - broken invariants: HV_CHECK (always on) and HV_DCHECK (debug builds), which throw
//    hv::Error with ExitCode::runtime and the expression, file and line;
//  - CUDA calls: HV_CUDA_CHECK in the CUDA backend.
// lib/ never calls exit(); the apps map hv::Error to exit codes in one place (core/cli.h).
#pragma once

#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace hv {

enum class ExitCode : int {
  ok = 0,
  runtime = 1,        // runtime failure (I/O error, internal invariant, GPU failure)
  usage = 2,          // bad command line or scene file
  invalid_input = 3,  // invalid input data (a mesh, a series, a field)
  corrupt_store = 4,  // a store that fails verification
  partial = 5,        // some frames failed; the stats file lists them
  interrupted = 130,  // stopped by SIGINT (128 + 2), work in flight finished (core/interrupt.h)
  terminated = 143,   // stopped by SIGTERM (128 + 15)
};

const char* exit_code_name(ExitCode code);

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

// A device allocation that failed for lack of memory (HV_CUDA_CHECK throws it for
// cudaErrorMemoryAllocation): a GPU cache level catches it, shrinks and retries; elsewhere it
// is a runtime failure like any other.
class DeviceOutOfMemory : public Error {
 public:
  explicit DeviceOutOfMemory(const std::string& message) : Error(ExitCode::runtime, message) {}
};

template <typename... Args>
[[noreturn]] void fail(ExitCode code, fmt::format_string<Args...> format, Args&&... args) {
  throw Error(code, fmt::format(format, std::forward<Args>(args)...));
}

[[noreturn]] void check_failed(const char* expr, const char* file, int line,
                               const std::string& what);

}  // namespace hv

#define HV_CHECK(expr)                                              \
  do {                                                              \
    if (!(expr)) ::hv::check_failed(#expr, __FILE__, __LINE__, {}); \
  } while (0)
#define HV_CHECK_MSG(expr, ...)                                                           \
  do {                                                                                    \
    if (!(expr)) ::hv::check_failed(#expr, __FILE__, __LINE__, fmt::format(__VA_ARGS__)); \
  } while (0)
#ifdef NDEBUG
#define HV_DCHECK(expr) \
  do {                  \
  } while (0)
#else
#define HV_DCHECK(expr) HV_CHECK(expr)
#endif
