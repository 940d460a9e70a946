// The VTK side of preprocessing: the variables of a series and preprocess_series, which reads
// the series' steps through the VTK importer and hands them to preprocess_source.
#include "import/vtk_source.h"

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/parse.h"

namespace hv {

namespace fs = std::filesystem;

std::vector<PreprocessVariable> select_variables(const Series& series,
                                                 const ImportOptions& options) {
  return select_variables(list_fields(series, 0), series.path, options);
}

std::vector<PreprocessVariable> select_variables(const std::vector<FieldInfo>& infos,
                                                 const std::string& source,
                                                 const ImportOptions& options) {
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
             source, names);
      }
    }
  } else {
    for (const FieldInfo& info : infos) {
      if (info.components == 1 && !info.blanking) add(info.name, info);
    }
  }
  for (const std::string& m : options.magnitudes) {
    const bool listed = std::any_of(variables.begin(), variables.end(),
                                    [&](const auto& v) { return v.name == m + suffix; });
    if (!listed && options.fields.empty() && !find_all(m, true)) {
      fail(ExitCode::usage, "--magnitudes: '{}' is not a vector field of {}", m, source);
    }
  }
  if (variables.empty()) {
    fail(ExitCode::invalid_input, "{}: no scalar field to preprocess (see --magnitudes)", source);
  }
  return variables;
}

PreprocessReport preprocess_series(const PreprocessOptions& options) {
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
  ImportOptions import = options.import;
  StepSource source;
  source.variables = select_variables(series, import);
  if (import.fields.empty()) {
    // Import only what is stored (magnitudes by their source vectors).
    for (const PreprocessVariable& v : source.variables) import.fields.push_back(v.name);
  }
  source.name = series.path;
  source.source_steps = source_steps;
  for (const SeriesStep& s : series.steps) source.times.push_back(s.time);
  source.settings = {{"series", fs::absolute(series.path).lexically_normal().string()},
                     {"fields", import.fields},
                     {"magnitudes", import.magnitudes},
                     {"skip_unsupported_cells", import.skip_unsupported_cells}};
  source.read = [&series, import](int64_t index, uint64_t* flipped_cells) {
    ImportStats stats;
    HybridStep step = read_step(series, size_t(index), import, &stats);
    *flipped_cells = stats.flipped_cells;
    return step;
  };
  return preprocess_source(source, options);
}

}  // namespace hv
