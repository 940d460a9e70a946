#include "mesh/tetrahedralize.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <string>

#include <fmt/format.h>

#include "core/error.h"
#include "core/parallel.h"
#include "mesh/cell_geometry.h"
#include "mesh/cell_split.h"
#include "mesh/warped_repair.h"

namespace hv {

namespace {

constexpr int kMaxListed = 5;  // cells named in an error message

// The split hv makes without repairs: the rule's cone, and for a hexahedron that has no
// positive one the fan from its centre. count 0 when neither is positive.
CellSplit standard_split(CellType type, const int32_t* global, const Vec3d* points,
                         double min_volume) {
  CellSplit split = rule_split(type, global);
  if (smallest_tet_volume(split, points) > min_volume) return split;
  if (type == CellType::hexahedron) {
    cone_split(type, rule_cuts(type, global), kCellPoint, false, split);
    split.point = points[kCellPoint];  // the mean of the nodes, as hv has always placed it
    split.point_param = Vec3d(0.5, 0.5, 0.5);
    if (smallest_tet_volume(split, points) > min_volume) return split;
  }
  return CellSplit{};
}

std::string cell_list(std::vector<uint64_t> cells, uint64_t count) {
  std::sort(cells.begin(), cells.end());
  if (cells.size() > kMaxListed) cells.resize(kMaxListed);
  std::string list = fmt::format("{}", fmt::join(cells, ", "));
  if (count > cells.size()) list += ", ...";
  return list;
}

[[noreturn]] void refuse(const NearBodyBlock& block, const std::vector<uint64_t>& cells,
                         uint64_t count) {
  fail(ExitCode::invalid_input,
       "block '{}': {} cell(s) cannot be split into positive tetrahedra (degenerate, inverted "
       "or badly warped): cells {}",
       block.name, count, cell_list(cells, count));
}

}  // namespace

TetBlock tetrahedralize(const NearBodyBlock& block, const TetrahedralizeOptions& options) {
  const uint64_t cell_count = block.cell_count();
  const uint64_t point_count = block.points.size();
  std::vector<double> volumes(cell_count);
  std::vector<uint8_t> warped_flag(cell_count, 0);
  std::vector<double> rule_ratio(cell_count, 0.0);  // warped cells: how negative the rule goes
  std::atomic<bool> bad_type{false};
  std::atomic<uint64_t> bad_type_cell{0};

  parallel_for(
      0, static_cast<int64_t>(cell_count),
      [&](int64_t c) {
        const auto cell = static_cast<uint64_t>(c);
        CellType type = CellType::tetra;
        int32_t global[8];
        Vec3d points[kSplitPoints];
        if (!load_split_cell(block, cell, type, global, points)) {
          bad_type_cell.store(cell);
          bad_type.store(true);
          return;
        }
        volumes[cell] = cell_signed_volume(type, points);
        const double min_volume = min_split_volume(type, points, volumes[cell]);
        if (standard_split(type, global, points, min_volume).count == 0) {
          warped_flag[cell] = 1;
          // Over the split's total |volume|, which a flat cell has too (unlike a volume).
          const CellSplit rule = rule_split(type, global);
          double total = 0.0;
          for (int t = 0; t < rule.count; ++t) {
            const int* v = rule.tets[t];
            total +=
                std::abs(tet_signed_volume(points[v[0]], points[v[1]], points[v[2]], points[v[3]]));
          }
          rule_ratio[cell] = smallest_tet_volume(rule, points) / std::max(total, 1e-300);
        }
      },
      1024);
  if (bad_type.load()) {
    const uint64_t cell = bad_type_cell.load();
    fail(ExitCode::invalid_input,
         "block '{}': cell {} ({}, {} nodes) is not a linear tetra, pyramid, wedge or hexahedron "
         "with valid point ids",
         block.name, cell, vtk_cell_type_name(block.cell_types[cell]), block.cell_size(cell));
  }

  // Warped cells: refused with --strict-cells or when too many for a mesh that is only warped,
  // else repaired (and the ones without any positive split left out, within a limit).
  std::vector<uint64_t> warped;
  double total_volume = 0.0, warped_volume = 0.0;
  for (uint64_t c = 0; c < cell_count; ++c) {
    total_volume += std::abs(volumes[c]);
    if (warped_flag[c]) {
      warped.push_back(c);
      warped_volume += std::abs(volumes[c]);
    }
  }
  TetBlock out;
  WarpedCellStats& stats = out.warped;
  stats.cells = cell_count;
  stats.warped = warped.size();
  RepairResult repair;
  if (!warped.empty()) {
    if (options.strict_cells || (warped.size() > kRepairAllowance &&
                                 double(warped.size()) > kRepairLimit * double(cell_count)))
      refuse(block, warped, warped.size());
    const auto max_dropped = static_cast<uint64_t>(kDropLimit * double(cell_count));
    repair = repair_warped_cells(block, warped, volumes, max_dropped);
    std::vector<uint64_t> dropped;
    double dropped_volume = 0.0, largest = -1.0;
    for (uint64_t c : warped) {
      const auto it = repair.splits.find(c);
      if (it == repair.splits.end() || it->second.count != 0) continue;
      dropped.push_back(c);
      dropped_volume += std::abs(volumes[c]);
      if (std::abs(volumes[c]) > largest) {
        largest = std::abs(volumes[c]);
        stats.worst_cell = static_cast<int64_t>(c);
      }
    }
    if (repair.gave_up || dropped_volume > kDropLimit * total_volume)
      refuse(block, dropped, repair.gave_up ? warped.size() : dropped.size());
    const double share = total_volume > 0 ? 1.0 / total_volume : 0.0;
    stats.other_split = repair.other_split;
    stats.cell_point = repair.cell_point;
    stats.face_points = repair.face_point_cells;
    stats.dropped = repair.dropped;
    stats.inverted = repair.inverted;
    stats.followers = repair.followers;
    stats.warped_volume = warped_volume * share;
    stats.dropped_volume = dropped_volume * share;
    if (stats.worst_cell >= 0) {
      stats.worst_value = largest * share;
    } else {
      for (uint64_t c : warped)
        if (stats.worst_cell < 0 || rule_ratio[c] < stats.worst_value) {
          stats.worst_cell = static_cast<int64_t>(c);
          stats.worst_value = rule_ratio[c];
        }
    }
    for (size_t i = 0; i < warped.size() && i < kWarpedCellsListed; ++i)
      stats.listed[i] = static_cast<int64_t>(warped[i]);
  }

  // Each cell's split: repaired cells and their followers from the repair, the others
  // recomputed (cheap, and deterministic) rather than stored.
  auto split_of = [&](uint64_t cell, CellType& type, int32_t* global, Vec3d* points) {
    load_split_cell(block, cell, type, global, points);
    const auto it = repair.splits.find(cell);
    if (it != repair.splits.end()) return it->second;
    return standard_split(type, global, points, min_split_volume(type, points, volumes[cell]));
  };
  std::vector<uint8_t> tet_counts(cell_count);
  std::vector<uint8_t> cell_point(cell_count);
  parallel_for(
      0, static_cast<int64_t>(cell_count),
      [&](int64_t c) {
        const auto cell = static_cast<uint64_t>(c);
        CellType type;
        int32_t global[8];
        Vec3d points[kSplitPoints];
        const CellSplit split = split_of(cell, type, global, points);
        tet_counts[cell] = static_cast<uint8_t>(split.count);
        cell_point[cell] = split.cell_point ? 1 : 0;
      },
      1024);

  // Prefix sums give each cell its slot in the output: centre points in cell order, then the
  // face points in the order the repair made them.
  std::vector<uint64_t> tet_start(cell_count + 1, 0);
  std::vector<uint64_t> point_start(cell_count + 1, 0);
  for (uint64_t c = 0; c < cell_count; ++c) {
    tet_start[c + 1] = tet_start[c] + tet_counts[c];
    point_start[c + 1] = point_start[c] + cell_point[c];
  }
  const uint64_t cell_points = point_start[cell_count];
  const uint64_t steiner_count = cell_points + repair.face_points.size();
  HV_CHECK_MSG(point_count + steiner_count <= static_cast<uint64_t>(INT32_MAX) &&
                   tet_start[cell_count] <= static_cast<uint64_t>(INT32_MAX),
               "block '{}' is too large for 32-bit tetrahedron and vertex ids", block.name);
  std::unordered_map<QuadKey, int32_t, QuadKeyHash> face_point_id;
  for (size_t i = 0; i < repair.face_points.size(); ++i)
    face_point_id[repair.face_points[i].first] =
        static_cast<int32_t>(point_count + cell_points + i);

  out.source_point_count = point_count;
  out.points = block.points;
  out.points.resize(point_count + steiner_count);
  out.tets.resize(tet_start[cell_count]);
  out.tet_cell.resize(tet_start[cell_count]);
  out.steiner_cell.resize(steiner_count);
  // Source nodes of each Steiner point: a cell's nodes, or a quad's 4.
  std::vector<uint32_t> source_count(steiner_count, 4);
  for (uint64_t c = 0; c < cell_count; ++c)
    if (cell_point[c]) source_count[point_start[c]] = static_cast<uint32_t>(block.cell_size(c));
  out.steiner_offsets.assign(steiner_count + 1, 0);
  for (uint64_t s = 0; s < steiner_count; ++s)
    out.steiner_offsets[s + 1] = out.steiner_offsets[s] + source_count[s];
  out.steiner_nodes.resize(out.steiner_offsets.back());
  out.steiner_weights.resize(out.steiner_offsets.back());
  for (size_t i = 0; i < repair.face_points.size(); ++i) {
    const QuadKey& key = repair.face_points[i].first;
    const uint64_t s = cell_points + i;
    Vec3d centre;
    for (int k = 0; k < 4; ++k) {
      out.steiner_nodes[out.steiner_offsets[s] + k] = key[k];
      out.steiner_weights[out.steiner_offsets[s] + k] = 0.25;
      centre += block.points[static_cast<size_t>(key[k])];
    }
    out.points[point_count + s] = centre * 0.25;
    out.steiner_cell[s] = static_cast<int32_t>(repair.face_points[i].second);
  }

  parallel_for(
      0, static_cast<int64_t>(cell_count),
      [&](int64_t c) {
        const auto cell = static_cast<uint64_t>(c);
        CellType type;
        int32_t global[kSplitPoints];
        Vec3d points[kSplitPoints];
        const CellSplit split = split_of(cell, type, global, points);
        if (split.cell_point) {
          const uint64_t s = point_start[cell];
          out.points[point_count + s] = split.point;
          out.steiner_cell[s] = static_cast<int32_t>(cell);
          const int nodes = block.cell_size(cell);
          const int32_t* ids = block.cell_nodes(cell);
          std::copy(ids, ids + nodes,
                    out.steiner_nodes.begin() + static_cast<int64_t>(out.steiner_offsets[s]));
          shape_weights(type, split.point_param, &out.steiner_weights[out.steiner_offsets[s]]);
          global[kCellPoint] = static_cast<int32_t>(point_count + s);
        }
        if (split.face_points != 0) {
          const CellFaces& faces = cell_faces(type);
          for (int f = 0; f < faces.count; ++f)
            if (split.face_points & (1u << f))
              global[kFacePoint + f] = face_point_id.at(quad_key(global, faces.nodes[f]));
        }
        for (int t = 0; t < split.count; ++t) {
          const uint64_t slot = tet_start[cell] + static_cast<uint64_t>(t);
          for (int i = 0; i < 4; ++i) out.tets[slot].v[i] = global[split.tets[t][i]];
          out.tet_cell[slot] = static_cast<int32_t>(cell);
        }
      },
      1024);
  return out;
}

std::vector<float> extend_to_steiner_points(const TetBlock& tets, const NearBodyBlock& block,
                                            const std::vector<float>& point_values) {
  HV_CHECK_MSG(point_values.size() == tets.source_point_count,
               "block '{}': {} point values for {} points", block.name, point_values.size(),
               tets.source_point_count);
  std::vector<float> values(tets.points.size());
  std::copy(point_values.begin(), point_values.end(), values.begin());
  for (size_t s = 0; s + 1 < tets.steiner_offsets.size(); ++s) {
    double sum = 0.0;
    for (uint32_t k = tets.steiner_offsets[s]; k < tets.steiner_offsets[s + 1]; ++k)
      sum += tets.steiner_weights[k] * point_values[static_cast<size_t>(tets.steiner_nodes[k])];
    values[tets.source_point_count + s] = static_cast<float>(sum);
  }
  return values;
}

}  // namespace hv
