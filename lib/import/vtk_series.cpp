#include "import/vtk_series.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "import/field_tools.h"
#include "import/vtk_read.h"
#include "import/vtk_xml_scan.h"

namespace hv {

namespace {

std::string extension_of(const std::string& path) {
  const size_t slash = path.rfind('/');
  const size_t dot = path.rfind('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// One DataSet entry of the .pvd.
struct PvdEntry {
  double time = 0;
  int part = 0;
  std::string file;
  std::string name;
  int line = 0;
};

// What a step's parts are, to compare steps with each other.
std::string describe_parts(const SeriesStep& step) {
  std::string text;
  for (size_t i = 0; i < step.near_body_files.size(); ++i)
    text += fmt::format("{}'{}' ({})", text.empty() ? "" : ", ", step.near_body_names[i],
                        extension_of(step.near_body_files[i]));
  if (!step.amr_file.empty()) text += fmt::format("{}AMR (.vthb)", text.empty() ? "" : ", ");
  return text.empty() ? "nothing" : text;
}

// The arrays and block names of a step as its files declare them (markup only).
struct StepLayout {
  struct Block {
    std::string name;
    std::string file;
    std::set<ArraySignature> arrays;
  };
  std::vector<Block> blocks;
  std::string amr_file;  // the first patch's file
  std::set<ArraySignature> amr_arrays;
  bool has_amr = false;
};

StepLayout scan_step_layout(const SeriesStep& step) {
  StepLayout layout;
  for (size_t i = 0; i < step.near_body_files.size(); ++i) {
    const std::string& file = step.near_body_files[i];
    std::vector<std::pair<std::string, std::string>> leaves;  // file, name
    if (extension_of(file) == ".vtm") {
      for (const VtmLeaf& leaf : vtm_leaves(file, step.near_body_names[i]))
        leaves.emplace_back(leaf.file, leaf.name);
    } else {
      leaves.emplace_back(file, step.near_body_names[i]);
    }
    for (const auto& [leaf_file, leaf_name] : leaves) {
      const VtkXmlFile head = scan_vtk_xml(leaf_file, "UnstructuredGrid", "near-body block");
      const auto arrays = declared_arrays(head);
      layout.blocks.push_back({leaf_name, leaf_file, {arrays.begin(), arrays.end()}});
    }
  }
  if (!step.amr_file.empty()) {
    const VthbLayout amr = vthb_layout(step.amr_file);
    const VtkXmlFile head =
        scan_vtk_xml(amr.patches.front().file, "ImageData", "AMR patch of " + step.amr_file);
    const auto arrays = declared_arrays(head);
    layout.amr_file = amr.patches.front().file;
    layout.amr_arrays = {arrays.begin(), arrays.end()};
    layout.has_amr = true;
  }
  return layout;
}

std::string describe_arrays(const std::set<ArraySignature>& arrays) {
  std::string text;
  for (const ArraySignature& a : arrays)
    text += fmt::format("{}{} ({} {})", text.empty() ? "" : ", ", a.name,
                        association_name(a.association), a.components);
  return text.empty() ? "none" : text;
}

}  // namespace

Series open_series(const std::string& pvd_path) {
  const VtkXmlFile file = scan_vtk_xml(pvd_path, "Collection", "series index (.pvd)");
  const std::string directory = directory_of(pvd_path);
  std::vector<PvdEntry> entries;
  for (const XmlTag& tag : file.tags) {
    if (tag.closing || tag.name != "DataSet") continue;
    PvdEntry entry;
    entry.line = tag.line;
    const std::string& time_text = tag.require("timestep", pvd_path);
    size_t used = 0;
    try {
      entry.time = std::stod(time_text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != time_text.size() || !std::isfinite(entry.time))
      fail(ExitCode::invalid_input, "{}:{}: timestep '{}' is not a finite number", pvd_path,
           tag.line, time_text);
    if (const std::string* part = tag.find("part")) {
      try {
        entry.part = std::stoi(*part, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != part->size() || entry.part < 0)
        fail(ExitCode::invalid_input, "{}:{}: part '{}' is not a non-negative integer", pvd_path,
             tag.line, *part);
    }
    const std::string& name = tag.require("file", pvd_path);
    if (name.empty()) fail(ExitCode::invalid_input, "{}:{}: empty file name", pvd_path, tag.line);
    entry.file = join_path(directory, name);
    if (const std::string* block_name = tag.find("name")) entry.name = *block_name;
    const std::string ext = extension_of(entry.file);
    if (ext != ".vtu" && ext != ".vtm" && ext != ".vthb")
      fail(ExitCode::invalid_input,
           "{}:{}: '{}' is not a near-body .vtu/.vtm or an AMR .vthb file (hv reads those)",
           pvd_path, tag.line, name);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(entry.file, ec))
      fail(ExitCode::invalid_input, "{}:{}: file '{}' does not exist", pvd_path, tag.line,
           entry.file);
    entries.push_back(std::move(entry));
  }
  if (entries.empty())
    fail(ExitCode::invalid_input, "{}: the collection holds no DataSet entries", pvd_path);

  // Group by timestep, in time order (stable, so parts keep their order).
  std::stable_sort(entries.begin(), entries.end(),
                   [](const PvdEntry& a, const PvdEntry& b) { return a.time < b.time; });
  Series series;
  series.path = pvd_path;
  std::vector<int> first_lines;
  for (size_t i = 0; i < entries.size();) {
    size_t j = i;
    while (j < entries.size() && entries[j].time == entries[i].time) ++j;
    SeriesStep step;
    step.time = entries[i].time;
    std::map<int, const PvdEntry*> near_body;
    const PvdEntry* amr = nullptr;
    for (size_t k = i; k < j; ++k) {
      const PvdEntry& e = entries[k];
      if (extension_of(e.file) == ".vthb") {
        if (amr != nullptr)
          fail(ExitCode::invalid_input,
               "{}:{}: a second AMR file at time {} (the first is on line {}); a step has at "
               "most one .vthb",
               pvd_path, e.line, e.time, amr->line);
        amr = &e;
      } else if (!near_body.emplace(e.part, &e).second) {
        fail(ExitCode::invalid_input, "{}:{}: part {} appears twice at time {} (line {})", pvd_path,
             e.line, e.part, e.time, near_body[e.part]->line);
      }
    }
    for (const auto& [part, e] : near_body) {
      step.near_body_files.push_back(e->file);
      step.near_body_names.push_back(e->name.empty() ? fmt::format("part{}", part) : e->name);
    }
    if (amr != nullptr) step.amr_file = amr->file;
    first_lines.push_back(entries[i].line);
    series.steps.push_back(std::move(step));
    i = j;
  }

  // Every step has the same parts as the first.
  const SeriesStep& first = series.steps.front();
  for (size_t s = 1; s < series.steps.size(); ++s) {
    const SeriesStep& step = series.steps[s];
    bool same = step.near_body_names == first.near_body_names &&
                step.amr_file.empty() == first.amr_file.empty();
    for (size_t b = 0; same && b < step.near_body_files.size(); ++b)
      same = extension_of(step.near_body_files[b]) == extension_of(first.near_body_files[b]);
    if (!same)
      fail(ExitCode::invalid_input,
           "{}:{}: the step at time {} has parts {}, but the first step (time {}) has {}", pvd_path,
           first_lines[s], step.time, describe_parts(step), first.time, describe_parts(first));
  }
  return series;
}

std::vector<FieldInfo> list_fields(const Series& series, size_t step) {
  if (step >= series.steps.size())
    fail(ExitCode::usage, "{}: step {} does not exist ({} steps)", series.path, step,
         series.steps.size());
  const StepLayout layout = scan_step_layout(series.steps[step]);
  std::map<std::pair<std::string, Association>, FieldInfo> fields;
  auto add = [&](const ArraySignature& a, bool near_body) {
    FieldInfo& info = fields[{a.name, a.association}];
    info.name = a.name;
    info.association = a.association;
    info.components = a.components;
    (near_body ? info.near_body : info.amr) = true;
  };
  for (const auto& block : layout.blocks)
    for (const ArraySignature& a : block.arrays) add(a, true);
  for (const ArraySignature& a : layout.amr_arrays) add(a, false);
  std::vector<FieldInfo> out;
  for (auto& entry : fields) out.push_back(std::move(entry.second));
  return out;
}

HybridStep read_step(const Series& series, size_t step_index, const ImportOptions& options,
                     ImportStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  if (step_index >= series.steps.size())
    fail(ExitCode::usage, "{}: step {} does not exist ({} steps)", series.path, step_index,
         series.steps.size());
  const SeriesStep& source = series.steps[step_index];
  const std::string where =
      fmt::format("{} (step {}, time {})", series.path, step_index, source.time);

  // The step's markup first: arrays agree within the step and with step 0 before any heavy
  // data is read, and the requested fields exist.
  const StepLayout layout = scan_step_layout(source);
  for (size_t b = 1; b < layout.blocks.size(); ++b)
    if (layout.blocks[b].arrays != layout.blocks.front().arrays)
      fail(ExitCode::invalid_input,
           "{}: block '{}' has arrays [{}] but block '{}' ({}) has [{}]; the blocks of a step "
           "must carry the same fields",
           layout.blocks[b].file, layout.blocks[b].name, describe_arrays(layout.blocks[b].arrays),
           layout.blocks.front().name, layout.blocks.front().file,
           describe_arrays(layout.blocks.front().arrays));
  if (!layout.blocks.empty() && layout.has_amr)
    for (const ArraySignature& a : layout.blocks.front().arrays)
      for (const ArraySignature& b : layout.amr_arrays)
        if (a.name == b.name && a.components != b.components)
          fail(ExitCode::invalid_input,
               "{}: '{}' has {} components off the body ({}) but {} near it ({})", where, a.name,
               b.components, layout.amr_file, a.components, layout.blocks.front().file);
  if (step_index != 0) {
    const StepLayout reference = scan_step_layout(series.steps.front());
    std::vector<std::string> names, reference_names;
    for (const auto& b : layout.blocks) names.push_back(b.name);
    for (const auto& b : reference.blocks) reference_names.push_back(b.name);
    if (names != reference_names)
      fail(ExitCode::invalid_input, "{}: blocks [{}] differ from step 0's [{}]", where,
           fmt::join(names, ", "), fmt::join(reference_names, ", "));
    if (!layout.blocks.empty() && layout.blocks.front().arrays != reference.blocks.front().arrays)
      fail(ExitCode::invalid_input, "{}: arrays [{}] differ from step 0's [{}] ({})",
           layout.blocks.front().file, describe_arrays(layout.blocks.front().arrays),
           describe_arrays(reference.blocks.front().arrays), reference.blocks.front().file);
    if (layout.has_amr && layout.amr_arrays != reference.amr_arrays)
      fail(ExitCode::invalid_input, "{}: AMR arrays [{}] differ from step 0's [{}] ({})",
           layout.amr_file, describe_arrays(layout.amr_arrays),
           describe_arrays(reference.amr_arrays), reference.amr_file);
  }

  ArrayWanted wanted;
  if (!options.fields.empty()) {
    wanted.all = false;
    std::set<std::string> available;
    for (const auto& b : layout.blocks)
      for (const auto& a : b.arrays) available.insert(a.name);
    for (const auto& a : layout.amr_arrays) available.insert(a.name);
    for (const std::string& field : options.fields) {
      bool found = available.count(field) > 0;
      for (const std::string& v : options.magnitudes)
        if (field == v + "_magnitude" && available.count(v) > 0) {
          wanted.names.insert(v);
          found = true;
        }
      if (!found) {
        std::string list;
        for (const std::string& a : available) list += (list.empty() ? "" : ", ") + a;
        fail(ExitCode::invalid_input, "{}: no field '{}' (the step has: {})", where, field,
             list.empty() ? "no arrays" : list);
      }
      wanted.names.insert(field);
    }
  }
  for (const std::string& v : options.magnitudes) {
    bool found = false;
    for (const auto& b : layout.blocks)
      for (const auto& a : b.arrays) found = found || a.name == v;
    for (const auto& a : layout.amr_arrays) found = found || a.name == v;
    if (!found)
      fail(ExitCode::invalid_input, "{}: no vector field '{}' to take the magnitude of", where, v);
  }

  HybridStep step;
  step.index = static_cast<int64_t>(step_index);
  step.time = source.time;
  FileCounters counters;
  for (const auto& block_layout : layout.blocks) {
    NearBodyBlock block = read_vtu_block(block_layout.file, block_layout.name, wanted,
                                         options.skip_unsupported_cells, counters);
    add_magnitudes(block.arrays, options.magnitudes, block_layout.file);
    keep_fields(block.arrays, options.fields);
    step.blocks.push_back(std::move(block));
  }
  if (!source.amr_file.empty()) {
    step.amr = read_vthb(source.amr_file, wanted);
    for (AmrPatch& patch : step.amr.patches) {
      add_magnitudes(patch.arrays, options.magnitudes, source.amr_file);
      keep_fields(patch.arrays, options.fields);
    }
  }
  require_valid(step, where, CellVolumeCheck::leave_to_tetrahedralization);
  if (counters.flipped_cells > 0)
    spdlog::info("{}: fixed the orientation of {} cells (negative signed volume)", where,
                 counters.flipped_cells);
  if (stats != nullptr) {
    stats->flipped_cells += counters.flipped_cells;
    stats->skipped_cells += counters.skipped_cells;
    stats->blanked_cells += counters.blanked_cells;
    stats->seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return step;
}

}  // namespace hv
