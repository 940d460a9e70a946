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
#include "render/render_options.h"

namespace hv {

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

// The constant-step tables' default resolution (RenderSettings::step_table_size): off. Measured
// on hv-synth small (bench/NOTES.md, issue 17 second part): 128 nodes halve an unlit frame whose
// opacity covers most values, but no size up to 512 keeps the sharp transfer function of
// bench/speed_accuracy within 1 % of pixels visibly different from exact integration, and a
// table set costs 0.1 to 1 s of CPU to build.
constexpr int kDefaultStepTableSize = 0;

// How far the table's function may leave a straight line before integrate_segment cuts a
// segment there (RenderSettings::tf_tolerance): a share of each channel's largest magnitude in
// the table. Measured choice: bench/NOTES.md, issue 17 third part.
constexpr float kDefaultTfTolerance = 1e-5f;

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
  // With preintegration: nodes per side of the constant-step tables of the AMR march's steps
  // (kernels/render_params.h StepTables, one per step length the frame's patches use); 0: no
  // tables, every AMR segment integrated exactly. Measured choice: docs/rendering.md.
  int step_table_size = kDefaultStepTableSize;
  // With preintegration: segments are cut only where the table's piecewise-linear function
  // bends by more than this share of each channel's largest magnitude (find_tf_breaks); entries
  // between two cuts are taken as on the line through them. 0: cut at every entry not exactly
  // on that line.
  float tf_tolerance = kDefaultTfTolerance;
  float reference_step = 0.0f;  // world units; 0: automatic (a fifth of the finest cell)
  Vec4f background{0.0f, 0.0f, 0.0f, 0.0f};  // premultiplied linear RGBA behind the volume
};

struct FrameStats {
  uint64_t nan_samples = 0;  // samples/segments whose value was NaN or infinite (transparent)
  uint64_t steps = 0;        // integrated segments (AMR steps and tetrahedra crossed)
  uint64_t bound_hits = 0;   // walks stopped by their step bound (should stay 0)
  uint64_t bound_rays = 0;   // rays with a bound hit (hv-render warns; a ray stopped by both
                             // the peel bound and a walk's counts twice)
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
  std::vector<Vec4f> tf_entries;                   // params.tf.entries
  std::vector<int32_t> tf_breaks, tf_break_below;  // params.tf.breaks, break_below
  std::vector<int32_t> camera_tets;                // params.camera_tets
  // params.step_tables: the tables (shared with the Renderer's cache) and the patches' tables.
  std::shared_ptr<const std::vector<Vec4f>> step_table_planes;
  std::vector<int32_t> patch_table;

  PreparedFrame() = default;
  PreparedFrame(PreparedFrame&&) = default;
  PreparedFrame& operator=(PreparedFrame&&) = default;
  PreparedFrame(const PreparedFrame&) = delete;
  PreparedFrame& operator=(const PreparedFrame&) = delete;
};

// What a backend measured for the last set_step and render (zeros on the CPU).
struct DeviceTimes {
  double step_upload_ms = 0, amr_upload_ms = 0, pack_ms = 0, frame_upload_ms = 0, kernel_ms = 0,
         download_ms = 0;
  uint64_t device_bytes = 0, amr_bytes = 0;
  int32_t passes = 0;  // multi-pass per-pass: peel launches
};

// What the frame loop renders with (lib/render/frame_loop.h): the Renderer, or a test's fake.
class FrameRenderer {
 public:
  virtual ~FrameRenderer() = default;
  // `device_copy`: the step already in GPU memory (null when there is none); a CPU renderer
  // ignores it.
  virtual void set_step(const StepView& step, const StepView* device_copy) = 0;
  virtual FrameImage render(const CameraView& camera, const RenderSettings& settings) = 0;
};

// The host side of every frame, over the backend the DeviceOptions choose (lib/render/backend.h:
// the CPU pool or a CUDA device; both run kernels/ through lib/render/frame_driver.h).
class Renderer final : public FrameRenderer {
 public:
  // Throws Error(usage) for a CUDA device in a build without CUDA or a texture storage on the
  // CPU, Error(runtime) when the CUDA device cannot be used.
  explicit Renderer(const DeviceOptions& device = {});
  ~Renderer() override;
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  // Builds the per-step acceleration data (BVHs); every call rebuilds it, so call it once per
  // step. The step's buffers must outlive every render() and prepare() of it.
  // On the GPU, `device_copy` (optional) is the same step already in GPU memory (the step
  // cache's L1 copy; it must outlive the step's use): then only the AMR textures are uploaded.
  // The host view is still needed: frames are prepared on the host.
  void set_step(const StepView& step, const StepView* device_copy = nullptr) override;
  // Throws hv::Error(usage) for settings that cannot be rendered (fewer than 2 transfer-function
  // entries, tf_max <= tf_min, non-positive sampling rates, single-pass without KD-tree).
  FrameImage render(const CameraView& camera, const RenderSettings& settings) override;
  // The frame render() runs, prepared on the host (same checks and throws). Builds the
  // tetrahedron BVH on first need (reference; single-pass with several blocks; multi-pass with
  // the camera inside the near-body box). Valid until the next set_step.
  PreparedFrame prepare(const CameraView& camera, const RenderSettings& settings);

  const DeviceOptions& device() const;
  DeviceTimes device_times() const;

 private:
  struct State;
  // The frame's constant-step tables (settings.step_table_size > 0), built or taken from the
  // cache.
  void prepare_step_tables(PreparedFrame& frame, const RenderSettings& settings, float tf_min,
                           float tf_max);
  std::unique_ptr<State> state_;
};

}  // namespace hv
