// Single-pass and multi-pass against the reference on hv-synth's `tiny` turbine (one step,
// written, preprocessed and read back through the store): the end-to-end accuracy check.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "render_fixtures.h"
#include "store/store_reader.h"

using namespace hv;
namespace fs = std::filesystem;

namespace {

std::string bin_dir() {
  const char* env = std::getenv("HV_BIN_DIR");
  return env ? env : std::string(HV_TEST_BINARY_DIR) + "/bin";
}

int run(const std::string& command) {
  return std::system((command + " -q").c_str());
}

}  // namespace

TEST_CASE("tiny synthetic turbine: single-pass and multi-pass against the reference",
          "[render][tiny]") {
  const fs::path dir = fs::path(HV_TEST_BINARY_DIR) / "test_out" / "render_tiny";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string series = (dir / "series").string(), store = (dir / "run.hvs").string();
  REQUIRE(run(bin_dir() + "/hv-synth --size tiny --steps 1 --seam-mismatch 0.3 -o " + series) == 0);
  REQUIRE(run(bin_dir() + "/hv-preprocess " + series + "/series.pvd -o " + store) == 0);
  const StoreReader reader = StoreReader::open(store);
  const StepArrays step = unpack(reader.read_step(0, StepNeeds{"vorticity_magnitude", true, true}));
  REQUIRE(!step.tets.empty());
  REQUIRE(!step.patches.empty());
  REQUIRE(step.block_count > 1);
  Renderer renderer;
  renderer.set_step(step.view());
  const Vec3f center = step.domain.center(), size = step.domain.size();
  const CameraView cam =
      make_camera_view(center + Vec3f{1.3f * size.x, -1.0f * size.y, 0.6f * size.z}, center,
                       {0, 0, 1}, 35.0f, 40, 40);
  auto settings = [&](Method method) {
    const float lo = step.value_min, hi = step.value_max > lo ? step.value_max : lo + 1.0f;
    // Extinction of a few per domain diagonal: the image is neither empty nor opaque.
    const float scale = 3.0f / length(size);
    RenderSettings s = test::settings_for(method, lo, hi, 8, [&](float v) {
      const float x = (v - lo) / (hi - lo);
      return Vec4f{x, 0.2f + 0.6f * x * (1 - x), 1 - x, scale * (0.2f + 6.0f * x)};
    });
    s.lighting.enabled = true;
    return s;
  };
  const FrameImage reference = renderer.render(cam, settings(Method::reference));
  const FrameImage multi = renderer.render(cam, settings(Method::multi_pass));
  const FrameImage single = renderer.render(cam, settings(Method::single_pass));
  double coverage = 0.0;
  for (const Vec4f& p : reference.rgba) coverage += p.w;
  coverage /= double(reference.rgba.size());
  const double psnr_multi = test::psnr(multi, reference),
               psnr_single = test::psnr(single, reference);
  WARN("tiny turbine, 40x40, coverage " << coverage << ": PSNR vs reference multi-pass "
                                        << psnr_multi << " dB, single-pass " << psnr_single
                                        << " dB; layers <= " << multi.stats.max_layers);
  // The near-body grid matters in this image: without it the error is far larger.
  StepArrays off_body = step;
  off_body.vertices.clear();
  off_body.tets.clear();
  off_body.neighbors.clear();
  off_body.tet_block.clear();
  off_body.vertex_values.clear();
  off_body.vertex_gradients.clear();
  off_body.boundary.clear();
  off_body.block_count = 0;
  for (KdNode& node : off_body.kd_nodes) {
    if (node.is_leaf()) node.child_or_tet = -1;
  }
  Renderer amr_only;
  amr_only.set_step(off_body.view());
  const double psnr_amr_only =
      test::psnr(amr_only.render(cam, settings(Method::multi_pass)), reference);
  WARN("without the near-body grid: PSNR " << psnr_amr_only << " dB");
  CHECK(psnr_amr_only < psnr_multi - 10.0);
  CHECK(coverage > 0.1);
  CHECK(coverage < 0.95);
  // Thresholds: PSNR 35 dB (RMSE 0.018 over linear RGBA) for both methods.
  CHECK(psnr_multi > 35.0);
  CHECK(psnr_single > 35.0);
  for (const FrameImage* image : {&reference, &multi, &single}) {
    CHECK(test::all_finite(*image));
    CHECK(image->stats.bound_hits == 0);
    CHECK(image->stats.nan_samples == 0);
  }
}
