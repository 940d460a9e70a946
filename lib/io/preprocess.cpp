#include "io/preprocess.h"

#include <tbb/parallel_pipeline.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "amr/patch_samples.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/parse.h"
#include "io/chunk_io.h"
#include "io/manifest.h"
#include "io/store_delta.h"
#include "io/store_sections.h"
#include "kdtree/kd_build.h"
#include "mesh/cell_to_point.h"
#include "mesh/connectivity.h"
#include "mesh/gradients.h"
#include "mesh/tetrahedralize.h"

namespace hv {

namespace fs = std::filesystem;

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

// Per-block work of a step, kept between the stages.
struct BlockWork {
  TetBlock tets;
  std::vector<std::vector<float>> values;  // per variable, per vertex (Steiner points included)
  VertexAdjacency adjacency;
  GradientStats gradient_stats;
  uint64_t cell_to_point_arrays = 0;
};

const char* position_mode_name(PositionMode mode) {
  switch (mode) {
    case PositionMode::same:
      return "same";
    case PositionMode::rigid:
      return "rigid";
    case PositionMode::explicit_positions:
      return "moved";
  }
  return "?";
}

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
                            const StepProduct* base, const std::string& where, StageTimes* times) {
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
    w.tets = tetrahedralize(block);
    if (base != nullptr && base->blocks[b].positions.size() == w.tets.points.size()) {
      const std::vector<uint32_t> order = canonical_tet_order(base->blocks[b].tets, w.tets.tets);
      w.tets.tets = permuted(w.tets.tets, order);
      w.tets.tet_cell = permuted(w.tets.tet_cell, order);
    }
    StepBlock& out = product.blocks[b];
    out.name = block.name;
    out.source_point_count = w.tets.source_point_count;
    for (uint8_t type : block.cell_types) out.cell_type_counts[type & 15u] += 1;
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

  // Connectivity and boundary, the boundary in canonical order too.
  start = Clock::now();
  parallel_for(0, int64_t(block_count), [&](int64_t b) {
    BlockWork& w = work[b];
    StepBlock& out = product.blocks[b];
    const std::string block_where = fmt::format("{}, block '{}'", where, out.name);
    out.neighbors = build_connectivity(w.tets.tets, w.tets.points.size(), block_where);
    out.boundary = boundary_triangles(w.tets.tets, out.neighbors);
    if (base != nullptr && base->blocks[b].positions.size() == w.tets.points.size()) {
      out.boundary = permuted(out.boundary,
                              canonical_boundary_order(base->blocks[b], w.tets.tets, out.boundary));
    }
    out.tets = w.tets.tets;
  });
  local.connectivity_s = seconds_since(start);

  // Positions: the base's when unchanged, the transformed base when the block moved rigidly.
  start = Clock::now();
  parallel_for(0, int64_t(block_count), [&](int64_t b) {
    const std::vector<Vec3d>& points = work[b].tets.points;
    StepBlock& out = product.blocks[b];
    out.positions.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) out.positions[i] = Vec3f(points[i]);
    out.position_mode = PositionMode::explicit_positions;
    if (base == nullptr || base->blocks[b].positions.size() != points.size()) return;
    const StepBlock& reference = base->blocks[b];
    if (reference.positions == out.positions) {
      out.position_mode = PositionMode::same;
      return;
    }
    const RigidFit fit = fit_rigid(reference.positions, points);
    if (fit.residual <= rigid_tolerance(points, settings.rigid_relative_tolerance)) {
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
      work[b].adjacency = build_vertex_adjacency(work[b].tets.tets, work[b].tets.points.size());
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
      gradients[v][b] = vertex_gradients(work[b].tets.points, work[b].adjacency, work[b].values[v],
                                         &gradient_stats[i]);
    });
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
          samples =
              std::max<uint64_t>(samples, p.offset + uint64_t(p.dims[0]) * p.dims[1] * p.dims[2]);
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

std::vector<PreprocessVariable> select_variables(const Series& series,
                                                 const ImportOptions& options) {
  const std::vector<FieldInfo> infos = list_fields(series, 0);
  std::vector<PreprocessVariable> variables;
  auto add = [&](const std::string& name, const FieldInfo& info) {
    auto it = std::find_if(variables.begin(), variables.end(),
                           [&](const PreprocessVariable& v) { return v.name == name; });
    if (it == variables.end()) {
      variables.push_back({name});
      it = variables.end() - 1;
    }
    if (info.near_body) {
      it->in_blocks = true;
      it->near_body = info.association;
    }
    if (info.amr) {
      it->in_amr = true;
      it->amr = info.association;
    }
  };
  auto find_all = [&](const std::string& name, bool magnitude) {
    bool found = false;
    for (const FieldInfo& info : infos) {
      if (info.name != name) continue;
      if (!magnitude && info.components != 1) continue;
      if (magnitude && info.components == 1) continue;
      add(magnitude ? name + "_magnitude" : name, info);
      found = true;
    }
    return found;
  };
  const std::string suffix = "_magnitude";
  if (!options.fields.empty()) {
    for (const std::string& field : options.fields) {
      bool found = find_all(field, false);
      if (!found && field.size() > suffix.size() &&
          field.compare(field.size() - suffix.size(), suffix.size(), suffix) == 0) {
        found = find_all(field.substr(0, field.size() - suffix.size()), true);
      }
      if (!found) {
        std::string names;
        for (const FieldInfo& info : infos) {
          names += (names.empty() ? "" : ", ") + info.name +
                   (info.components == 1 ? "" : fmt::format(" ({} components)", info.components));
        }
        fail(ExitCode::usage, "--fields: '{}' is not a scalar field of {} (it has: {})", field,
             series.path, names);
      }
    }
  } else {
    for (const FieldInfo& info : infos) {
      if (info.components == 1) add(info.name, info);
    }
  }
  for (const std::string& m : options.magnitudes) {
    const bool listed = std::any_of(variables.begin(), variables.end(),
                                    [&](const auto& v) { return v.name == m + suffix; });
    if (!listed && options.fields.empty() && !find_all(m, true)) {
      fail(ExitCode::usage, "--magnitudes: '{}' is not a vector field of {}", m, series.path);
    }
  }
  if (variables.empty()) {
    fail(ExitCode::invalid_input, "{}: no scalar field to preprocess (see --magnitudes)",
         series.path);
  }
  return variables;
}

PreprocessReport preprocess_series(const PreprocessOptions& options) {
  const auto run_start = Clock::now();
  const Series series = open_series(options.series_path);
  if (series.steps.empty()) fail(ExitCode::invalid_input, "{}: no time steps", series.path);
  std::vector<int64_t> source_steps;
  if (options.steps.empty()) {
    for (size_t i = 0; i < series.steps.size(); ++i) source_steps.push_back(int64_t(i));
  } else {
    source_steps = parse_index_list(options.steps);
    for (int64_t s : source_steps) {
      if (s < 0 || s >= int64_t(series.steps.size())) {
        fail(ExitCode::usage, "--steps: step {} is outside 0..{} of {}", s, series.steps.size() - 1,
             series.path);
      }
    }
  }
  StepSettings settings = options.settings;
  ImportOptions import = options.import;
  settings.variables = select_variables(series, import);
  if (import.fields.empty()) {
    // Import only what is stored (magnitudes by their source vectors).
    for (const PreprocessVariable& v : settings.variables) import.fields.push_back(v.name);
  }
  if (settings.kd_leaf_cells < 2) fail(ExitCode::usage, "--kd-leaf-cells must be at least 2");

  nlohmann::json settings_json = {{"format_version", kStoreFormatVersion},
                                  {"series", fs::absolute(series.path).lexically_normal().string()},
                                  {"source_steps", source_steps},
                                  {"fields", import.fields},
                                  {"magnitudes", import.magnitudes},
                                  {"skip_unsupported_cells", import.skip_unsupported_cells},
                                  {"kd_leaf_cells", settings.kd_leaf_cells},
                                  {"rigid_relative_tolerance", settings.rigid_relative_tolerance},
                                  {"gradients", settings.gradients},
                                  {"compress", options.codec == Codec::zstd ? "zstd" : "none"}};
  const std::string settings_text = settings_json.dump();
  const uint64_t fingerprint = xxhash64(settings_text.data(), settings_text.size());

  const bool created = prepare_store_directory(options.output, options.mode);
  const StoreWriter writer(options.output, fingerprint, options.codec);
  PreprocessReport report;
  report.steps = source_steps.size();
  std::mutex report_mutex;
  std::atomic<uint64_t> chunks_written{0};
  auto note_chunk = [&] {
    const uint64_t count = ++chunks_written;
    if (options.after_chunk) options.after_chunk(count);
  };
  auto add_sections = [&](const std::vector<std::pair<uint32_t, uint64_t>>& sizes) {
    std::lock_guard<std::mutex> lock(report_mutex);
    for (const auto& [kind, bytes] : sizes) report.section_bytes[kind & 15u] += bytes;
  };

  auto compute = [&](size_t index, const StepProduct* base, StageTimes& times) {
    const int64_t source = source_steps[index];
    const std::string where =
        fmt::format("{} step {} (t={})", series.path, source, series.steps[source].time);
    auto start = Clock::now();
    ImportStats import_stats;
    const HybridStep step = read_step(series, size_t(source), import, &import_stats);
    times.import_s += seconds_since(start);
    StepProduct product = preprocess_step(step, settings, base, where, &times);
    product.step = int64_t(index);
    product.counters.flipped_cells = import_stats.flipped_cells;
    return product;
  };
  auto write = [&](const StepProduct& product, const StepProduct& base, StageTimes& times) {
    const auto start = Clock::now();
    const ChunkBuilder builder = encode_step_chunk(product, base, fingerprint, options.codec);
    std::vector<std::pair<uint32_t, uint64_t>> sizes;
    for (const auto& s : builder.sections()) sizes.emplace_back(s.entry.kind, s.entry.size);
    const std::string name = step_chunk_name(size_t(product.step));
    const ChunkWriteResult result = builder.write((fs::path(options.output) / name).string());
    times.write_s += seconds_since(start);
    add_sections(sizes);
    return ManifestChunk{name, result.file_size, result.file_checksum};
  };
  auto log_step = [&](const StepProduct& p, const StageTimes& t, const ManifestChunk& chunk) {
    uint64_t tets = 0;
    std::string modes;
    for (const StepBlock& b : p.blocks) {
      tets += b.tets.size();
      modes += fmt::format("{}{}={}", modes.empty() ? "" : " ", b.name,
                           p.step == 0 ? "base" : position_mode_name(b.position_mode));
    }
    spdlog::debug(
        "step {}: import {:.3f}s, cell-to-point {:.3f}s ({} arrays), tetrahedralize {:.3f}s ({} "
        "tets, {} Steiner points), connectivity {:.3f}s, rigid {:.3f}s, gradients {:.3f}s ({} "
        "widened, {} fallbacks), AMR {:.3f}s, KD {:.3f}s ({} + {} nodes), write {:.3f}s",
        p.source_index, t.import_s, t.cell_to_point_s, p.counters.cell_to_point_arrays,
        t.tetrahedralize_s, tets, p.counters.steiner_points, t.connectivity_s, t.rigid_s,
        t.gradients_s, p.counters.gradient_widened, p.counters.gradient_fallbacks, t.amr_s, t.kd_s,
        p.kd_stage1.nodes.size(), p.kd_stage2.nodes.size(), t.write_s);
    spdlog::info(
        "step {} (t={}): {} tets, {} flipped cells, {} cell-to-point arrays, {} gradient "
        "fallbacks, blocks {}, {} in {:.2f}s",
        p.source_index, p.time, tets, p.counters.flipped_cells, p.counters.cell_to_point_arrays,
        p.counters.gradient_fallbacks, modes, format_bytes(chunk.bytes), t.total());
  };

  Manifest manifest;
  manifest.source = series.path;
  manifest.created_by = options.created_by;
  manifest.fingerprint = fingerprint;
  manifest.settings = settings_json;
  for (const PreprocessVariable& v : settings.variables) {
    const Association a = v.in_blocks ? v.near_body : v.amr;
    manifest.variables.push_back({v.name, association_name(a)});
  }
  manifest.steps.resize(source_steps.size());

  Progress progress("preprocess", source_steps.size(), options.progress);
  try {
    // Step 0 first: it is the base every other step is a delta against. It is always
    // recomputed (also on --resume), which is deterministic and gives the same bytes.
    StageTimes times0;
    const StepProduct base = compute(0, nullptr, times0);
    {
      const auto start = Clock::now();
      manifest.base = writer.write_base(base);
      times0.write_s += seconds_since(start);
    }
    const ManifestChunk chunk0 = write(base, base, times0);
    manifest.steps[0] = {0, source_steps[0], series.steps[source_steps[0]].time, chunk0};
    log_step(base, times0, chunk0);
    report.times.add(times0);
    report.steps_written = 1;
    report.counters = base.counters;
    note_chunk();
    progress.advance();

    for (const StepBlock& b : base.blocks) {
      uint64_t cells = 0;
      for (uint64_t c : b.cell_type_counts) cells += c;
      manifest.blocks.push_back({b.name, b.source_point_count, cells, b.tets.size()});
    }
    manifest.domain = base.domain;
    manifest.amr_patches = base.variables.empty() ? 0 : base.variables[0].patches.size();
    int32_t levels = 0;
    if (!base.variables.empty()) {
      for (const AmrPatchView& p : base.variables[0].patches)
        levels = std::max(levels, p.level + 1);
    }
    manifest.amr_levels = levels;

    int tokens =
        options.steps_in_flight > 0 ? options.steps_in_flight : std::clamp(thread_count(), 1, 3);
    size_t next = 1;
    struct Done {
      size_t index = 0;
      bool kept = false;
      ManifestChunk chunk;
      StageTimes times;
      StepCounters counters;
    };
    tbb::parallel_pipeline(
        static_cast<size_t>(tokens),
        tbb::make_filter<void, size_t>(tbb::filter_mode::serial_in_order,
                                       [&](tbb::flow_control& fc) -> size_t {
                                         if (next >= source_steps.size()) {
                                           fc.stop();
                                           return 0;
                                         }
                                         return next++;
                                       }) &
            tbb::make_filter<size_t, Done>(tbb::filter_mode::parallel,
                                           [&](size_t index) {
                                             Done done;
                                             done.index = index;
                                             if (options.mode == StoreOpenMode::resume) {
                                               if (auto kept = writer.verified_step_chunk(index)) {
                                                 done.kept = true;
                                                 done.chunk = *kept;
                                                 return done;
                                               }
                                             }
                                             const StepProduct product =
                                                 compute(index, &base, done.times);
                                             done.chunk = write(product, base, done.times);
                                             done.counters = product.counters;
                                             log_step(product, done.times, done.chunk);
                                             return done;
                                           }) &
            tbb::make_filter<Done, void>(tbb::filter_mode::serial_in_order, [&](Done done) {
              const int64_t source = source_steps[done.index];
              manifest.steps[done.index] = {int64_t(done.index), source, series.steps[source].time,
                                            done.chunk};
              if (done.kept) {
                ++report.steps_kept;
                spdlog::info("step {}: kept the verified chunk {}", source, done.chunk.file);
              } else {
                ++report.steps_written;
                report.times.add(done.times);
                StepCounters& c = report.counters;
                c.flipped_cells += done.counters.flipped_cells;
                c.steiner_points += done.counters.steiner_points;
                c.gradient_widened += done.counters.gradient_widened;
                c.gradient_fallbacks += done.counters.gradient_fallbacks;
                c.cell_to_point_arrays += done.counters.cell_to_point_arrays;
                note_chunk();
              }
              progress.advance();
            }));
    writer.finish(manifest);
  } catch (...) {
    progress.finish();
    std::error_code ec;
    bool any_chunk = false;
    for (const auto& entry : fs::directory_iterator(options.output, ec)) {
      const std::string name = entry.path().filename().string();
      if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) {
        fs::remove(entry.path(), ec);
      } else if (name != kBaseChunkName) {
        any_chunk = true;
      }
    }
    if (created && !any_chunk) {
      fs::remove(fs::path(options.output) / kBaseChunkName, ec);
      fs::remove(options.output, ec);
    } else if (any_chunk) {
      spdlog::warn("{}: unfinished store (no manifest); finished chunks are kept for --resume",
                   options.output);
    }
    throw;
  }
  progress.finish();
  report.base_bytes = manifest.base.bytes;
  report.store_bytes = manifest.total_bytes();
  report.wall_s = seconds_since(run_start);
  spdlog::info(
      "{}: {} steps ({} computed, {} kept), {} in {:.2f}s; {} flipped cells, {} "
      "Steiner points, {} cell-to-point arrays, {} gradient fallbacks ({} widened)",
      options.output, report.steps, report.steps_written, report.steps_kept,
      format_bytes(report.store_bytes), report.wall_s, report.counters.flipped_cells,
      report.counters.steiner_points, report.counters.cell_to_point_arrays,
      report.counters.gradient_fallbacks, report.counters.gradient_widened);
  return report;
}

}  // namespace hv
