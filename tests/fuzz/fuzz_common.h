// What the libFuzzer harnesses share (tests/fuzz/fuzz_*.cpp, docs/reliability.md): a scratch
// directory of the process for inputs that must be files, the multi-file input format, and the
// rule of what counts as a finding.
//
// A finding is anything but a clean refusal: a crash, a sanitizer report (ASan, UBSan; the
// fuzz build also turns on libstdc++'s assertions), a timeout, an allocation past the limit,
// an exception that is not an hv::Error (the tools would report "error: vector::_M_range_check"
// and exit 1 instead of naming the input), or an hv::Error from HV_CHECK (an invariant the
// input should never reach: validation missed it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hv::fuzz {

// $TMPDIR/hv_fuzz_<harness>_<pid>, created once; the harness writes its inputs there.
const std::string& scratch_dir();

// Writes `size` bytes to `path` (replacing it).
void write_file(const std::string& path, const uint8_t* data, size_t size);

// A multi-file input: files one after the other, each after a line "==> NAME <==" (the
// format `head` prints), NAME a relative path of [A-Za-z0-9_.-/] without "..". Bytes before
// the first header are ignored. Writes them under `dir` (emptied first) and returns the names
// in input order; a malformed header ends the input.
std::vector<std::string> write_files(const std::string& dir, const uint8_t* data, size_t size);

// Runs `body`; returns normally when it returns or throws an hv::Error that is a refusal of
// the input, and aborts (the finding) otherwise.
void expect_clean(const char* what, void (*body)(void*), void* context);

template <typename Body>
void expect_clean(const char* what, Body&& body) {
  expect_clean(
      what, [](void* context) { (*static_cast<Body*>(context))(); }, &body);
}

// Silences logging (harnesses run millions of inputs) and names the harness for scratch_dir.
void init_harness(const char* name);

}  // namespace hv::fuzz
