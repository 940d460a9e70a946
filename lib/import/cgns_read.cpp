// read_cgns_step and list_cgns_fields: one step of a CGNS series as a HybridStep.
#include "import/cgns_read.h"

#include <cgnslib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <set>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "core/parallel.h"
#include "import/cgns_state.h"
#include "import/field_tools.h"
#include "mesh/cell_geometry.h"

namespace hv {

namespace {

// A field of one step of a zone: where its stored scalars are.
struct FieldPlan {
  FieldSource source;
  Association association = Association::point;
  int solution = 0;  // index into zone.solutions
  bool blanking = false;
};

std::vector<FieldPlan> plan_fields(const CgnsReaderState& state, const CgnsZoneState& zone,
                                   size_t step) {
  std::vector<FieldPlan> plans;
  for (int s : zone.steps[step].solutions) {
    const CgnsSolution& solution = zone.solutions[static_cast<size_t>(s)];
    const std::string node = zone.info.path + "/" + solution.name;
    if (solution.location == CgnsLocation::other)
      cgns_fail(state.path, node,
                fmt::format("GridLocation {}: hv reads Vertex and CellCenter solutions",
                            solution.location_name));
    if (solution.point_set)
      cgns_fail(
          state.path, node,
          "a solution on a PointList/PointRange subset; hv reads solutions of the whole zone");
    std::vector<std::string> names;
    for (const CgnsField& f : solution.fields) names.push_back(f.name);
    for (FieldSource& source : group_components(names)) {
      FieldPlan plan;
      plan.association =
          solution.location == CgnsLocation::vertex ? Association::point : Association::cell;
      plan.solution = s;
      plan.blanking = source.components.size() == 1 && is_blanking_name(source.name);
      plan.source = std::move(source);
      for (const FieldPlan& other : plans)
        if (other.source.name == plan.source.name && other.association == plan.association)
          cgns_fail(state.path, node,
                    fmt::format("field '{}' ({}) is also in FlowSolution '{}' of the same step",
                                plan.source.name, association_name(plan.association),
                                zone.solutions[static_cast<size_t>(other.solution)].name));
      plans.push_back(std::move(plan));
    }
  }
  return plans;
}

using Signature = std::set<std::tuple<std::string, Association, int>>;

Signature signature_of(const std::vector<FieldPlan>& plans) {
  Signature s;
  for (const FieldPlan& p : plans)
    s.insert({p.source.name, p.association, static_cast<int>(p.source.components.size())});
  return s;
}

std::string describe(const Signature& s) {
  std::string text;
  for (const auto& [name, association, components] : s)
    text += fmt::format("{}{} ({} {})", text.empty() ? "" : ", ", name,
                        association_name(association), components);
  return text.empty() ? "none" : text;
}

// The plans of every zone for a step, checked to agree across zones and with step 0.
std::vector<std::vector<FieldPlan>> plan_step(const CgnsReaderState& state, size_t step) {
  std::vector<std::vector<FieldPlan>> plans;
  for (const CgnsZoneState& zone : state.zones) plans.push_back(plan_fields(state, zone, step));
  const Signature first = signature_of(plans.front());
  for (size_t z = 1; z < plans.size(); ++z)
    if (signature_of(plans[z]) != first)
      cgns_fail(state.path, state.zones[z].info.path,
                fmt::format("step {} has fields [{}] but zone '{}' has [{}]; the zones of a step "
                            "must carry the same fields (a missing solution?)",
                            step, describe(signature_of(plans[z])), state.zones.front().info.name,
                            describe(first)));
  if (step != 0) {
    const Signature reference = signature_of(plan_fields(state, state.zones.front(), 0));
    if (first != reference)
      cgns_fail(state.path, state.zones.front().info.path,
                fmt::format("step {} has fields [{}] but step 0 has [{}]", step, describe(first),
                            describe(reference)));
  }
  return plans;
}

// Reads one stored scalar of a solution as floats, `expected` values.
std::vector<float> read_field(const CgnsReaderState& state, const CgnsZoneState& zone,
                              const CgnsSolution& solution, const std::string& name,
                              Association association) {
  const std::string node = zone.info.path + "/" + solution.name + "/" + name;
  const bool cell = association == Association::cell;
  std::array<cgsize_t, 3> lo{1, 1, 1}, hi{1, 1, 1};
  int64_t expected = 0;
  if (zone.info.structured) {
    expected = 1;
    for (int a = 0; a < 3; ++a) {
      hi[a] = static_cast<cgsize_t>(zone.info.vertex_dims[a] - (cell ? 1 : 0));
      expected *= hi[a];
    }
  } else {
    expected = cell ? zone.info.cell_count : zone.info.vertex_count;
    hi[0] = static_cast<cgsize_t>(expected);
  }
  const auto dims = cgns_node_dims(state, node);
  if (!dims) cgns_fail(state.path, node, "missing node");
  int64_t stored = dims->empty() ? 0 : 1;
  for (int64_t d : *dims) stored *= d;
  int rind[6] = {0, 0, 0, 0, 0, 0};
  bool has_rind = false;
  if (cg_goto(state.fn(), state.base, "Zone_t", zone.zone, "FlowSolution_t", solution.index,
              "end") == CG_OK)
    has_rind = cg_rind_read(rind) == CG_OK;
  if (has_rind ? stored < expected : stored != expected)
    cgns_fail(state.path, node,
              fmt::format("holds {} values but the zone has {} {} (counts disagree)", stored,
                          expected, cell ? "cells" : "vertices"));
  std::vector<float> values(static_cast<size_t>(expected));
  if (cg_field_read(state.fn(), state.base, zone.zone, solution.index, name.c_str(),
                    CGNS_ENUMV(RealSingle), lo.data(), hi.data(), values.data()) != CG_OK)
    cgns_library_fail(state.path, node, "cannot read the values");
  return values;
}

DataArray read_array(const CgnsReaderState& state, const CgnsZoneState& zone,
                     const FieldPlan& plan) {
  const CgnsSolution& solution = zone.solutions[static_cast<size_t>(plan.solution)];
  DataArray array;
  array.name = plan.source.name;
  array.association = plan.association;
  array.components = static_cast<int>(plan.source.components.size());
  std::vector<std::vector<float>> parts;
  for (const std::string& component : plan.source.components)
    parts.push_back(read_field(state, zone, solution, component, plan.association));
  const size_t tuples = parts.front().size();
  array.values.resize(tuples * parts.size());
  for (size_t t = 0; t < tuples; ++t)
    for (size_t c = 0; c < parts.size(); ++c) array.values[t * parts.size() + c] = parts[c][t];
  return array;
}

// Cell-centred values of the kept cells, in their order.
std::vector<float> gather_cells(const DataArray& array, const std::vector<int64_t>& index) {
  std::vector<float> out;
  out.reserve(index.size() * static_cast<size_t>(array.components));
  for (int64_t i : index)
    out.insert(out.end(), array.values.begin() + i * array.components,
               array.values.begin() + (i + 1) * array.components);
  return out;
}

NearBodyBlock read_zone_step(CgnsReaderState& state, CgnsZoneState& zone, size_t step, double time,
                             const std::vector<FieldPlan>& plans, const ImportOptions& options,
                             uint64_t* flipped, uint64_t* skipped) {
  read_cgns_mesh(state, zone, options.skip_unsupported_cells);
  const CgnsZoneStep& uses = zone.steps[step];
  const std::vector<Vec3d>& reference = read_cgns_points(state, zone, uses.grid);

  NearBodyBlock block;
  block.name = zone.info.name;
  block.points = reference;
  if (!zone.motions.empty()) {
    DeclaredMotion motion;
    if (uses.motion >= 0) motion = read_cgns_motion(state, zone, uses.motion, time);
    motion.reference = fmt::format("{}:{}/{}", state.path, zone.info.path,
                                   zone.grids[static_cast<size_t>(uses.grid)]);
    const auto& r = motion.rotation;
    const auto& t = motion.translation;
    for (Vec3d& p : block.points) {
      const Vec3d q = p;
      p = {r[0] * q.x + r[1] * q.y + r[2] * q.z + t[0], r[3] * q.x + r[4] * q.y + r[5] * q.z + t[1],
           r[6] * q.x + r[7] * q.y + r[8] * q.z + t[2]};
    }
    block.motion = std::move(motion);
  }

  // Arrays: the selected fields and every blanking field.
  const std::vector<std::string>& wanted = options.fields;
  std::vector<DataArray> point_arrays, cell_arrays;
  for (const FieldPlan& plan : plans) {
    bool keep = plan.blanking || wanted.empty() ||
                std::find(wanted.begin(), wanted.end(), plan.source.name) != wanted.end();
    for (const std::string& m : options.magnitudes)
      keep = keep || (m == plan.source.name &&
                      std::find(wanted.begin(), wanted.end(), m + "_magnitude") != wanted.end());
    if (!keep) continue;
    DataArray array = read_array(state, zone, plan);
    (plan.association == Association::point ? point_arrays : cell_arrays)
        .push_back(std::move(array));
  }

  // Blanking: a cell goes when its IBLANK is 0, or any of its nodes' is.
  const CgnsMesh& mesh = zone.mesh;
  const uint64_t cell_count = mesh.cells.cell_count();
  std::vector<uint8_t> keep(cell_count, 1);
  for (const FieldPlan& plan : plans) {
    if (!plan.blanking) continue;
    const auto& arrays = plan.association == Association::point ? point_arrays : cell_arrays;
    const DataArray* iblank = find_array(arrays, plan.source.name);
    if (plan.association == Association::cell) {
      for (uint64_t c = 0; c < cell_count; ++c)
        if (iblank->values[static_cast<size_t>(mesh.volume_index[c])] == 0.0f) keep[c] = 0;
    } else {
      for (uint64_t c = 0; c < cell_count; ++c) {
        const int32_t* ids = mesh.cells.cell_nodes(c);
        for (int k = 0; k < mesh.cells.cell_size(c); ++k)
          if (iblank->values[static_cast<size_t>(ids[k])] == 0.0f) keep[c] = 0;
      }
    }
  }
  std::vector<int64_t> kept_index;
  kept_index.reserve(cell_count);
  block.cell_types.reserve(cell_count);
  block.connectivity.reserve(mesh.cells.connectivity.size());
  for (uint64_t c = 0; c < cell_count; ++c) {
    if (!keep[c]) continue;
    block.add_cell(mesh.cells.cell_types[c], mesh.cells.cell_nodes(c), mesh.cells.cell_size(c));
    kept_index.push_back(mesh.volume_index[c]);
  }
  if (block.cell_count() == 0)
    cgns_fail(state.path, zone.info.path,
              fmt::format("every cell of step {} is blanked (IBLANK 0)", step));
  for (DataArray& array : point_arrays) block.arrays.push_back(std::move(array));
  for (DataArray& array : cell_arrays) {
    array.values = gather_cells(array, kept_index);
    block.arrays.push_back(std::move(array));
  }

  // Orientation by signed volume (a left-handed structured grid, a mirrored element).
  std::atomic<uint64_t> flips{0};
  parallel_for(
      0, static_cast<int64_t>(block.cell_count()),
      [&](int64_t c) {
        const CellType type = static_cast<CellType>(block.cell_types[static_cast<size_t>(c)]);
        int32_t* ids = block.connectivity.data() + block.cell_offsets[static_cast<size_t>(c)];
        Vec3d nodes[8];
        for (int k = 0; k < cell_node_count(type); ++k)
          nodes[k] = block.points[static_cast<size_t>(ids[k])];
        if (cell_signed_volume(type, nodes) < 0) {
          flip_cell_orientation(type, ids);
          flips.fetch_add(1, std::memory_order_relaxed);
        }
      },
      4096);
  *flipped += flips.load();
  *skipped += mesh.skipped;
  return block;
}

}  // namespace

CgnsReadCounts cgns_read_counts(const CgnsSeries& series) {
  auto lock = cgns_lock();
  return series.state->counts;
}

std::vector<FieldInfo> list_cgns_fields(const CgnsSeries& series, size_t step) {
  if (step >= series.times.size())
    fail(ExitCode::usage, "{}: step {} does not exist ({} steps)", series.path, step,
         series.times.size());
  auto lock = cgns_lock();
  const std::vector<std::vector<FieldPlan>> plans = plan_step(*series.state, step);
  std::vector<FieldInfo> out;
  for (const FieldPlan& p : plans.front()) {
    FieldInfo info;
    info.name = p.source.name;
    info.association = p.association;
    info.components = static_cast<int>(p.source.components.size());
    info.near_body = true;
    info.blanking = p.blanking;
    out.push_back(info);
  }
  std::sort(out.begin(), out.end(), [](const FieldInfo& a, const FieldInfo& b) {
    return std::tie(a.name, a.association) < std::tie(b.name, b.association);
  });
  return out;
}

HybridStep read_cgns_step(const CgnsSeries& series, size_t step, const ImportOptions& options,
                          ImportStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  if (step >= series.times.size())
    fail(ExitCode::usage, "{}: step {} does not exist ({} steps)", series.path, step,
         series.times.size());
  const std::string where =
      fmt::format("{} (step {}, time {})", series.path, step, series.times[step]);
  HybridStep out;
  out.index = static_cast<int64_t>(step);
  out.time = series.times[step];
  uint64_t flipped = 0, skipped = 0;
  {
    auto lock = cgns_lock();
    CgnsReaderState& state = *series.state;
    const std::vector<std::vector<FieldPlan>> plans = plan_step(state, step);
    // Requested fields must exist (a magnitude by its vector).
    for (const std::string& field : options.fields) {
      bool found = false;
      for (const FieldPlan& p : plans.front()) {
        found = found || p.source.name == field;
        for (const std::string& m : options.magnitudes)
          found = found || (field == m + "_magnitude" && p.source.name == m);
      }
      if (!found)
        fail(ExitCode::invalid_input, "{}: no field '{}' (the step has: {})", where, field,
             describe(signature_of(plans.front())));
    }
    for (size_t z = 0; z < state.zones.size(); ++z)
      out.blocks.push_back(read_zone_step(state, state.zones[z], step, out.time, plans[z], options,
                                          &flipped, &skipped));
  }
  std::vector<std::string> blanking;
  for (const NearBodyBlock& b : out.blocks)
    for (const DataArray& a : b.arrays)
      if (is_blanking_name(a.name)) blanking.push_back(a.name);
  for (NearBodyBlock& block : out.blocks) {
    add_magnitudes(block.arrays, options.magnitudes, where);
    keep_fields(block.arrays, options.fields, blanking);
  }
  require_valid(out, where);
  if (flipped > 0)
    spdlog::info("{}: fixed the orientation of {} cells (negative signed volume)", where, flipped);
  if (stats != nullptr) {
    stats->flipped_cells += flipped;
    stats->skipped_cells += skipped;
    stats->seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return out;
}

}  // namespace hv
