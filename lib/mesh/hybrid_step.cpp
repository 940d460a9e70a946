#include "mesh/hybrid_step.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include <fmt/format.h>

#include "core/error.h"
#include "mesh/cell_geometry.h"

namespace hv {

const char* association_name(Association association) {
  return association == Association::point ? "point" : "cell";
}

const DataArray* find_array(const std::vector<DataArray>& arrays, const std::string& name) {
  for (const DataArray& a : arrays)
    if (a.name == name) return &a;
  return nullptr;
}

void NearBodyBlock::add_cell(CellType type, std::initializer_list<int32_t> ids) {
  add_cell(static_cast<uint8_t>(type), ids.begin(), static_cast<int>(ids.size()));
}

void NearBodyBlock::add_cell(uint8_t vtk_type, const int32_t* ids, int count) {
  cell_types.push_back(vtk_type);
  connectivity.insert(connectivity.end(), ids, ids + count);
  cell_offsets.push_back(static_cast<int64_t>(connectivity.size()));
}

IndexBox IndexBox::intersect(const IndexBox& o) const {
  IndexBox r;
  for (int a = 0; a < 3; ++a) {
    r.lo[a] = std::max(lo[a], o.lo[a]);
    r.hi[a] = std::min(hi[a], o.hi[a]);
  }
  return r;
}

static int32_t floor_div(int32_t a, int32_t b) {
  return a >= 0 ? a / b : -((-a + b - 1) / b);
}

IndexBox IndexBox::coarsened(int ratio) const {
  IndexBox r;
  for (int a = 0; a < 3; ++a) {
    r.lo[a] = floor_div(lo[a], ratio);
    r.hi[a] = floor_div(hi[a], ratio);
  }
  return r;
}

IndexBox IndexBox::refined(int ratio) const {
  IndexBox r;
  for (int a = 0; a < 3; ++a) {
    r.lo[a] = lo[a] * ratio;
    r.hi[a] = (hi[a] + 1) * ratio - 1;
  }
  return r;
}

bool IndexBox::contains(const IndexBox& o) const {
  for (int a = 0; a < 3; ++a)
    if (o.lo[a] < lo[a] || o.hi[a] > hi[a]) return false;
  return true;
}

int64_t AmrPatch::expected_tuples(Association association) const {
  if (box.empty()) return 0;
  const auto d = box.cell_dims();
  if (association == Association::cell) return int64_t(d[0]) * d[1] * d[2];
  return int64_t(d[0] + 1) * (d[1] + 1) * (d[2] + 1);
}

int32_t AmrHierarchy::level_count() const {
  int32_t levels = 0;
  for (const AmrPatch& p : patches) levels = std::max(levels, p.level + 1);
  return levels;
}

int32_t AmrHierarchy::ratio_to_level(int32_t level) const {
  int32_t r = 1;
  for (int32_t l = 0; l < level && l < static_cast<int32_t>(refinement_ratios.size()); ++l)
    r *= refinement_ratios[static_cast<size_t>(l)];
  return r;
}

Vec3d AmrHierarchy::level_spacing(int32_t level) const {
  return spacing / static_cast<double>(ratio_to_level(level));
}

Box3d AmrHierarchy::patch_bounds(const AmrPatch& patch) const {
  const Vec3d h = level_spacing(patch.level);
  Box3d b;
  b.lo = origin + Vec3d(patch.box.lo[0], patch.box.lo[1], patch.box.lo[2]) * h;
  b.hi = origin + Vec3d(patch.box.hi[0] + 1, patch.box.hi[1] + 1, patch.box.hi[2] + 1) * h;
  return b;
}

uint64_t AmrHierarchy::cell_count() const {
  uint64_t cells = 0;
  for (const AmrPatch& p : patches) cells += static_cast<uint64_t>(p.box.cell_count());
  return cells;
}

namespace {

constexpr int kFirstIds = 5;  // how many element ids a message lists

std::string prefix(const std::string& source) {
  return source.empty() ? "" : source + ": ";
}

// Collects ids of elements with the same defect and reports them as one message.
struct IdList {
  uint64_t count = 0;
  std::vector<uint64_t> first;
  void add(uint64_t id) {
    if (first.size() < kFirstIds) first.push_back(id);
    ++count;
  }
  std::string text() const {
    std::string s = fmt::format("{}", fmt::join(first, ", "));
    if (count > first.size()) s += ", ...";
    return s;
  }
};

void check_arrays(const std::vector<DataArray>& arrays, uint64_t point_tuples, uint64_t cell_tuples,
                  const std::string& where, std::vector<std::string>& problems) {
  std::unordered_set<std::string> names;
  for (const DataArray& a : arrays) {
    if (a.name.empty()) problems.push_back(fmt::format("{}: an array has no name", where));
    if (!names.insert(a.name + association_name(a.association)).second)
      problems.push_back(fmt::format("{}: array '{}' appears twice", where, a.name));
    if (a.components < 1) {
      problems.push_back(
          fmt::format("{}: array '{}' has {} components", where, a.name, a.components));
      continue;
    }
    const uint64_t expected = a.association == Association::point ? point_tuples : cell_tuples;
    if (a.values.size() % static_cast<uint64_t>(a.components) != 0 || a.tuple_count() != expected)
      problems.push_back(fmt::format(
          "{}: {} array '{}' has {} values ({} components), expected {} tuples", where,
          association_name(a.association), a.name, a.values.size(), a.components, expected));
    IdList bad;
    for (uint64_t i = 0; i < a.values.size(); ++i)
      if (!std::isfinite(a.values[i])) bad.add(i / static_cast<uint64_t>(a.components));
    if (bad.count > 0)
      problems.push_back(fmt::format("{}: array '{}' has {} non-finite values (tuples {})", where,
                                     a.name, bad.count, bad.text()));
  }
}

void validate_block(const NearBodyBlock& block, size_t block_index, const std::string& pre,
                    CellVolumeCheck volumes, std::vector<std::string>& problems) {
  const std::string where =
      fmt::format("{}block {} '{}'", pre, block_index, block.name.empty() ? "?" : block.name);
  const uint64_t point_count = block.points.size();
  const uint64_t cell_count = block.cell_count();
  if (cell_count == 0 || point_count == 0) {
    problems.push_back(
        fmt::format("{}: empty block ({} points, {} cells)", where, point_count, cell_count));
    return;
  }
  if (point_count > static_cast<uint64_t>(INT32_MAX))
    problems.push_back(
        fmt::format("{}: {} points exceed the 32-bit index range", where, point_count));
  IdList bad_points;
  for (uint64_t i = 0; i < point_count; ++i)
    if (!is_finite(block.points[i])) bad_points.add(i);
  if (bad_points.count > 0)
    problems.push_back(fmt::format("{}: {} points with non-finite coordinates (points {})", where,
                                   bad_points.count, bad_points.text()));
  if (block.cell_offsets.size() != cell_count + 1 || block.cell_offsets.front() != 0 ||
      block.cell_offsets.back() != static_cast<int64_t>(block.connectivity.size())) {
    problems.push_back(
        fmt::format("{}: cell offsets ({}) do not match {} cells and {} connectivity entries",
                    where, block.cell_offsets.size(), cell_count, block.connectivity.size()));
    return;
  }
  IdList unsupported, wrong_size, out_of_range, inverted, degenerate;
  int first_unsupported_type = -1;
  for (uint64_t c = 0; c < cell_count; ++c) {
    const auto type = cell_type_from_vtk(block.cell_types[c]);
    if (!type) {
      if (first_unsupported_type < 0) first_unsupported_type = block.cell_types[c];
      unsupported.add(c);
      continue;
    }
    const int size = block.cell_size(c);
    if (size != cell_node_count(*type)) {
      wrong_size.add(c);
      continue;
    }
    const int32_t* ids = block.cell_nodes(c);
    bool in_range = true;
    Vec3d nodes[8];
    for (int k = 0; k < size; ++k) {
      if (ids[k] < 0 || static_cast<uint64_t>(ids[k]) >= point_count) {
        in_range = false;
        break;
      }
      nodes[k] = block.points[static_cast<size_t>(ids[k])];
    }
    if (!in_range) {
      out_of_range.add(c);
      continue;
    }
    if (volumes != CellVolumeCheck::reject) continue;
    const double volume = cell_signed_volume(*type, nodes);
    if (!(std::abs(volume) > flat_cell_volume(*type, nodes)))
      degenerate.add(c);
    else if (volume < 0)
      inverted.add(c);
  }
  if (unsupported.count > 0)
    problems.push_back(
        fmt::format("{}: {} cells of unsupported type (first: '{}', VTK id {}; cells {})", where,
                    unsupported.count, vtk_cell_type_name(first_unsupported_type),
                    first_unsupported_type, unsupported.text()));
  if (wrong_size.count > 0)
    problems.push_back(
        fmt::format("{}: {} cells with the wrong number of nodes for their type (cells {})", where,
                    wrong_size.count, wrong_size.text()));
  if (out_of_range.count > 0)
    problems.push_back(fmt::format("{}: {} cells with a vertex index outside 0..{} (cells {})",
                                   where, out_of_range.count, point_count - 1,
                                   out_of_range.text()));
  if (inverted.count > 0)
    problems.push_back(fmt::format("{}: {} inverted cells (negative volume; cells {})", where,
                                   inverted.count, inverted.text()));
  if (degenerate.count > 0)
    problems.push_back(fmt::format("{}: {} zero-volume cells (cells {})", where, degenerate.count,
                                   degenerate.text()));
  check_arrays(block.arrays, point_count, cell_count, where, problems);
}

void validate_amr(const AmrHierarchy& amr, const std::string& pre,
                  std::vector<std::string>& problems) {
  const std::string where = pre + "AMR";
  if (!(amr.spacing.x > 0 && amr.spacing.y > 0 && amr.spacing.z > 0) || !is_finite(amr.spacing) ||
      !is_finite(amr.origin)) {
    problems.push_back(
        fmt::format("{}: level-0 spacing ({}, {}, {}) must be positive and finite, "
                    "origin finite",
                    where, amr.spacing.x, amr.spacing.y, amr.spacing.z));
    return;
  }
  const int32_t levels = amr.level_count();
  bool has_level0 = false;
  for (const AmrPatch& p : amr.patches) has_level0 |= p.level == 0;
  if (!has_level0)
    problems.push_back(fmt::format("{}: no patch on level 0 (empty hierarchy)", where));
  if (static_cast<int32_t>(amr.refinement_ratios.size()) < levels - 1)
    problems.push_back(fmt::format("{}: {} levels but only {} refinement ratios", where, levels,
                                   amr.refinement_ratios.size()));
  for (size_t l = 0; l < amr.refinement_ratios.size(); ++l)
    if (amr.refinement_ratios[l] < 2)
      problems.push_back(fmt::format("{}: refinement ratio {} of level {} must be at least 2",
                                     where, amr.refinement_ratios[l], l));
  std::vector<std::vector<size_t>> by_level(static_cast<size_t>(std::max(levels, 0)));
  for (size_t i = 0; i < amr.patches.size(); ++i) {
    const AmrPatch& p = amr.patches[i];
    const std::string pw = fmt::format("{} patch {} (level {})", where, i, p.level);
    if (p.level < 0) {
      problems.push_back(fmt::format("{}: negative level", pw));
      continue;
    }
    if (p.box.empty()) {
      problems.push_back(fmt::format("{}: empty index box", pw));
      continue;
    }
    by_level[static_cast<size_t>(p.level)].push_back(i);
    if (p.level > 0 && static_cast<size_t>(p.level - 1) < amr.refinement_ratios.size()) {
      const int32_t r = amr.refinement_ratios[static_cast<size_t>(p.level - 1)];
      bool aligned = r >= 2;
      for (int a = 0; a < 3 && aligned; ++a)
        aligned = (p.box.lo[a] % r == 0) && ((p.box.hi[a] + 1) % r == 0);
      if (!aligned)
        problems.push_back(fmt::format(
            "{}: box [{},{},{}]-[{},{},{}] is not aligned to the "
            "refinement ratio {}",
            pw, p.box.lo[0], p.box.lo[1], p.box.lo[2], p.box.hi[0], p.box.hi[1], p.box.hi[2], r));
    }
    check_arrays(p.arrays, static_cast<uint64_t>(p.expected_tuples(Association::point)),
                 static_cast<uint64_t>(p.expected_tuples(Association::cell)), pw, problems);
  }
  // Same-level patches must not overlap; a fine patch must lie inside its parent level.
  for (size_t level = 0; level < by_level.size(); ++level) {
    const auto& ids = by_level[level];
    for (size_t a = 0; a < ids.size(); ++a)
      for (size_t b = a + 1; b < ids.size(); ++b)
        if (!amr.patches[ids[a]].box.intersect(amr.patches[ids[b]].box).empty())
          problems.push_back(fmt::format("{}: patches {} and {} of level {} overlap", where, ids[a],
                                         ids[b], level));
    if (level == 0 || level - 1 >= amr.refinement_ratios.size()) continue;
    const int32_t r = amr.refinement_ratios[level - 1];
    if (r < 2) continue;
    for (size_t id : ids) {
      const IndexBox parent_box = amr.patches[id].box.coarsened(r);
      int64_t covered = 0;
      for (size_t parent : by_level[level - 1])
        covered += parent_box.intersect(amr.patches[parent].box).cell_count();
      if (covered < parent_box.cell_count())
        problems.push_back(
            fmt::format("{} patch {} (level {}): lies outside level {} ({} of {} "
                        "parent cells covered)",
                        where, id, level, level - 1, covered, parent_box.cell_count()));
    }
  }
}

}  // namespace

std::vector<std::string> validate(const HybridStep& step, const std::string& source,
                                  CellVolumeCheck volumes) {
  std::vector<std::string> problems;
  const std::string pre = prefix(source);
  if (step.blocks.empty() && step.amr.empty()) {
    problems.push_back(pre + "empty step: no near-body block and no AMR patch");
    return problems;
  }
  if (!std::isfinite(step.time)) problems.push_back(pre + "non-finite time value");
  std::unordered_set<std::string> names;
  for (size_t b = 0; b < step.blocks.size(); ++b) {
    validate_block(step.blocks[b], b, pre, volumes, problems);
    if (!step.blocks[b].name.empty() && !names.insert(step.blocks[b].name).second)
      problems.push_back(
          fmt::format("{}block {}: name '{}' is used twice", pre, b, step.blocks[b].name));
  }
  if (!step.amr.empty()) validate_amr(step.amr, pre, problems);
  return problems;
}

void require_valid(const HybridStep& step, const std::string& source, CellVolumeCheck volumes) {
  const std::vector<std::string> problems = validate(step, source, volumes);
  if (problems.empty()) return;
  constexpr size_t kShown = 10;
  std::string message = fmt::format("invalid hybrid grid ({} problem{}):", problems.size(),
                                    problems.size() == 1 ? "" : "s");
  for (size_t i = 0; i < problems.size() && i < kShown; ++i) message += "\n  " + problems[i];
  if (problems.size() > kShown)
    message += fmt::format("\n  ... and {} more", problems.size() - kShown);
  throw Error(ExitCode::invalid_input, message);
}

}  // namespace hv
