#include "store/store_sections.h"

#include <cmath>

#include "core/error.h"

namespace hv {

static_assert(sizeof(AmrPatchView) == 72, "AmrPatchView is stored as is in amr_patches");
static_assert(sizeof(Box3f) == 24);

namespace {

constexpr uint32_t kMaxBlocks = 1u << 20;

void put_box(ByteWriter& w, const Box3f& box) {
  w.put(box);
}

std::vector<uint8_t> encode_block_geometry_full(const std::vector<StepBlock>& blocks,
                                                bool positions) {
  ByteWriter w;
  w.put<uint32_t>(static_cast<uint32_t>(blocks.size()));
  for (const StepBlock& b : blocks) {
    if (positions) {
      w.put_string(b.name);
      w.put<uint64_t>(b.source_point_count);
      w.put_array(b.positions);
    } else {
      w.put_array(b.tets);
      w.put_array(b.neighbors);
      w.put_array(b.boundary);
    }
  }
  return std::move(w.bytes());
}

// A block count: `expected` when given, else (the caller sizes a vector by it) at most
// kMaxBlocks and no more than the payload's remaining bytes can hold (every block's record in
// those sections starts with an 8-byte count or value).
uint32_t get_block_count(ByteReader& r, size_t expected) {
  const auto count = r.get<uint32_t>();
  if (expected != SIZE_MAX && count != expected)
    fail(ExitCode::corrupt_store, "{}: {} blocks (expected {})", r.where(), count, expected);
  if (expected == SIZE_MAX && (count > kMaxBlocks || count > r.left() / 8))
    fail(ExitCode::corrupt_store,
         "{}: {} blocks (expected at most {}, and at most {} in the {} bytes left)", r.where(),
         count, kMaxBlocks, r.left() / 8, r.left());
  return count;
}

template <typename E>
E get_enum(ByteReader& r, uint8_t max_value, const char* what) {
  const auto v = r.get<uint8_t>();
  if (v > max_value) fail(ExitCode::corrupt_store, "{}: unknown {} {}", r.where(), what, v);
  return static_cast<E>(v);
}

std::vector<uint8_t> read_section(const ChunkFile& chunk, SectionKind kind, uint32_t variable,
                                  SectionTiming* timing, std::string& where) {
  const SectionEntry& entry = chunk.require(kind, variable);
  where = chunk.describe(entry);
  return chunk.read(entry, timing);
}

}  // namespace

ChunkBuilder encode_base_chunk(const StepProduct& base, uint64_t fingerprint, Codec codec) {
  ChunkBuilder builder(ChunkKind::base, -1, fingerprint);
  builder.add(SectionKind::base_positions, kNoVariable,
              encode_block_geometry_full(base.blocks, true), codec);
  builder.add(SectionKind::base_topology, kNoVariable,
              encode_block_geometry_full(base.blocks, false), codec);
  return builder;
}

ChunkBuilder encode_step_chunk(const StepProduct& step, const StepProduct& base,
                               uint64_t fingerprint, Codec codec) {
  HV_CHECK_MSG(step.blocks.size() == base.blocks.size(), "step {} has {} blocks, the base {}",
               step.source_index, step.blocks.size(), base.blocks.size());
  std::vector<BlockDelta> deltas;
  deltas.reserve(step.blocks.size());
  for (size_t b = 0; b < step.blocks.size(); ++b) {
    deltas.push_back(compute_block_delta(base.blocks[b], step.blocks[b]));
  }
  ChunkBuilder builder(ChunkKind::step, step.step, fingerprint);

  ByteWriter summary;
  summary.put<int64_t>(step.step);
  summary.put<int64_t>(step.source_index);
  summary.put<double>(step.time);
  summary.put<uint32_t>(static_cast<uint32_t>(step.blocks.size()));
  for (size_t b = 0; b < step.blocks.size(); ++b) {
    const StepBlock& block = step.blocks[b];
    const BlockDelta& d = deltas[b];
    summary.put_string(block.name);
    summary.put<uint64_t>(block.positions.size());
    summary.put<uint64_t>(block.source_point_count);
    summary.put<uint64_t>(block.tets.size());
    summary.put<uint64_t>(block.boundary.size());
    summary.put<uint8_t>(static_cast<uint8_t>(d.position_mode));
    summary.put<uint8_t>(static_cast<uint8_t>(d.topology_mode));
    summary.put(d.transform);
    summary.put<double>(block.rigid_residual);
    summary.put<uint64_t>(d.removed_tets.size());
    summary.put<uint64_t>(d.added_tets.size());
    summary.put<uint64_t>(d.neighbor_changes.size());
    summary.put(block.cell_type_counts);
  }
  put_box(summary, step.domain);
  summary.put<uint32_t>(static_cast<uint32_t>(step.variables.size()));
  for (const StepVariable& v : step.variables) {
    summary.put<float>(v.value_min);
    summary.put<float>(v.value_max);
    summary.put<uint8_t>(v.vertex_gradients.empty() ? 0 : 1);
    summary.put<uint64_t>(v.amr_values.size());
  }
  summary.put(step.counters);
  summary.put<uint64_t>(step.kd_stage1.nodes.size());
  summary.put<uint64_t>(step.kd_stage2.nodes.size());
  summary.put<uint64_t>(step.variables.empty() ? 0 : step.variables[0].patches.size());
  // Appended after the first layout, so that summaries without it still read (as zeros).
  for (const StepBlock& block : step.blocks) summary.put(block.warped);
  // Appended later still: each variable's volume-weighted value histogram (percentile ranges).
  summary.put<uint32_t>(kValueHistogramBins);
  for (size_t v = 0; v < step.variables.size(); ++v)
    summary.put_array(volume_histogram(step, v, kValueHistogramBins));
  builder.add(SectionKind::summary, kNoVariable, std::move(summary.bytes()), codec);

  ByteWriter positions;
  positions.put<uint32_t>(static_cast<uint32_t>(deltas.size()));
  for (const BlockDelta& d : deltas) {
    positions.put<uint8_t>(static_cast<uint8_t>(d.position_mode));
    positions.put<uint64_t>(d.vertex_count);
    positions.put<uint64_t>(d.source_point_count);
    if (d.position_mode == PositionMode::rigid) positions.put(d.transform);
    if (d.position_mode == PositionMode::explicit_positions) positions.put_array(d.positions);
  }
  builder.add(SectionKind::positions, kNoVariable, std::move(positions.bytes()), codec);

  ByteWriter topology;
  topology.put<uint32_t>(static_cast<uint32_t>(deltas.size()));
  for (const BlockDelta& d : deltas) {
    topology.put<uint8_t>(static_cast<uint8_t>(d.topology_mode));
    if (d.topology_mode == TopologyMode::delta) {
      topology.put_array(d.removed_tets);
      topology.put_array(d.added_tets);
      topology.put_array(d.neighbor_changes);
      topology.put_array(d.removed_boundary);
      topology.put_array(d.added_boundary);
    } else {
      topology.put_array(d.tets);
      topology.put_array(d.neighbors);
      topology.put_array(d.boundary);
    }
  }
  builder.add(SectionKind::topology, kNoVariable, std::move(topology.bytes()), codec);

  for (size_t v = 0; v < step.variables.size(); ++v) {
    const StepVariable& var = step.variables[v];
    const auto index = static_cast<uint32_t>(v);
    ByteWriter values, patches, samples;
    values.put_array(var.vertex_values);
    builder.add(SectionKind::values, index, std::move(values.bytes()), codec);
    if (!var.vertex_gradients.empty()) {
      ByteWriter gradients;
      gradients.put_array(var.vertex_gradients);
      builder.add(SectionKind::gradients, index, std::move(gradients.bytes()), codec);
    }
    patches.put_array(var.patches);
    builder.add(SectionKind::amr_patches, index, std::move(patches.bytes()), codec);
    samples.put_array(var.amr_values);
    builder.add(SectionKind::amr_values, index, std::move(samples.bytes()), codec);
  }

  ByteWriter kd1, kd2;
  put_box(kd1, step.kd_stage1.domain);
  kd1.put_array(step.kd_stage1.nodes);
  builder.add(SectionKind::kd_stage1, kNoVariable, std::move(kd1.bytes()), codec);
  kd2.put_array(step.kd_stage2.grafted_leaves);
  kd2.put_array(step.kd_stage2.grafted_roots);
  kd2.put_array(step.kd_stage2.nodes);
  builder.add(SectionKind::kd_stage2, kNoVariable, std::move(kd2.bytes()), codec);
  return builder;
}

StepProduct decode_base(const ChunkFile& chunk, SectionTiming* timing) {
  if (chunk.header().chunk_kind != static_cast<uint32_t>(ChunkKind::base)) {
    fail(ExitCode::corrupt_store, "{}: header: not a base chunk", chunk.path());
  }
  StepProduct base;
  std::string where;
  {
    const std::vector<uint8_t> bytes =
        read_section(chunk, SectionKind::base_positions, kNoVariable, timing, where);
    ByteReader r(bytes, where);
    base.blocks.resize(get_block_count(r, SIZE_MAX));
    for (StepBlock& b : base.blocks) {
      b.name = r.get_string();
      b.source_point_count = r.get<uint64_t>();
      b.positions = r.get_array<Vec3f>();
      b.position_mode = PositionMode::same;
    }
    r.expect_end();
  }
  const std::vector<uint8_t> bytes =
      read_section(chunk, SectionKind::base_topology, kNoVariable, timing, where);
  ByteReader r(bytes, where);
  get_block_count(r, base.blocks.size());
  for (size_t i = 0; i < base.blocks.size(); ++i) {
    StepBlock& b = base.blocks[i];
    b.tets = r.get_array<Tet>();
    b.neighbors = r.get_array<TetNeighbors>();
    b.boundary = r.get_array<BoundaryTriangle>();
    const std::vector<std::string> problems =
        check_block(b, fmt::format("{}, block {} ({})", where, i, b.name));
    if (!problems.empty()) fail(ExitCode::corrupt_store, "{}", problems.front());
  }
  r.expect_end();
  return base;
}

StepSummary decode_summary(const ChunkFile& chunk, size_t variable_count, SectionTiming* timing) {
  if (chunk.header().chunk_kind != static_cast<uint32_t>(ChunkKind::step)) {
    fail(ExitCode::corrupt_store, "{}: header: not a step chunk", chunk.path());
  }
  std::string where;
  const std::vector<uint8_t> bytes =
      read_section(chunk, SectionKind::summary, kNoVariable, timing, where);
  ByteReader r(bytes, where);
  StepSummary s;
  s.step = r.get<int64_t>();
  s.source_index = r.get<int64_t>();
  s.time = r.get<double>();
  if (s.step != chunk.header().step) {
    fail(ExitCode::corrupt_store, "{}: step {} but the header says {}", where, s.step,
         chunk.header().step);
  }
  s.blocks.resize(get_block_count(r, SIZE_MAX));
  for (StepSummaryBlock& b : s.blocks) {
    b.name = r.get_string();
    b.vertices = r.get<uint64_t>();
    b.source_points = r.get<uint64_t>();
    b.tets = r.get<uint64_t>();
    b.boundary_triangles = r.get<uint64_t>();
    b.position_mode = get_enum<PositionMode>(r, 2, "position mode");
    b.topology_mode = get_enum<TopologyMode>(r, 1, "topology mode");
    b.transform = r.get<RigidTransform>();
    b.rigid_residual = r.get<double>();
    b.removed_tets = r.get<uint64_t>();
    b.added_tets = r.get<uint64_t>();
    b.neighbor_changes = r.get<uint64_t>();
    b.cell_type_counts = r.get<std::array<uint64_t, 16>>();
  }
  s.domain = r.get<Box3f>();
  const auto vars = r.get<uint32_t>();
  if (vars != variable_count) {
    fail(ExitCode::corrupt_store, "{}: {} variables where the manifest lists {}", where, vars,
         variable_count);
  }
  s.variables.resize(vars);
  for (StepSummaryVariable& v : s.variables) {
    v.value_min = r.get<float>();
    v.value_max = r.get<float>();
    v.has_gradients = r.get<uint8_t>() != 0;
    v.amr_samples = r.get<uint64_t>();
  }
  s.counters = r.get<StepCounters>();
  s.kd_stage1_nodes = r.get<uint64_t>();
  s.kd_stage2_nodes = r.get<uint64_t>();
  s.amr_patches = r.get<uint64_t>();
  if (!r.at_end())
    for (StepSummaryBlock& b : s.blocks) b.warped = r.get<WarpedCellStats>();
  if (!r.at_end()) {
    const auto bins = r.get<uint32_t>();
    if (bins == 0 || bins > (1u << 16))
      fail(ExitCode::corrupt_store, "{}: {} histogram bins", where, bins);
    for (StepSummaryVariable& v : s.variables) {
      v.histogram.lo = v.value_min;
      v.histogram.hi = v.value_max;
      v.histogram.weights = r.get_array<float>();
      if (v.histogram.weights.size() != bins)
        fail(ExitCode::corrupt_store, "{}: a histogram of {} bins where {} are declared", where,
             v.histogram.weights.size(), bins);
    }
  }
  r.expect_end();
  return s;
}

std::vector<StepBlock> decode_blocks(const ChunkFile& chunk, const StepProduct& base,
                                     const StepSummary& summary, SectionTiming* timing) {
  std::string where;
  std::vector<BlockDelta> deltas(base.blocks.size());
  {
    const std::vector<uint8_t> bytes =
        read_section(chunk, SectionKind::positions, kNoVariable, timing, where);
    ByteReader r(bytes, where);
    get_block_count(r, base.blocks.size());
    for (BlockDelta& d : deltas) {
      d.position_mode = get_enum<PositionMode>(r, 2, "position mode");
      d.vertex_count = r.get<uint64_t>();
      d.source_point_count = r.get<uint64_t>();
      if (d.position_mode == PositionMode::rigid) d.transform = r.get<RigidTransform>();
      if (d.position_mode == PositionMode::explicit_positions) d.positions = r.get_array<Vec3f>();
    }
    r.expect_end();
  }
  const std::vector<uint8_t> bytes =
      read_section(chunk, SectionKind::topology, kNoVariable, timing, where);
  ByteReader r(bytes, where);
  get_block_count(r, base.blocks.size());
  for (BlockDelta& d : deltas) {
    d.topology_mode = get_enum<TopologyMode>(r, 1, "topology mode");
    if (d.topology_mode == TopologyMode::delta) {
      d.removed_tets = r.get_array<uint32_t>();
      d.added_tets = r.get_array<Tet>();
      d.neighbor_changes = r.get_array<NeighborChange>();
      d.removed_boundary = r.get_array<uint32_t>();
      d.added_boundary = r.get_array<BoundaryTriangle>();
    } else {
      d.tets = r.get_array<Tet>();
      d.neighbors = r.get_array<TetNeighbors>();
      d.boundary = r.get_array<BoundaryTriangle>();
    }
  }
  r.expect_end();
  if (summary.blocks.size() != base.blocks.size()) {
    fail(ExitCode::corrupt_store, "{}: summary lists {} blocks, the base {}", chunk.path(),
         summary.blocks.size(), base.blocks.size());
  }
  std::vector<StepBlock> blocks(base.blocks.size());
  for (size_t b = 0; b < blocks.size(); ++b) {
    const std::string block_where = fmt::format("{}, block {} ({})", where, b, base.blocks[b].name);
    apply_block_delta(base.blocks[b], deltas[b], blocks[b], block_where);
    blocks[b].name = summary.blocks[b].name;
    blocks[b].cell_type_counts = summary.blocks[b].cell_type_counts;
    blocks[b].rigid_residual = summary.blocks[b].rigid_residual;
    if (blocks[b].tets.size() != summary.blocks[b].tets ||
        blocks[b].boundary.size() != summary.blocks[b].boundary_triangles) {
      fail(ExitCode::corrupt_store,
           "{}: rebuilt {} tets and {} boundary triangles, summary says {} and {}", block_where,
           blocks[b].tets.size(), blocks[b].boundary.size(), summary.blocks[b].tets,
           summary.blocks[b].boundary_triangles);
    }
    const std::vector<std::string> problems = check_block(blocks[b], block_where);
    if (!problems.empty()) fail(ExitCode::corrupt_store, "{}", problems.front());
  }
  return blocks;
}

StepVariable decode_variable(const ChunkFile& chunk, uint32_t variable, uint64_t vertex_count,
                             bool gradients, SectionTiming* timing) {
  StepVariable var;
  std::string where;
  {
    const auto bytes = read_section(chunk, SectionKind::values, variable, timing, where);
    ByteReader r(bytes, where);
    var.vertex_values = r.get_array<float>();
    r.expect_end();
    if (var.vertex_values.size() != vertex_count) {
      fail(ExitCode::corrupt_store, "{}: {} values for {} vertices", where,
           var.vertex_values.size(), vertex_count);
    }
  }
  if (gradients) {
    const auto bytes = read_section(chunk, SectionKind::gradients, variable, timing, where);
    ByteReader r(bytes, where);
    var.vertex_gradients = r.get_array<Vec3f>();
    r.expect_end();
    if (var.vertex_gradients.size() != vertex_count) {
      fail(ExitCode::corrupt_store, "{}: {} gradients for {} vertices", where,
           var.vertex_gradients.size(), vertex_count);
    }
  }
  {
    const auto bytes = read_section(chunk, SectionKind::amr_values, variable, timing, where);
    ByteReader r(bytes, where);
    var.amr_values = r.get_array<float>();
    r.expect_end();
  }
  const auto bytes = read_section(chunk, SectionKind::amr_patches, variable, timing, where);
  ByteReader r(bytes, where);
  var.patches = r.get_array<AmrPatchView>();
  r.expect_end();
  for (size_t i = 0; i < var.patches.size(); ++i) {
    const AmrPatchView& p = var.patches[i];
    const bool dims_ok = p.dims[0] > 0 && p.dims[1] > 0 && p.dims[2] > 0 && p.level >= 0;
    const uint64_t samples =
        dims_ok ? uint64_t(p.dims[0]) * uint64_t(p.dims[1]) * uint64_t(p.dims[2]) : 0;
    if (!dims_ok || p.sample_offset > var.amr_values.size() ||
        samples > var.amr_values.size() - p.sample_offset || !is_finite(p.origin) ||
        !is_finite(p.spacing)) {
      fail(ExitCode::corrupt_store,
           "{}: patch {} (dims {}x{}x{}, level {}, offset {}) does not fit the {} samples", where,
           i, p.dims[0], p.dims[1], p.dims[2], p.level, p.sample_offset, var.amr_values.size());
    }
  }
  return var;
}

void decode_kd(const ChunkFile& chunk, bool stage2, KdStage1& stage1, KdStage2& stage2_out,
               SectionTiming* timing) {
  std::string where;
  {
    const auto bytes = read_section(chunk, SectionKind::kd_stage1, kNoVariable, timing, where);
    ByteReader r(bytes, where);
    stage1.domain = r.get<Box3f>();
    stage1.nodes = r.get_array<KdNode>();
    r.expect_end();
  }
  stage2_out = KdStage2{};
  if (!stage2) return;
  const auto bytes = read_section(chunk, SectionKind::kd_stage2, kNoVariable, timing, where);
  ByteReader r(bytes, where);
  stage2_out.grafted_leaves = r.get_array<uint32_t>();
  stage2_out.grafted_roots = r.get_array<KdNode>();
  stage2_out.nodes = r.get_array<KdNode>();
  r.expect_end();
  if (stage2_out.grafted_roots.size() != stage2_out.grafted_leaves.size()) {
    fail(ExitCode::corrupt_store, "{}: {} grafted roots for {} grafted leaves", where,
         stage2_out.grafted_roots.size(), stage2_out.grafted_leaves.size());
  }
  for (size_t i = 0; i < stage2_out.grafted_leaves.size(); ++i) {
    const uint32_t leaf = stage2_out.grafted_leaves[i];
    if (leaf >= stage1.nodes.size() || !stage1.nodes[leaf].is_leaf()) {
      fail(ExitCode::corrupt_store, "{}: grafted leaf {} = {} is not a stage-1 leaf", where, i,
           leaf);
    }
  }
}

}  // namespace hv
