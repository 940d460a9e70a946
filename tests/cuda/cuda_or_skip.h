// The [cuda] tests run everywhere: without a usable GPU each one says why and is reported as
// skipped (tests/skip.h).
#pragma once

#include <string>

#include <catch2/catch.hpp>

#include "../skip.h"
#include "render/cuda_device.h"

namespace hv::test {

inline bool have_cuda_device() {
  std::string why;
  if (find_cuda_device(&why)) return true;
  skip(why);
  return false;
}

}  // namespace hv::test
