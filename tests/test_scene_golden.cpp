// Golden images: the whole user-facing path (a scene file's text -> RenderSettings and camera
// -> frame loop -> CPU renderer -> EXR on disk) on the small deterministic hybrid step of
// tests/render_fixtures.h, compared with frozen renders in tests/golden/.
//
// Tolerances: per pixel, no channel may differ by more than 0.03 (linear, premultiplied) in
// more than 0.5% of the pixels, and the RMSE over all channels must stay below 0.004. Half
// floats alone differ by at most 2^-11 relative; the margin is for legitimate float
// reordering between compilers and thread counts, well below any visible change. On failure
// the actual image and a diff (|difference| x 10, as PNG) are written beside the test output.
// HV_UPDATE_GOLDEN=1 rewrites the goldens (review them before committing).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "image/image_output.h"
#include "render/frame_loop.h"
#include "render/scene.h"
#include "render_fixtures.h"

using namespace hv;
namespace fs = std::filesystem;

namespace {

const fs::path kGoldenDir = fs::path(HV_SOURCE_DIR) / "tests" / "golden";

// The scene text that shows the fixture step whole: the AMR box, the two overlapping blocks.
const char* kSceneText = R"(
[image]
size = [64, 64]
background = [0.0, 0.0, 0.0, 0.0]
[camera]
position = [14, -11, 12]
focal_point = [1.5, 1.5, 1.5]
up = [0, 0, 1]
view_angle = 40
[transfer_function]
colormap = "colormaps/cool_to_warm.json"
opacity = [[0.0, 0.0], [0.45, 0.02], [1.0, 0.5]]
range = [0.1, 0.9]
unit_distance = 1.0
table_entries = 256
[lighting]
direction = [0.4, -0.3, 0.85]
)";

struct Comparison {
  double rmse = 0.0;
  double bad_fraction = 0.0;  // pixels with a channel beyond the per-pixel tolerance
  float max_diff = 0.0f;
};

Comparison compare(const LoadedImage& actual, const LoadedImage& golden, float pixel_tolerance) {
  Comparison c;
  const size_t pixels = static_cast<size_t>(actual.width) * actual.height;
  double sum = 0.0;
  size_t bad = 0;
  for (size_t p = 0; p < pixels; ++p) {
    bool pixel_bad = false;
    for (int ch = 0; ch < 4; ++ch) {
      const float d = std::fabs(actual.pixels[p * actual.channels + ch] -
                                golden.pixels[p * golden.channels + ch]);
      sum += double(d) * d;
      c.max_diff = std::max(c.max_diff, d);
      pixel_bad = pixel_bad || d > pixel_tolerance;
    }
    bad += pixel_bad ? 1 : 0;
  }
  c.rmse = std::sqrt(sum / double(pixels * 4));
  c.bad_fraction = double(bad) / double(pixels);
  return c;
}

void write_diff(const LoadedImage& actual, const LoadedImage& golden, const std::string& path) {
  std::vector<uint8_t> rgba(static_cast<size_t>(actual.width) * actual.height * 4);
  for (size_t p = 0; p < rgba.size() / 4; ++p) {
    for (int ch = 0; ch < 3; ++ch) {
      const float d = std::fabs(actual.pixels[p * actual.channels + ch] -
                                golden.pixels[p * golden.channels + ch]);
      rgba[p * 4 + ch] = static_cast<uint8_t>(std::min(255.0f, d * 10.0f * 255.0f));
    }
    rgba[p * 4 + 3] = 255;
  }
  write_png_rgba8(path, actual.width, actual.height, rgba);
}

// Renders the fixture through the frame loop with `method` and checks it against the golden.
void check_golden(const std::string& name, Method method) {
  Scene scene = parse_scene(kSceneText, "golden.toml", std::string(HV_SOURCE_DIR) + "/configs");
  scene.method = method;
  const StepArrays fixture = test::hybrid_fixture();
  DirectStepSource source([&](int64_t, uint64_t&) { return pack(fixture); });
  std::unique_ptr<FrameRenderer> renderer = std::make_unique<Renderer>();

  const fs::path out = fs::path(HV_TEST_BINARY_DIR) / "test_out" / "golden";
  fs::create_directories(out);
  FrameLoopOptions options;
  options.output_pattern = (out / (name + ".%d.exr")).string();
  options.force = true;
  options.schedule = {0};
  options.domain = fixture.domain;
  options.progress = "never";
  const FrameLoopResult result = run_frame_loop(scene, options, source, *renderer);
  REQUIRE(result.rendered == 1);
  CHECK(result.frames[0].render_stats.nan_samples == 0);
  CHECK(result.frames[0].render_stats.bound_hits == 0);
  const std::string actual_path = format_frame_path(options.output_pattern, 0);
  const LoadedImage actual = read_image(actual_path);

  const fs::path golden_path = kGoldenDir / (name + ".exr");
  const char* update = std::getenv("HV_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    fs::create_directories(kGoldenDir);
    fs::copy_file(actual_path, golden_path, fs::copy_options::overwrite_existing);
    WARN("rewrote golden " << golden_path.string());
    return;
  }
  if (!fs::exists(golden_path))
    FAIL("no golden " << golden_path.string() << " (HV_UPDATE_GOLDEN=1 makes it)");
  const LoadedImage golden = read_image(golden_path.string());
  REQUIRE(golden.width == actual.width);
  REQUIRE(golden.height == actual.height);
  REQUIRE(golden.channels >= 4);

  // The image shows something: a golden of an empty frame would prove nothing.
  double coverage = 0.0;
  for (size_t p = 0; p < golden.pixels.size() / golden.channels; ++p)
    coverage += golden.pixels[p * golden.channels + 3];
  CHECK(coverage / double(golden.width * golden.height) > 0.05);

  const Comparison c = compare(actual, golden, 0.03f);
  INFO(name << ": RMSE " << c.rmse << ", " << 100.0 * c.bad_fraction
            << "% pixels beyond 0.03, max |diff| " << c.max_diff);
  const bool ok = c.rmse < 0.004 && c.bad_fraction <= 0.005;
  if (!ok) {
    const std::string diff_path = (out / (name + ".diff.png")).string();
    write_diff(actual, golden, diff_path);
    FAIL_CHECK("golden mismatch: actual " << actual_path << ", diff " << diff_path);
  }
  CHECK(c.rmse < 0.004);
  CHECK(c.bad_fraction <= 0.005);
}

}  // namespace

TEST_CASE("golden image: multi-pass through the scene and the frame loop", "[scene][golden]") {
  check_golden("hybrid_multi_64", Method::multi_pass);
}

TEST_CASE("golden image: single-pass through the scene and the frame loop", "[scene][golden]") {
  check_golden("hybrid_single_64", Method::single_pass);
}

TEST_CASE("the golden comparison catches a changed image", "[scene][golden]") {
  LoadedImage a;
  a.width = 10;
  a.height = 10;
  a.channels = 4;
  a.pixels.assign(400, 0.5f);
  LoadedImage b = a;
  CHECK(compare(a, b, 0.03f).rmse == 0.0);
  b.pixels[4 * 7 + 1] = 0.6f;  // one pixel off by 0.1: 1% of the pixels
  const Comparison one = compare(a, b, 0.03f);
  CHECK(one.bad_fraction == Approx(0.01));
  CHECK(one.max_diff == Approx(0.1f));
  CHECK(one.rmse == Approx(0.1 / std::sqrt(400.0)));
  for (float& v : b.pixels) v += 0.005f;  // a uniform shift below the per-pixel tolerance
  CHECK(compare(a, b, 0.03f).rmse ==
        Approx(std::sqrt((0.105 * 0.105 + 399 * 0.005 * 0.005) / 400)).epsilon(1e-3));
}
