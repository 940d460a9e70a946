#include "inspect/inspect_report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "core/error.h"
#include "core/parse.h"
#include "mesh/cell_types.h"
#include "store/chunk_io.h"

namespace hv {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json box_json(const Box3f& b) {
  return {{b.lo.x, b.lo.y, b.lo.z}, {b.hi.x, b.hi.y, b.hi.z}};
}

uint64_t size_on_disk(const std::string& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  return ec ? 0 : static_cast<uint64_t>(size);
}

// Depth of every node from the root (children after parents, so one forward pass).
std::vector<int> node_depths(const std::vector<KdNode>& nodes) {
  std::vector<int> depth(nodes.size(), -1);
  if (nodes.empty()) return depth;
  depth[0] = 0;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (depth[i] < 0 || nodes[i].is_leaf()) continue;
    const auto child = static_cast<size_t>(nodes[i].child_or_tet);
    if (child + 1 < nodes.size()) depth[child] = depth[child + 1] = depth[i] + 1;
  }
  return depth;
}

json histogram(const std::vector<uint64_t>& values) {
  std::map<uint64_t, uint64_t> counts;
  for (uint64_t v : values) counts[v] += 1;
  json bins = json::array();
  for (const auto& [value, count] : counts) bins.push_back({{"value", value}, {"count", count}});
  return bins;
}

std::string bar(uint64_t count, uint64_t largest) {
  const int width = largest == 0 ? 0 : int(std::ceil(40.0 * double(count) / double(largest)));
  return std::string(size_t(width), '#');
}

}  // namespace

json inspect_summary(const StoreReader& reader) {
  const Manifest& m = reader.manifest();
  json steps = json::array();
  uint64_t on_disk = size_on_disk(reader.base_path()) +
                     size_on_disk((fs::path(reader.directory()) / kManifestName).string());
  for (size_t s = 0; s < reader.step_count(); ++s) {
    const ManifestStep& step = m.steps[s];
    const uint64_t bytes = size_on_disk(reader.chunk_path(s));
    on_disk += bytes;
    steps.push_back({{"index", step.index},
                     {"source_index", step.source_index},
                     {"time", step.time},
                     {"file", step.chunk.file},
                     {"bytes", bytes}});
  }
  json variables = json::array();
  for (const ManifestVariable& v : m.variables) {
    variables.push_back({{"name", v.name}, {"association", v.association}});
  }
  json blocks = json::array();
  for (const ManifestBlock& b : m.blocks) {
    blocks.push_back(
        {{"name", b.name}, {"points", b.points}, {"cells", b.cells}, {"tets", b.tets}});
  }
  return {{"store", reader.directory()},
          {"format_version", m.format_version},
          {"source", m.source},
          {"created_by", m.created_by},
          {"settings", m.settings},
          {"blocks", blocks},
          {"amr_levels", m.amr_levels},
          {"amr_patches", m.amr_patches},
          {"domain", box_json(m.domain)},
          {"variables", variables},
          {"base_bytes", size_on_disk(reader.base_path())},
          {"bytes_on_disk", on_disk},
          {"steps", steps}};
}

std::string format_summary(const json& s) {
  std::string out;
  out += fmt::format("store        {}\n", s["store"].get<std::string>());
  out += fmt::format("format       hv-store version {}, made by {}\n",
                     s["format_version"].get<int>(), s["created_by"].get<std::string>());
  out += fmt::format("source       {}\n", s["source"].get<std::string>());
  std::string names;
  for (const json& v : s["variables"]) {
    names += fmt::format("{}{} ({})", names.empty() ? "" : ", ", v["name"].get<std::string>(),
                         v["association"].get<std::string>());
  }
  out += fmt::format("variables    {}\n", names);
  out += fmt::format("AMR          {} levels, {} patches\n", s["amr_levels"].get<int>(),
                     s["amr_patches"].get<uint64_t>());
  for (const json& b : s["blocks"]) {
    out += fmt::format("block        {}: {} points, {} cells, {} tets (step 0)\n",
                       b["name"].get<std::string>(), b["points"].get<uint64_t>(),
                       b["cells"].get<uint64_t>(), b["tets"].get<uint64_t>());
  }
  const json& steps = s["steps"];
  out += fmt::format("steps        {}", steps.size());
  if (!steps.empty()) {
    out += fmt::format(", t = {} .. {}", steps.front()["time"].get<double>(),
                       steps.back()["time"].get<double>());
  }
  out += "\n";
  out += fmt::format("on disk      {} (base chunk {})\n\n", format_bytes(s["bytes_on_disk"]),
                     format_bytes(s["base_bytes"]));
  out += fmt::format("{:>6} {:>8} {:>14} {:>12}  {}\n", "step", "source", "time", "bytes", "file");
  for (const json& st : steps) {
    out += fmt::format("{:>6} {:>8} {:>14.6g} {:>12}  {}\n", st["index"].get<int64_t>(),
                       st["source_index"].get<int64_t>(), st["time"].get<double>(),
                       format_bytes(st["bytes"]), st["file"].get<std::string>());
  }
  return out;
}

json inspect_step(const StoreReader& reader, size_t step) {
  const StepSummary summary = reader.read_summary(step);
  const Manifest& m = reader.manifest();
  json blocks = json::array();
  for (const StepSummaryBlock& b : summary.blocks) {
    json cells = json::object();
    for (int type = 0; type < 16; ++type) {
      if (b.cell_type_counts[type] > 0) cells[vtk_cell_type_name(type)] = b.cell_type_counts[type];
    }
    json block = {{"name", b.name},
                  {"cells", cells},
                  {"vertices", b.vertices},
                  {"steiner_points", b.vertices - b.source_points},
                  {"tets", b.tets},
                  {"boundary_triangles", b.boundary_triangles},
                  {"positions", position_mode_name(b.position_mode)},
                  {"topology", b.topology_mode == TopologyMode::delta ? "delta" : "full"},
                  {"removed_tets", b.removed_tets},
                  {"added_tets", b.added_tets},
                  {"neighbor_changes", b.neighbor_changes}};
    if (b.warped.any()) {
      const WarpedCellStats& w = b.warped;
      json listed = json::array();
      for (int64_t cell : w.listed)
        if (cell >= 0) listed.push_back(cell);
      block["warped_cells"] = {{"warped", w.warped},
                               {"split_otherwise", w.other_split},
                               {"centre_point", w.cell_point},
                               {"face_points", w.face_points},
                               {"left_out", w.dropped},
                               {"inverted", w.inverted},
                               {"followers", w.followers},
                               {"volume_share", w.warped_volume},
                               {"left_out_volume_share", w.dropped_volume},
                               {"worst_cell", w.worst_cell},
                               {"worst_value", w.worst_value},
                               {"first_cells", listed},
                               {"text", describe_warped_cells(w)}};
    }
    if (b.position_mode == PositionMode::rigid) {
      block["transform"] = {{"rotation", b.transform.rotation},
                            {"translation", b.transform.translation},
                            {"residual", b.rigid_residual}};
    }
    blocks.push_back(block);
  }
  // AMR levels from the first variable's patch table (the same patches for every variable).
  const StepProduct product = reader.read_product(step);
  std::map<int, std::pair<uint64_t, uint64_t>> levels;  // level -> (patches, cells)
  if (!product.variables.empty()) {
    for (const AmrPatchView& p : product.variables[0].patches) {
      uint64_t cells = 1;
      for (int a = 0; a < 3; ++a) {
        cells *= uint64_t(std::llround((p.bounds.hi[a] - p.bounds.lo[a]) / p.spacing[a]));
      }
      levels[p.level].first += 1;
      levels[p.level].second += cells;
    }
  }
  json amr = json::array();
  for (const auto& [level, counts] : levels) {
    amr.push_back({{"level", level}, {"patches", counts.first}, {"cells", counts.second}});
  }
  const std::vector<KdNode> nodes = combine_kd_stages(product.kd_stage1, product.kd_stage2);
  const std::vector<int> depth = node_depths(nodes);
  uint64_t leaves = 0, with_tet = 0;
  int max_depth = 0;
  double depth_sum = 0;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (!nodes[i].is_leaf() || depth[i] < 0) continue;
    ++leaves;
    with_tet += nodes[i].child_or_tet >= 0;
    max_depth = std::max(max_depth, depth[i]);
    depth_sum += depth[i];
  }
  json sections = json::array();
  const ChunkFile chunk = ChunkFile::open(reader.chunk_path(step));
  std::map<std::string, uint64_t> by_kind;
  for (const SectionEntry& e : chunk.sections()) {
    const std::string kind = section_kind_name(static_cast<SectionKind>(e.kind));
    const std::string variable = e.variable == kNoVariable ? "" : m.variables.at(e.variable).name;
    sections.push_back({{"kind", kind},
                        {"variable", variable},
                        {"bytes", e.size},
                        {"raw_bytes", e.raw_size},
                        {"codec", e.codec == uint32_t(Codec::zstd) ? "zstd" : "none"}});
    by_kind[kind] += e.size;
  }
  json values = json::array();
  for (size_t v = 0; v < summary.variables.size(); ++v) {
    values.push_back({{"name", m.variables[v].name},
                      {"min", summary.variables[v].value_min},
                      {"max", summary.variables[v].value_max},
                      {"gradients", summary.variables[v].has_gradients}});
  }
  // Table 2 of the paper: off-body solution, near-body grid (first step), grid delta,
  // near-body solution, KD nodes and size.
  auto kind_bytes = [&](const char* k) { return by_kind.count(k) ? by_kind[k] : uint64_t(0); };
  const json table2 = {
      {"off_body_solution_bytes", kind_bytes("amr_values") + kind_bytes("amr_patches")},
      {"near_body_grid_first_step_bytes", size_on_disk(reader.base_path())},
      {"near_body_grid_bytes", kind_bytes("positions") + kind_bytes("topology")},
      {"near_body_solution_bytes", kind_bytes("values") + kind_bytes("gradients")},
      {"kd_nodes", nodes.size()},
      {"kd_bytes", kind_bytes("kd_stage1") + kind_bytes("kd_stage2")}};
  return {{"step", step},
          {"source_index", summary.source_index},
          {"time", summary.time},
          {"blocks", blocks},
          {"variables", values},
          {"amr_levels", amr},
          {"kd_tree",
           {{"stage1_nodes", summary.kd_stage1_nodes},
            {"stage2_nodes", summary.kd_stage2_nodes},
            {"nodes", nodes.size()},
            {"leaves", leaves},
            {"leaves_with_start_tet", with_tet},
            {"max_depth", max_depth},
            {"mean_leaf_depth", leaves ? depth_sum / double(leaves) : 0.0}}},
          {"counters",
           {{"flipped_cells", summary.counters.flipped_cells},
            {"steiner_points", summary.counters.steiner_points},
            {"gradient_widened", summary.counters.gradient_widened},
            {"gradient_fallbacks", summary.counters.gradient_fallbacks},
            {"cell_to_point_arrays", summary.counters.cell_to_point_arrays}}},
          {"sections", sections},
          {"chunk_bytes", chunk.header().file_size},
          {"table2", table2}};
}

std::string format_step(const json& d) {
  std::string out = fmt::format("step {} (source step {}, t = {})\n", d["step"].get<size_t>(),
                                d["source_index"].get<int64_t>(), d["time"].get<double>());
  for (const json& b : d["blocks"]) {
    std::string cells;
    for (const auto& [type, count] : b["cells"].items()) {
      cells += fmt::format("{}{} {}", cells.empty() ? "" : ", ", count.get<uint64_t>(), type);
    }
    out += fmt::format(
        "  block {}: cells {} -> {} tets ({} Steiner points), {} boundary "
        "triangles; positions {}, topology {} (-{} +{} tets, {} neighbour changes)\n",
        b["name"].get<std::string>(), cells.empty() ? "none" : cells, b["tets"].get<uint64_t>(),
        b["steiner_points"].get<uint64_t>(), b["boundary_triangles"].get<uint64_t>(),
        b["positions"].get<std::string>(), b["topology"].get<std::string>(),
        b["removed_tets"].get<uint64_t>(), b["added_tets"].get<uint64_t>(),
        b["neighbor_changes"].get<uint64_t>());
    if (b.contains("warped_cells"))
      out += fmt::format("    warped cells: {}\n", b["warped_cells"]["text"].get<std::string>());
    if (b.contains("transform")) {
      const json& t = b["transform"];
      out +=
          fmt::format("    rotation {}, translation {}, fit residual {:.3g}\n",
                      t["rotation"].dump(), t["translation"].dump(), t["residual"].get<double>());
    }
  }
  for (const json& v : d["variables"]) {
    out += fmt::format("  variable {}: {} .. {}{}\n", v["name"].get<std::string>(),
                       v["min"].get<float>(), v["max"].get<float>(),
                       v["gradients"].get<bool>() ? ", gradients" : "");
  }
  for (const json& l : d["amr_levels"]) {
    out += fmt::format("  AMR level {}: {} patches, {} cells\n", l["level"].get<int>(),
                       l["patches"].get<uint64_t>(), l["cells"].get<uint64_t>());
  }
  const json& kd = d["kd_tree"];
  out += fmt::format(
      "  KD-tree: {} nodes ({} stage 1, {} stage 2), {} leaves ({} with a start "
      "tet), depth max {} mean {:.2f}\n",
      kd["nodes"].get<uint64_t>(), kd["stage1_nodes"].get<uint64_t>(),
      kd["stage2_nodes"].get<uint64_t>(), kd["leaves"].get<uint64_t>(),
      kd["leaves_with_start_tet"].get<uint64_t>(), kd["max_depth"].get<int>(),
      kd["mean_leaf_depth"].get<double>());
  const json& c = d["counters"];
  out += fmt::format(
      "  counts: {} flipped cells, {} cell-to-point arrays, {} gradient fallbacks "
      "({} widened)\n",
      c["flipped_cells"].get<uint64_t>(), c["cell_to_point_arrays"].get<uint64_t>(),
      c["gradient_fallbacks"].get<uint64_t>(), c["gradient_widened"].get<uint64_t>());
  out += fmt::format("  sections ({} in the chunk):\n", format_bytes(d["chunk_bytes"]));
  for (const json& s : d["sections"]) {
    const std::string name =
        s["variable"].get<std::string>().empty()
            ? s["kind"].get<std::string>()
            : s["kind"].get<std::string>() + "[" + s["variable"].get<std::string>() + "]";
    out += fmt::format("    {:<28} {:>12} ({} raw, {})\n", name, format_bytes(s["bytes"]),
                       format_bytes(s["raw_bytes"]), s["codec"].get<std::string>());
  }
  const json& t = d["table2"];
  out += fmt::format(
      "  Table 2: off-body solution {}, near-body grid first step {}, grid {}, "
      "solution {}, KD {} nodes {}\n",
      format_bytes(t["off_body_solution_bytes"]),
      format_bytes(t["near_body_grid_first_step_bytes"]), format_bytes(t["near_body_grid_bytes"]),
      format_bytes(t["near_body_solution_bytes"]), t["kd_nodes"].get<uint64_t>(),
      format_bytes(t["kd_bytes"]));
  return out;
}

json inspect_kdtree(const StoreReader& reader, size_t step) {
  const StepProduct product = reader.read_product(step);
  const std::vector<KdNode> nodes = combine_kd_stages(product.kd_stage1, product.kd_stage2);
  const std::vector<int> depth = node_depths(nodes);
  std::vector<uint64_t> leaf_depths;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].is_leaf() && depth[i] >= 0) leaf_depths.push_back(uint64_t(depth[i]));
  }
  // Tets per stage-2 leaf: descend each centroid (left when below the split).
  std::vector<uint64_t> per_leaf(nodes.size(), 0);
  for (const StepBlock& block : product.blocks) {
    for (const Tet& t : block.tets) {
      Vec3f c = (block.positions[t.v[0]] + block.positions[t.v[1]] + block.positions[t.v[2]] +
                 block.positions[t.v[3]]) *
                0.25f;
      size_t i = 0;
      for (size_t guard = 0; !nodes.empty() && !nodes[i].is_leaf() && guard < nodes.size();
           ++guard) {
        const auto child = static_cast<size_t>(nodes[i].child_or_tet);
        i = c[int(nodes[i].axis())] < nodes[i].split ? child : child + 1;
      }
      if (!nodes.empty()) per_leaf[i] += 1;
    }
  }
  std::vector<uint64_t> tets_per_stage2_leaf;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].is_leaf() && nodes[i].child_or_tet >= 0)
      tets_per_stage2_leaf.push_back(per_leaf[i]);
  }
  return {{"step", step},
          {"leaf_depth", histogram(leaf_depths)},
          {"tets_per_stage2_leaf", histogram(tets_per_stage2_leaf)}};
}

std::string format_kdtree(const json& h) {
  std::string out;
  for (const char* key : {"leaf_depth", "tets_per_stage2_leaf"}) {
    out += std::string(key) == "leaf_depth" ? "leaf depth:\n" : "tetrahedra per stage-2 leaf:\n";
    uint64_t largest = 0;
    for (const json& b : h[key]) largest = std::max(largest, b["count"].get<uint64_t>());
    for (const json& b : h[key]) {
      out += fmt::format("  {:>6} {:>8} {}\n", b["value"].get<uint64_t>(),
                         b["count"].get<uint64_t>(), bar(b["count"], largest));
    }
  }
  return out;
}

}  // namespace hv
