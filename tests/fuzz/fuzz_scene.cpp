// Scene files (lib/render/scene.cpp): any TOML text either gives a scene whose cameras are
// finite (no NaN ray) and whose render settings can be made for its frames, or is refused with an
// Error(usage) naming the file, the line and the key. A colour map the scene names is looked for
// beside it: the scratch directory holds a valid one as "cmap.json" (the seeds name it).
#include <cmath>
#include <cstdlib>
#include <string>

#include "fuzz_common.h"
#include "render/scene.h"

using namespace hv;

namespace {

const char* kColormap = R"([{"Name": "Cool to Warm", "ColorSpace": "Diverging",
  "RGBPoints": [0, 0.23, 0.299, 0.754, 1, 0.706, 0.016, 0.15], "Points": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}])";

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::init_harness("scene");
  const std::string text = kColormap;
  fuzz::write_file(fuzz::scratch_dir() + "/cmap.json",
                   reinterpret_cast<const uint8_t*>(text.data()), text.size());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_clean("scene", [&] {
    const Scene scene = parse_scene(text, "fuzz.toml", fuzz::scratch_dir());
    Box3f domain;
    domain.lo = Vec3f(-1.0f, -2.0f, -0.5f);
    domain.hi = Vec3f(3.0f, 1.0f, 0.5f);
    const int64_t last = scene.frame_count > 0 ? std::min<int64_t>(scene.frame_count - 1, 1000) : 3;
    for (const int64_t frame : {int64_t(0), int64_t(1), last}) {
      const CameraView view = scene.camera_view(frame, domain);
      for (const Vec3f& v : {view.origin, view.forward, view.right, view.down, view.top_left})
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) std::abort();
      if (view.width <= 0 || view.height <= 0) std::abort();
    }
    (void)scene.render_settings(ScalarRange{-1.0f, 2.0f}, domain);
    (void)scene.render_settings(ScalarRange{0.0f, 0.0f}, domain);
  });
  return 0;
}
