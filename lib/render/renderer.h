// Renderer: the host entry point of ray casting (paper section 6.2). Holds one step's
// acceleration data (BVHs over the boundary triangles and over all tetrahedra, built once per
// step in set_step) and renders frames of it on the CPU backend with any of the three methods.
// The per-pixel work is done by the kernels/ functions that the CUDA backend launches too.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/math.h"
#include "kernels/camera.h"
#include "kernels/render_params.h"
#include "kernels/step_view.h"

namespace hv {

enum class Method {
  single_pass,  // Algorithm 2: hybrid KD-tree traversal with cell location (needs KD stage 2)
  multi_pass,   // Algorithm 3: peel the near-body boundary layers, AMR between them
  reference,    // exact point location, tiny uniform steps, no pre-integration (ground truth)
};
const char* method_name(Method method);

// Blinn-Phong shading from the field gradient (per-vertex near-body, central differences in
// the AMR), two-sided: a volume has no inside. Colour = tf_rgb * (ambient + diffuse * |n.l|)
// + specular * |n.h|^shininess.
struct Lighting {
  bool enabled = true;
  // World space, pointing from the volume toward the light; {0,0,0} means a headlight (the
  // light sits at the camera: direction = -camera forward).
  Vec3f direction{0.0f, 0.0f, 0.0f};
  float ambient = 0.3f;
  float diffuse = 0.7f;
  float specular = 0.2f;
  float shininess = 32.0f;
};

struct RenderSettings {
  Method method = Method::multi_pass;
  // N >= 2 entries evenly spaced over [tf_min, tf_max] (entry 0 at tf_min, entry N-1 at
  // tf_max), linearly interpolated between entries and clamped outside the range. Each entry is
  // (r, g, b, extinction): r, g, b the linear emitted colour, extinction the attenuation per
  // unit world length (the ray's opacity over a length L of constant value s is
  // 1 - exp(-extinction(s) * L), its premultiplied colour rgb(s) * that opacity).
  std::vector<Vec4f> transfer_function;
  float tf_min = 0.0f, tf_max = 1.0f;
  Lighting lighting;
  // AMR step sizes (paper 6.2.1): samples per voxel on the finest level and on level 0; the
  // levels between interpolate linearly.
  float fine_samples_per_voxel = 2.0f, coarse_samples_per_voxel = 10.0f;
  // true: segments are integrated exactly for the piecewise-linear transfer function resampled
  // to preintegration_table_size entries (lib/render/preintegration.h); false: one point
  // sample per segment (its midpoint), the classic post-classified ray caster.
  bool preintegration = true;
  int preintegration_table_size = 1024;
  float reference_step = 0.0f;  // world units; 0: automatic (a fifth of the finest cell)
  Vec4f background{0.0f, 0.0f, 0.0f, 0.0f};  // premultiplied linear RGBA behind the volume
};

struct FrameStats {
  uint64_t nan_samples = 0;  // samples/segments whose value was NaN or infinite (transparent)
  uint64_t steps = 0;        // integrated segments (AMR steps and tetrahedra crossed)
  uint64_t bound_hits = 0;   // walks stopped by their step bound (should stay 0)
  uint64_t rays = 0;         // rays cast
  int32_t max_layers = 0;    // multi-pass: the most boundary layers one ray peeled
  double ms = 0.0;           // wall time of render()
};

struct FrameImage {
  int width = 0, height = 0;
  std::vector<Vec4f> rgba;   // premultiplied linear RGBA, row-major, row 0 at the top
  std::vector<float> depth;  // view-space depth (along the camera's forward axis) where the
                             // accumulated opacity first reaches 0.5; +infinity where it never does
  FrameStats stats;
};

// One frame ready for a backend: the POD parameters every per-pixel kernel reads and the host
// buffers of this frame their spans point into. The step's own buffers and the per-step BVHs
// (params.boundary_bvh, tet_bvh and their items) belong to the caller and the Renderer. A GPU
// backend uploads all of them and repoints the spans; kernels/multi_pass.h has the per-pass
// entry points. Move-only: the spans point into the vectors.
struct PreparedFrame {
  RenderParams params;
  Method method = Method::multi_pass;
  std::vector<Vec4f> tf_entries;     // params.tf.entries
  std::vector<int32_t> camera_tets;  // params.camera_tets

  PreparedFrame() = default;
  PreparedFrame(PreparedFrame&&) = default;
  PreparedFrame& operator=(PreparedFrame&&) = default;
  PreparedFrame(const PreparedFrame&) = delete;
  PreparedFrame& operator=(const PreparedFrame&) = delete;
};

// The GPU backend's choices (lib/render/cuda/cuda_backend.h): AMR storage linear | texture | packed,
// multi-pass launch per-pass | one-kernel.
struct GpuOptions {
  std::string amr_storage = "texture";
  std::string multi_pass_launch = "per-pass";
};

class Renderer {
 public:
  Renderer();
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  // Builds the per-step acceleration data (BVHs); every call rebuilds it, so call it once per
  // step. The step's buffers must outlive every render() and prepare() of it.
  // With the CUDA backend, `device_copy` (optional) is the same step already in GPU memory (the
  // step cache's L1 copy; it must outlive the step's use): then only the AMR storage is
  // uploaded. The host view is still needed: frames are prepared on the host.
  void set_step(const StepView& step, const StepView* device_copy = nullptr);
  // Throws hv::Error(usage) for settings that cannot be rendered (fewer than 2 transfer-function
  // entries, tf_max <= tf_min, non-positive sampling rates, single-pass without KD-tree).
  FrameImage render(const CameraView& camera, const RenderSettings& settings);
  // The frame render() runs on the CPU, for another backend (same checks and throws). Builds
  // the tetrahedron BVH on first need (reference; single-pass with several blocks; multi-pass
  // with the camera inside the near-body box). Valid until the next set_step.
  PreparedFrame prepare(const CameraView& camera, const RenderSettings& settings);

  // Moves the per-pixel work to the GPU for the following set_step/render calls (the same
  // kernels/ functions). Throws Error(usage) in a build without CUDA, Error(runtime) without a
  // usable device. The step set before is uploaded again.
  void use_cuda(const GpuOptions& options = {});
  bool uses_cuda() const;
  // GPU timings of the last set_step / render, as JSON-ready numbers (empty on the CPU).
  struct GpuTimes {
    double step_upload_ms = 0, amr_upload_ms = 0, pack_ms = 0, frame_upload_ms = 0, kernel_ms = 0,
           download_ms = 0;
    uint64_t device_bytes = 0, amr_bytes = 0;
    int32_t passes = 0;
  };
  GpuTimes gpu_times() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace hv
