// The [cuda] tests run everywhere: without a usable GPU each one says why and passes.
#pragma once

#include <string>

#include <catch2/catch.hpp>

#include "render/gpu.h"

namespace hv::test {

inline bool have_gpu() {
  std::string why;
  if (find_gpu(&why)) return true;
  WARN("skipped: " << why);
  return false;
}

}  // namespace hv::test
