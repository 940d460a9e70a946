#include "render/renderer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "kernels/amr_sample.h"
#include "kernels/bvh.h"
#include "render/backend.h"
#include "render/bvh_build.h"
#include "render/preintegration.h"

namespace hv {

namespace {

// The one place that chooses a backend.
std::unique_ptr<Backend> make_backend(const DeviceOptions& device) {
  switch (device.device) {
    case Device::cpu:
      return make_cpu_backend(device);
    case Device::cuda:
      return make_cuda_backend(device);
  }
  fail(ExitCode::usage, "unknown device");
}

// What set_step derives from a step, rebuilt for each step.
struct StepState {
  StepView step;
  bool has_step = false;
  Bvh boundary_bvh;
  Bvh tet_bvh;  // built on first need (reference, several blocks, a camera inside the grid)
  std::vector<uint8_t> tet_contested;  // with several blocks (kernels/block_select.h)
  bool tet_bvh_built = false;
  Box3f near_body_box;
  bool kd_has_start_tets = false;
  int32_t max_level = 0;
  float finest_spacing = 0.0f;  // smallest AMR sample spacing, 0 without AMR
  float typical_edge = 0.0f;    // median tetrahedron edge length, 0 without tetrahedra
  int32_t max_walk_steps = 1 << 16;
  AmrRange amr_range{0.0f, 0.0f};  // finite AMR sample values' range (amr_range_known)
  bool amr_range_known = false;
};

// The constant-step tables of the last frame, kept while the transfer function, the shading
// switch, the resolution and the step lengths stay (a movie builds them once).
struct StepTableCache {
  std::vector<Vec4f> tf_entries;
  float tf_min = 0, tf_max = 0, lo = 0, hi = 0, tf_tolerance = 0;
  int size = 0;
  bool lit = false;
  std::vector<float> steps;
  std::shared_ptr<const std::vector<Vec4f>> planes;
  uint64_t generation = 0;

  bool same(const StepTableCache& o) const {
    return tf_entries == o.tf_entries && tf_min == o.tf_min && tf_max == o.tf_max && lo == o.lo &&
           hi == o.hi && tf_tolerance == o.tf_tolerance && size == o.size && lit == o.lit &&
           steps == o.steps;
  }
};

// The range of the step's finite AMR values: from the bricks' ranges where the store has them.
AmrRange amr_value_range(const StepView& step) {
  float lo = INFINITY, hi = -INFINITY;
  auto add = [&](float v) {
    if (std::isfinite(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  };
  if (!step.brick_ranges.empty()) {
    for (const AmrRange& r : step.brick_ranges) {
      add(r.lo);
      add(r.hi);
    }
  } else {
    for (float v : step.amr_values) add(v);
  }
  return lo <= hi ? AmrRange{lo, hi} : AmrRange{0.0f, 0.0f};
}

}  // namespace

struct Renderer::State {
  DeviceOptions device;
  std::unique_ptr<Backend> backend;  // kept across steps
  StepState step;
  StepTableCache step_tables;  // kept across steps
};

Renderer::Renderer(const DeviceOptions& device) : state_(std::make_unique<State>()) {
  state_->device = device;
  state_->backend = make_backend(device);
}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

void Renderer::set_step(const StepView& step, const StepView* device_copy) {
  state_->step = StepState{};
  StepState& s = state_->step;
  state_->backend->set_step(step, device_copy);
  s.step = step;
  s.has_step = true;
  HV_CHECK(step.neighbors.size() == step.tets.size());
  HV_CHECK(step.vertex_values.size() == step.vertices.size());
  HV_CHECK(step.vertex_gradients.empty() || step.vertex_gradients.size() == step.vertices.size());
  for (const Vec3f& v : step.vertices) s.near_body_box.extend(v);
  s.boundary_bvh = build_boundary_bvh(step);
  for (const KdNode& node : step.kd_nodes) {
    if (node.is_leaf() && node.child_or_tet >= 0) {
      HV_CHECK_MSG(uint64_t(node.child_or_tet) < step.tets.size(),
                   "KD leaf start tetrahedron {} out of range", node.child_or_tet);
      s.kd_has_start_tets = true;
    }
  }
  for (const AmrPatchView& patch : step.patches) {
    s.max_level = std::max(s.max_level, patch.level);
    const float h = std::min({patch.spacing.x, patch.spacing.y, patch.spacing.z});
    if (s.finest_spacing == 0.0f || h < s.finest_spacing) s.finest_spacing = h;
  }
  if (!step.tets.empty()) {
    // Median edge length over an even sample of up to 4096 tetrahedra.
    std::vector<float> edges;
    const uint64_t stride = std::max<uint64_t>(1, step.tets.size() / 4096);
    for (uint64_t i = 0; i < step.tets.size(); i += stride) {
      const Tet& t = step.tets[i];
      for (int a = 0; a < 4; ++a) {
        for (int b = a + 1; b < 4; ++b) {
          edges.push_back(length(step.vertices[t.v[a]] - step.vertices[t.v[b]]));
        }
      }
    }
    std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
    s.typical_edge = edges[edges.size() / 2];
  }
  const uint64_t bound = 2 * step.tets.size() + 64;
  s.max_walk_steps = static_cast<int32_t>(std::clamp<uint64_t>(bound, 1 << 16, 1 << 30));
}

FrameImage Renderer::render(const CameraView& camera, const RenderSettings& settings) {
  const auto start = std::chrono::steady_clock::now();
  const PreparedFrame frame = prepare(camera, settings);
  FrameImage image;
  state_->backend->render(frame.params, frame.method, image);
  image.stats.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return image;
}

PreparedFrame Renderer::prepare(const CameraView& camera, const RenderSettings& settings) {
  StepState& s = state_->step;
  HV_CHECK_MSG(s.has_step, "Renderer::render before set_step");
  if (camera.width <= 0 || camera.height <= 0) {
    fail(ExitCode::usage, "image size {}x{}: must be positive", camera.width, camera.height);
  }
  if (!(settings.fine_samples_per_voxel > 0.0f) || !(settings.coarse_samples_per_voxel > 0.0f)) {
    fail(ExitCode::usage, "sampling: samples per voxel must be positive (fine {}, coarse {})",
         settings.fine_samples_per_voxel, settings.coarse_samples_per_voxel);
  }
  if (!(settings.reference_step >= 0.0f) || !std::isfinite(settings.reference_step)) {
    fail(ExitCode::usage, "reference_step: {} is negative or not finite", settings.reference_step);
  }
  const StepView& step = s.step;
  if (settings.method != Method::reference && step.has_amr() && step.kd_nodes.empty()) {
    fail(ExitCode::invalid_input, "step has {} AMR patches but no KD-tree", step.patches.size());
  }
  if (settings.method == Method::single_pass && step.has_near_body() && !s.kd_has_start_tets) {
    fail(ExitCode::usage,
         "method single: the step's KD-tree has no stage 2 (no leaf has a start tetrahedron); "
         "preprocess with the KD stage 2 or use method multi");
  }
  PreparedFrame frame;
  frame.method = settings.method;
  TfTable table = prepare_tf_table(settings);
  frame.tf_entries = std::move(table.entries);
  table.entries.clear();
  RenderParams& params = frame.params;
  params.step = step;
  params.camera = camera;
  if (!(settings.tf_tolerance >= 0.0f && settings.tf_tolerance <= 0.1f)) {
    fail(ExitCode::usage, "tf_tolerance: {} is outside [0, 0.1]", settings.tf_tolerance);
  }
  TfBreaks breaks = find_tf_breaks(frame.tf_entries, settings.tf_tolerance);
  frame.tf_breaks = std::move(breaks.breaks);
  frame.tf_break_below = std::move(breaks.below);
  params.tf = make_tf_view(frame.tf_entries, table.tf_min, table.tf_max, make_span(frame.tf_breaks),
                           make_span(frame.tf_break_below));
  params.preintegration = settings.preintegration ? 1 : 0;
  params.background = settings.background;
  const Lighting& light = settings.lighting;
  // Without vertex gradients the near-body grid shades as flat (shade_terms), the AMR as usual.
  params.shade.enabled = light.enabled ? 1 : 0;
  Vec3f dir = normalize(light.direction);
  if (length(dir) == 0.0f) dir = -camera.forward;
  params.shade.light_dir = dir;
  params.shade.ambient = light.ambient;
  params.shade.diffuse = light.diffuse;
  params.shade.specular = light.specular;
  params.shade.shininess = light.shininess;
  params.boundary_bvh = make_span(s.boundary_bvh.nodes);
  params.boundary_items = make_span(s.boundary_bvh.items);
  params.coarse_samples_per_voxel = settings.coarse_samples_per_voxel;
  params.fine_samples_per_voxel = settings.fine_samples_per_voxel;
  params.max_level = s.max_level;
  params.max_walk_steps = s.max_walk_steps;
  if (settings.step_table_size < 0 || settings.step_table_size == 1) {
    fail(ExitCode::usage, "step_table_size: {} is neither 0 (off) nor 2 or more",
         settings.step_table_size);
  }
  if (settings.preintegration && settings.step_table_size > 0 && step.has_amr()) {
    prepare_step_tables(frame, settings, table.tf_min, table.tf_max);
  }

  // Probe step for near-body leaves without AMR, and the automatic reference step.
  float cell = 0.0f;
  if (s.finest_spacing > 0.0f) cell = s.finest_spacing;
  if (s.typical_edge > 0.0f) cell = cell > 0.0f ? std::min(cell, s.typical_edge) : s.typical_edge;
  if (!(cell > 0.0f)) {
    const Vec3f size = step.domain.empty() ? Vec3f{1, 1, 1} : step.domain.size();
    cell = std::max({size.x, size.y, size.z, 1e-30f}) / 256.0f;
  }
  params.empty_step = s.typical_edge > 0.0f ? 0.25f * s.typical_edge : cell;
  params.reference_step = settings.reference_step > 0.0f ? settings.reference_step : 0.2f * cell;

  std::vector<int32_t>& camera_tets = frame.camera_tets;
  const bool needs_tet_bvh =
      settings.method == Method::reference || step.block_count > 1 ||
      (settings.method == Method::multi_pass && s.near_body_box.contains(camera.origin));
  if (needs_tet_bvh && step.has_near_body() && !s.tet_bvh_built) {
    s.tet_bvh = build_tet_bvh(step);
    s.tet_contested = contested_tets(step, s.tet_bvh);
    s.tet_bvh_built = true;
  }
  params.tet_bvh = make_span(s.tet_bvh.nodes);
  params.tet_items = make_span(s.tet_bvh.items);
  params.tet_contested = make_span(s.tet_contested);
  if (settings.method == Method::multi_pass && s.tet_bvh_built &&
      s.near_body_box.contains(camera.origin)) {
    const int32_t blocks = std::max<int32_t>(step.block_count, 1);
    for (int32_t b = 0; b < blocks; ++b) {
      const int32_t tet = locate_tet_exact(params, camera.origin, step.tet_block.empty() ? -1 : b);
      if (tet >= 0) camera_tets.push_back(tet);
      if (step.tet_block.empty()) break;
    }
  }
  params.camera_tets = make_span(camera_tets);
  return frame;
}

void Renderer::prepare_step_tables(PreparedFrame& frame, const RenderSettings& settings,
                                   float tf_min, float tf_max) {
  StepState& s = state_->step;
  RenderParams& params = frame.params;
  if (!s.amr_range_known) {
    s.amr_range = amr_value_range(s.step);
    s.amr_range_known = true;
  }
  StepTableCache want;
  want.tf_entries = frame.tf_entries;
  want.tf_min = tf_min;
  want.tf_max = tf_max;
  want.tf_tolerance = settings.tf_tolerance;
  // The tables span the transfer function's range and the AMR values' (a segment with an end
  // outside them is integrated exactly).
  want.lo = std::min(tf_min, s.amr_range.lo);
  want.hi = std::max(tf_max, s.amr_range.hi);
  want.size = settings.step_table_size;
  want.lit = params.shade.enabled != 0;
  // One table per distinct step length (in practice one per level), in the march's arithmetic.
  frame.patch_table.resize(s.step.patches.size());
  for (size_t i = 0; i < s.step.patches.size(); ++i) {
    const float dt = amr_step(params, s.step.patches[i]);
    auto it = std::find(want.steps.begin(), want.steps.end(), dt);
    if (it == want.steps.end()) it = want.steps.insert(want.steps.end(), dt);
    frame.patch_table[i] = static_cast<int32_t>(it - want.steps.begin());
  }
  StepTableCache& cache = state_->step_tables;
  if (!cache.planes || !cache.same(want)) {
    static std::atomic<uint64_t> generations{0};
    const int planes = want.lit ? 2 : 1;
    const uint64_t per_table = uint64_t(planes) * uint64_t(want.size) * uint64_t(want.size);
    auto built = std::make_shared<std::vector<Vec4f>>(per_table * want.steps.size());
    for (size_t t = 0; t < want.steps.size(); ++t) {
      build_step_table(params.tf, want.lo, want.hi, want.size, want.steps[t], want.lit,
                       built->data() + t * per_table);
    }
    want.planes = std::move(built);
    want.generation = ++generations;
    cache = std::move(want);
  }
  frame.step_table_planes = cache.planes;
  StepTables& st = params.step_tables;
  st.planes = make_span(*cache.planes);
  st.patch_table = make_span(frame.patch_table);
  st.size = cache.size;
  st.planes_per_table = cache.lit ? 2 : 1;
  st.lo = cache.lo;
  st.scale = static_cast<float>(cache.size - 1) / (cache.hi - cache.lo);
  st.generation = cache.generation;
}

const DeviceOptions& Renderer::device() const {
  return state_->device;
}

DeviceTimes Renderer::device_times() const {
  return state_->backend->times();
}

}  // namespace hv
