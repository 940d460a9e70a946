// preprocess_step: one imported step to a StepProduct (no file access, no VTK), so drivers
// that make steps in memory (benchmarks on GPU machines) link it without the importer.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>

#include <spdlog/spdlog.h>

#include "amr/patch_samples.h"
#include "core/error.h"
#include "core/parallel.h"
#include "kdtree/kd_build.h"
#include "mesh/cell_to_point.h"
#include "mesh/connectivity.h"
#include "mesh/gradients.h"
#include "mesh/tetrahedralize.h"
#include "preprocess/preprocess.h"
#include "store/store_delta.h"
#include "store/store_sections.h"

namespace hv {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

template <typename T>
std::vector<T> permuted(const std::vector<T>& values, const std::vector<uint32_t>& order) {
  std::vector<T> out;
  out.reserve(order.size());
  for (uint32_t i : order) out.push_back(values[i]);
  return out;
}

bool is_identity(const std::vector<uint32_t>& order) {
  for (size_t i = 0; i < order.size(); ++i)
    if (order[i] != i) return false;
  return true;
}

// Per-block work of a step, kept between the stages.
struct BlockWork {
  TetBlock tets;
  std::vector<int64_t> base_of;  // per tet, the equal base tet or -1 (empty: no base to use)
  std::vector<std::vector<float>> values;  // per variable, per vertex (Steiner points included)
  VertexAdjacency own_adjacency;
  const VertexAdjacency* adjacency = &own_adjacency;  // own, or the base's when the tets are
  GradientStats gradient_stats;
  uint64_t cell_to_point_arrays = 0;
};

}  // namespace

void StageTimes::add(const StageTimes& o) {
  import_s += o.import_s;
  cell_to_point_s += o.cell_to_point_s;
  tetrahedralize_s += o.tetrahedralize_s;
  connectivity_s += o.connectivity_s;
  rigid_s += o.rigid_s;
  gradients_s += o.gradients_s;
  amr_s += o.amr_s;
  kd_s += o.kd_s;
  write_s += o.write_s;
}

double StageTimes::total() const {
  return import_s + cell_to_point_s + tetrahedralize_s + connectivity_s + rigid_s + gradients_s +
         amr_s + kd_s + write_s;
}
StepProduct preprocess_step(const HybridStep& step, const StepSettings& settings,
                            const StepProduct* base, const std::string& where, StageTimes* times,
                            BaseReuse* reuse) {
  StageTimes local;
  const size_t block_count = step.blocks.size();
  const size_t variable_count = settings.variables.size();
  if (base != nullptr && base->blocks.size() != block_count) {
    fail(ExitCode::invalid_input, "{}: {} near-body blocks where step 0 has {}", where, block_count,
         base->blocks.size());
  }
  StepProduct product;
  product.source_index = step.index;
  product.time = step.time;
  product.blocks.resize(block_count);
  product.variables.resize(variable_count);
  std::vector<BlockWork> work(block_count);

  // Tetrahedralize, then the canonical tet order against the base.
  auto start = Clock::now();
  parallel_for(0, int64_t(block_count), [&](int64_t b) {
    const NearBodyBlock& block = step.blocks[b];
    BlockWork& w = work[b];
    try {
      w.tets = tetrahedralize(block, {settings.strict_cells});
    } catch (const Error& e) {
      throw Error(e.code(), fmt::format("{}: {}", where, e.what()));
    }
    if (base != nullptr && base->blocks[b].positions.size() == w.tets.points.size()) {
      CanonicalTetOrder canonical = canonical_tet_order(base->blocks[b].tets, w.tets.tets);
      if (!is_identity(canonical.order)) {
        w.tets.tets = permuted(w.tets.tets, canonical.order);
        w.tets.tet_cell = permuted(w.tets.tet_cell, canonical.order);
      }
      w.base_of = std::move(canonical.base_of);
    }
    StepBlock& out = product.blocks[b];
    out.name = block.name;
    out.source_point_count = w.tets.source_point_count;
    for (uint8_t type : block.cell_types) out.cell_type_counts[type & 15u] += 1;
    out.warped = w.tets.warped;
    // Said once per series: at step 0, and at a later step only where it differs.
    if (out.warped.any()) {
      const bool news = base == nullptr || !base->blocks[b].warped.same_cells(out.warped);
      spdlog::log(news ? spdlog::level::warn : spdlog::level::debug, "{}: block '{}': {}", where,
                  block.name, describe_warped_cells(out.warped));
    }
  });
  local.tetrahedralize_s = seconds_since(start);

  // Vertex values: point data as is, cell data moved to the vertices (volume-weighted).
  start = Clock::now();
  for (BlockWork& w : work) w.values.assign(variable_count, {});
  std::vector<std::vector<uint8_t>> moved(block_count, std::vector<uint8_t>(variable_count, 0));
  parallel_for(0, int64_t(block_count * variable_count), [&](int64_t i) {
    const size_t b = size_t(i) / variable_count, v = size_t(i) % variable_count;
    const NearBodyBlock& block = step.blocks[b];
    const PreprocessVariable& var = settings.variables[v];
    BlockWork& w = work[b];
    if (!var.in_blocks) {
      w.values[v].assign(w.tets.points.size(), std::numeric_limits<float>::quiet_NaN());
      return;
    }
    const DataArray* array = find_array(block.arrays, var.name);
    if (array == nullptr) {
      fail(ExitCode::invalid_input, "{}: block '{}' has no array '{}'", where, block.name,
           var.name);
    }
    if (array->components != 1) {
      fail(ExitCode::invalid_input,
           "{}: block '{}' array '{}' has {} components (a scalar is "
           "needed; see --magnitudes)",
           where, block.name, var.name, array->components);
    }
    std::vector<float> point_values;
    if (array->association == Association::cell) {
      point_values = cell_to_point(block, *array);
      moved[b][v] = 1;
    } else {
      point_values = array->values;
    }
    w.values[v] = extend_to_steiner_points(w.tets, block, point_values);
  });
  for (size_t b = 0; b < block_count; ++b) {
    for (uint8_t m : moved[b]) work[b].cell_to_point_arrays += m;
  }
  local.cell_to_point_s = seconds_since(start);

  // Connectivity and boundary, the boundary in canonical order too. Against a base, only the
  // faces that changed are matched (the result is the same as a full build).
  start = Clock::now();
  parallel_for(0, int64_t(block_count), [&](int64_t b) {
    BlockWork& w = work[b];
    StepBlock& out = product.blocks[b];
    const std::string block_where = fmt::format("{}, block '{}'", where, out.name);
    if (w.base_of.empty()) {
      out.neighbors = build_connectivity(w.tets.tets, w.tets.points.size(), block_where);
    } else {
      out.neighbors = update_connectivity(w.tets.tets, w.tets.points.size(),
                                          base->blocks[b].neighbors, w.base_of, block_where);
    }
    out.boundary = boundary_triangles(w.tets.tets, out.neighbors);
    if (!w.base_of.empty()) {
      out.boundary = permuted(out.boundary,
                              canonical_boundary_order(base->blocks[b], w.base_of, out.boundary));
    }
    out.tets = std::move(w.tets.tets);  // the blocks' tets from here on
  });
  local.connectivity_s = seconds_since(start);

  // Positions: the base's when unchanged, the transformed base when the block moved rigidly.
  start = Clock::now();
  parallel_for(0, int64_t(block_count), [&](int64_t b) {
    const std::vector<Vec3d>& points = work[b].tets.points;
    StepBlock& out = product.blocks[b];
    out.declared_motion = step.blocks[b].motion;
    out.positions.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) out.positions[i] = Vec3f(points[i]);
    out.position_mode = PositionMode::explicit_positions;
    if (base == nullptr || base->blocks[b].positions.size() != points.size()) return;
    const StepBlock& reference = base->blocks[b];
    if (reference.positions == out.positions) {
      out.position_mode = PositionMode::same;
      return;
    }
    const double tolerance = rigid_tolerance(points, settings.rigid_relative_tolerance);
    // A motion the input declares is taken as given (relative to the base's), as long as the
    // points follow it; otherwise the fit decides, as for any other input.
    if (out.declared_motion && reference.declared_motion &&
        out.declared_motion->reference == reference.declared_motion->reference) {
      const RigidTransform declared =
          relative_motion(*reference.declared_motion, *out.declared_motion);
      std::vector<Vec3f> moved = apply_rigid(declared, reference.positions);
      double residual = 0;
      for (size_t i = 0; i < points.size(); ++i)
        residual = std::max(residual, length(Vec3d(moved[i]) - points[i]));
      if (residual <= tolerance) {
        out.positions = std::move(moved);
        out.position_mode = PositionMode::rigid;
        out.transform = declared;
        out.rigid_residual = residual;
        return;
      }
      spdlog::debug("{}: block '{}' is {} from its declared motion; fitting one instead", where,
                    out.name, residual);
    }
    const RigidFit fit = fit_rigid(reference.positions, points);
    if (fit.residual <= tolerance) {
      out.positions = apply_rigid(fit.transform, reference.positions);
      out.position_mode = PositionMode::rigid;
      out.transform = fit.transform;
      out.rigid_residual = fit.residual;
    }
  });
  local.rigid_s = seconds_since(start);

  // Gradients per variable over each block's vertex neighbourhoods.
  start = Clock::now();
  if (settings.gradients && variable_count > 0) {
    parallel_for(0, int64_t(block_count), [&](int64_t b) {
      BlockWork& w = work[b];
      const std::vector<Tet>& tets = product.blocks[b].tets;
      const bool base_tets =
          base != nullptr && reuse != nullptr && size_t(b) < reuse->adjacency.size() &&
          base->blocks[b].positions.size() == w.tets.points.size() &&
          base->blocks[b].tets.size() == tets.size() &&
          std::memcmp(base->blocks[b].tets.data(), tets.data(), tets.size() * sizeof(Tet)) == 0;
      if (base_tets) {
        w.adjacency = &reuse->adjacency[b];
      } else {
        w.own_adjacency = build_vertex_adjacency(tets, w.tets.points.size());
      }
    });
  }
  std::vector<std::vector<std::vector<Vec3f>>> gradients(
      variable_count, std::vector<std::vector<Vec3f>>(block_count));
  std::vector<GradientStats> gradient_stats(variable_count * block_count);
  if (settings.gradients) {
    parallel_for(0, int64_t(block_count * variable_count), [&](int64_t i) {
      const size_t b = size_t(i) / variable_count, v = size_t(i) % variable_count;
      if (!settings.variables[v].in_blocks) {
        gradients[v][b].assign(work[b].tets.points.size(), Vec3f(0, 0, 0));
        return;
      }
      gradients[v][b] = vertex_gradients(work[b].tets.points, *work[b].adjacency, work[b].values[v],
                                         &gradient_stats[i]);
    });
  }
  if (base == nullptr && reuse != nullptr) {
    reuse->adjacency.resize(block_count);
    for (size_t b = 0; b < block_count; ++b) reuse->adjacency[b] = std::move(work[b].own_adjacency);
  }
  for (size_t v = 0; v < variable_count; ++v) {
    StepVariable& var = product.variables[v];
    for (size_t b = 0; b < block_count; ++b) {
      var.vertex_values.insert(var.vertex_values.end(), work[b].values[v].begin(),
                               work[b].values[v].end());
      if (settings.gradients) {
        var.vertex_gradients.insert(var.vertex_gradients.end(), gradients[v][b].begin(),
                                    gradients[v][b].end());
      }
    }
  }
  for (const GradientStats& s : gradient_stats) {
    product.counters.gradient_widened += s.widened;
    product.counters.gradient_fallbacks += s.fallbacks;
  }
  local.gradients_s = seconds_since(start);

  // AMR samples per variable (the table depends on how the AMR holds the variable).
  start = Clock::now();
  if (!step.amr.empty()) {
    parallel_for(0, int64_t(variable_count), [&](int64_t v) {
      const PreprocessVariable& var = settings.variables[v];
      StepVariable& out = product.variables[v];
      out.patches = layout_patches(step.amr, var.in_amr ? var.amr : Association::point);
      if (var.in_amr) {
        out.amr_values = gather_patch_samples(step.amr, out.patches, var.name);
      } else {
        uint64_t samples = 0;
        for (const AmrPatchView& p : out.patches) {
          samples = std::max<uint64_t>(
              samples, p.sample_offset + uint64_t(p.dims[0]) * p.dims[1] * p.dims[2]);
        }
        out.amr_values.assign(samples, std::numeric_limits<float>::quiet_NaN());
      }
    });
  }
  for (StepVariable& var : product.variables) compute_value_range(var);
  local.amr_s = seconds_since(start);

  // Hybrid KD-tree over all blocks' tets in world coordinates.
  start = Clock::now();
  std::vector<Vec3f> vertices;
  std::vector<Tet> tets;
  int32_t vertex_base = 0;
  for (const StepBlock& block : product.blocks) {
    vertices.insert(vertices.end(), block.positions.begin(), block.positions.end());
    for (const Tet& t : block.tets) {
      tets.push_back({{t.v[0] + vertex_base, t.v[1] + vertex_base, t.v[2] + vertex_base,
                       t.v[3] + vertex_base}});
    }
    vertex_base += int32_t(block.positions.size());
  }
  Box3f near_body_bounds;
  for (const Vec3f& p : vertices) near_body_bounds.extend(p);
  product.kd_stage1 = build_kd_stage1(step.amr, near_body_bounds);
  product.kd_stage2 = build_kd_stage2(product.kd_stage1, make_span(vertices), make_span(tets),
                                      settings.kd_leaf_cells);
  product.domain = step_domain(product);
  local.kd_s = seconds_since(start);

  for (size_t b = 0; b < block_count; ++b) {
    product.counters.steiner_points += work[b].tets.points.size() - work[b].tets.source_point_count;
    product.counters.cell_to_point_arrays += work[b].cell_to_point_arrays;
  }
  if (times != nullptr) times->add(local);
  return product;
}

}  // namespace hv
