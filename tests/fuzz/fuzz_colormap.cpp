// ParaView colour-map presets (lib/render/colormap.cpp): any text either gives a colour map
// whose colours and opacities lie in [0, 1] everywhere (points in [0, 1], interpolation in RGB
// or HSV between them, or through Lab and Msh with lab_to_rgb clamping), or is refused with an
// Error(usage) naming the preset and the key.
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include "fuzz_common.h"
#include "render/colormap.h"
#include "render/transfer_function.h"

using namespace hv;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::init_harness("colormap");
  return 0;
}

namespace {

void require_unit(float value) {
  if (!(value >= 0.0f && value <= 1.0f)) std::abort();  // NaN fails too
}

void probe(const ColorMap& map) {
  const float lo = map.x_min(), hi = map.x_max();
  const float xs[] = {lo,
                      hi,
                      0.5f * (lo + hi),
                      lo - 1.0f,
                      hi + 1.0f,
                      0.0f,
                      -std::numeric_limits<float>::infinity(),
                      std::numeric_limits<float>::infinity()};
  for (const float x : xs) {
    const Vec3f c = map.color_at(x);
    require_unit(c.x), require_unit(c.y), require_unit(c.z);
    require_unit(map.opacity_at(x));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_clean("colormap", [&] { probe(parse_paraview_colormap(text, "fuzz.json")); });
  fuzz::expect_clean("colormap (named)", [&] {
    const ColorMap map = parse_paraview_colormap(text, "fuzz.json", "Cool to Warm");
    probe(map);
    probe(normalized_colormap(map));
  });
  return 0;
}
