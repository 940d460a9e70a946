#include "import/paired_series.h"

#include <glob.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <set>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "core/parse.h"

namespace hv {

namespace fs = std::filesystem;

namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool has_glob(const std::string& text) {
  return text.find_first_of("*?[") != std::string::npos;
}

// Plotfile directories and .pvd files named by `items` (globs expanded, sorted by name).
std::vector<std::string> expand(const std::vector<std::string>& items) {
  std::vector<std::string> out;
  for (const std::string& item : items) {
    if (!has_glob(item)) {
      out.push_back(item);
      continue;
    }
    glob_t found{};
    const int rc = ::glob(item.c_str(), GLOB_MARK, nullptr, &found);
    std::vector<std::string> matches;
    for (size_t i = 0; rc == 0 && i < found.gl_pathc; ++i) {
      std::string path = found.gl_pathv[i];
      if (!path.empty() && path.back() == '/') path.pop_back();  // directories are marked
      // A glob like 'plt*' also meets stray files (plt00010.tar): plotfiles are directories
      // with a Header.
      std::error_code ec;
      if (fs::is_regular_file(fs::path(path) / "Header", ec) || lower_extension(path) == ".pvd")
        matches.push_back(path);
    }
    globfree(&found);
    if (matches.empty())
      fail(ExitCode::invalid_input,
           "--offbody '{}': no plotfile directory (with a Header) or .pvd matches", item);
    out.insert(out.end(), matches.begin(), matches.end());
  }
  return out;
}

std::string absolute(const std::string& path) {
  return fs::absolute(path).lexically_normal().string();
}

// The fields of the parts that exist in the part (magnitudes by their vectors).
std::vector<std::string> fields_in(const std::vector<FieldInfo>& infos,
                                   const std::vector<std::string>& fields,
                                   const std::vector<std::string>& magnitudes) {
  std::vector<std::string> out;
  for (const std::string& f : fields) {
    bool found = false;
    for (const FieldInfo& info : infos) {
      found = found || info.name == f;
      for (const std::string& m : magnitudes)
        found = found || (f == m + "_magnitude" && info.name == m);
    }
    if (found) out.push_back(f);
  }
  return out;
}

std::vector<std::string> magnitudes_in(const std::vector<FieldInfo>& infos,
                                       const std::vector<std::string>& magnitudes) {
  std::vector<std::string> out;
  for (const std::string& m : magnitudes)
    for (const FieldInfo& info : infos)
      if (info.name == m && info.components > 1) {
        out.push_back(m);
        break;
      }
  return out;
}

}  // namespace

bool is_cgns_path(const std::string& path) {
  const std::string ext = lower_extension(path);
  return ext == ".cgns" || ext == ".cgn" || ext == ".hdf" || ext == ".adf";
}

PairedSeries open_paired_series(const InputSpec& spec) {
  PairedSeries series;
  const std::string ext = lower_extension(spec.near_body);
  if (is_cgns_path(spec.near_body)) {
    series.near_is_cgns = true;
    series.cgns_near = open_cgns_series(spec.near_body);
    series.times = series.cgns_near.times;
  } else if (ext == ".pvd") {
    series.vtk_near = open_series(spec.near_body);
    for (const SeriesStep& s : series.vtk_near.steps) series.times.push_back(s.time);
    if (!spec.off_body.empty() && !series.vtk_near.steps.front().amr_file.empty())
      fail(ExitCode::usage,
           "{}: the series has its own AMR part (.vthb); --offbody would be a second",
           spec.near_body);
  } else {
    fail(ExitCode::usage,
         "{}: not a near-body series hv reads (a .pvd, or a CGNS file: .cgns, .cgn, .hdf, .adf)",
         spec.near_body);
  }
  series.name = spec.near_body;
  series.sources.push_back(absolute(spec.near_body));
  if (spec.off_body.empty()) {
    series.off_step.assign(series.times.size(), -1);
    return series;
  }

  const std::vector<std::string> items = expand(spec.off_body);
  std::vector<double> off_times;
  const bool pvd = std::any_of(items.begin(), items.end(),
                               [](const std::string& p) { return lower_extension(p) == ".pvd"; });
  if (pvd) {
    if (items.size() != 1)
      fail(ExitCode::usage, "--offbody: a .pvd off-body series comes alone ({} names given)",
           items.size());
    series.off_kind = PairedSeries::OffBody::vtk;
    series.vtk_off = open_series(items.front());
    for (const SeriesStep& s : series.vtk_off.steps) {
      if (!s.near_body_files.empty() || s.amr_file.empty())
        fail(ExitCode::invalid_input,
             "{}: an off-body series holds one AMR (.vthb) part per step and no near-body parts",
             items.front());
      off_times.push_back(s.time);
    }
    series.sources.push_back(absolute(items.front()));
    series.name += " + " + items.front();
  } else {
    series.off_kind = PairedSeries::OffBody::plotfiles;
    for (const std::string& dir : items) series.plotfiles.push_back(read_plotfile_header(dir));
    std::stable_sort(series.plotfiles.begin(), series.plotfiles.end(),
                     [](const PlotfileInfo& a, const PlotfileInfo& b) { return a.time < b.time; });
    for (size_t i = 0; i < series.plotfiles.size(); ++i) {
      if (i > 0 && series.plotfiles[i].time == series.plotfiles[i - 1].time)
        fail(ExitCode::invalid_input, "{} and {}: two plotfiles of time {}",
             series.plotfiles[i - 1].path, series.plotfiles[i].path, series.plotfiles[i].time);
      off_times.push_back(series.plotfiles[i].time);
      series.sources.push_back(absolute(series.plotfiles[i].path));
    }
    series.name +=
        fmt::format(" + {} plotfile{} ({}{})", series.plotfiles.size(),
                    series.plotfiles.size() == 1 ? "" : "s", series.plotfiles.front().path,
                    series.plotfiles.size() > 1 ? " .. " + series.plotfiles.back().path : "");
  }

  // Pairing: the near-body steps decide.
  const std::string off_name = pvd ? items.front() : fmt::format("the {} plotfiles", items.size());
  if (spec.pair == PairBy::index) {
    if (off_times.size() != series.times.size())
      fail(ExitCode::invalid_input,
           "{} has {} steps but {} has {} (--pair index needs equal counts)", spec.near_body,
           series.times.size(), off_name, off_times.size());
    for (size_t s = 0; s < series.times.size(); ++s)
      series.off_step.push_back(static_cast<int64_t>(s));
    return series;
  }
  double spacing = 0;
  for (size_t s = 1; s < series.times.size(); ++s) {
    const double gap = series.times[s] - series.times[s - 1];
    if (gap > 0 && (spacing == 0 || gap < spacing)) spacing = gap;
  }
  const double tolerance =
      1e-6 * (spacing > 0 ? spacing : std::max(1.0, std::abs(series.times.front())));
  for (size_t s = 0; s < series.times.size(); ++s) {
    const double t = series.times[s];
    const auto nearest =
        std::min_element(off_times.begin(), off_times.end(),
                         [&](double a, double b) { return std::abs(a - t) < std::abs(b - t); });
    if (std::abs(*nearest - t) > tolerance)
      fail(ExitCode::invalid_input,
           "{}: step {} (time {}) has no off-body step of the same time in {} (nearest: {}); "
           "--pair index pairs by position",
           spec.near_body, s, t, off_name, *nearest);
    series.off_step.push_back(nearest - off_times.begin());
  }
  return series;
}

std::vector<FieldInfo> list_paired_fields(const PairedSeries& series) {
  std::vector<FieldInfo> fields =
      series.near_is_cgns ? list_cgns_fields(series.cgns_near, 0) : list_fields(series.vtk_near, 0);
  std::vector<FieldInfo> off;
  if (series.off_kind == PairedSeries::OffBody::plotfiles)
    off = plotfile_fields(series.plotfiles[static_cast<size_t>(series.off_step[0])]);
  else if (series.off_kind == PairedSeries::OffBody::vtk)
    off = list_fields(series.vtk_off, static_cast<size_t>(series.off_step[0]));
  for (const FieldInfo& o : off) {
    auto same = std::find_if(fields.begin(), fields.end(), [&](const FieldInfo& f) {
      return f.name == o.name && f.association == o.association;
    });
    for (const FieldInfo& f : fields)
      if (f.name == o.name && f.near_body && f.components != o.components)
        fail(ExitCode::invalid_input, "{}: '{}' has {} components off the body but {} near it",
             series.name, o.name, o.components, f.components);
    if (same == fields.end()) {
      fields.push_back(o);
    } else {
      same->amr = true;
    }
  }
  std::sort(fields.begin(), fields.end(), [](const FieldInfo& a, const FieldInfo& b) {
    return std::tie(a.name, a.association) < std::tie(b.name, b.association);
  });
  return fields;
}

HybridStep read_paired_step(const PairedSeries& series, size_t step, const ImportOptions& options,
                            ImportStats* stats) {
  if (step >= series.times.size())
    fail(ExitCode::usage, "{}: step {} does not exist ({} steps)", series.name, step,
         series.times.size());
  const auto start = std::chrono::steady_clock::now();
  // Each part gets the requested fields it has (a part with none of them is read whole).
  auto part_options = [&](const std::vector<FieldInfo>& infos) {
    ImportOptions part = options;
    part.fields = fields_in(infos, options.fields, options.magnitudes);
    part.magnitudes = magnitudes_in(infos, options.magnitudes);
    return part;
  };
  HybridStep out;
  ImportStats local;
  if (series.near_is_cgns) {
    out = read_cgns_step(series.cgns_near, step,
                         part_options(list_cgns_fields(series.cgns_near, step)), &local);
  } else {
    out =
        read_step(series.vtk_near, step, part_options(list_fields(series.vtk_near, step)), &local);
  }
  out.index = static_cast<int64_t>(step);
  out.time = series.times[step];
  const int64_t off = series.off_step[step];
  if (series.off_kind == PairedSeries::OffBody::plotfiles) {
    const PlotfileInfo& plotfile = series.plotfiles[static_cast<size_t>(off)];
    const ImportOptions part = part_options(plotfile_fields(plotfile));
    out.amr = read_plotfile(plotfile, part.fields, part.magnitudes);
  } else if (series.off_kind == PairedSeries::OffBody::vtk) {
    const ImportOptions part = part_options(list_fields(series.vtk_off, static_cast<size_t>(off)));
    out.amr = read_step(series.vtk_off, static_cast<size_t>(off), part, &local).amr;
  }
  require_valid(out, fmt::format("{} (step {}, time {})", series.name, step, out.time));
  if (stats != nullptr) {
    stats->flipped_cells += local.flipped_cells;
    stats->skipped_cells += local.skipped_cells;
    stats->blanked_cells += local.blanked_cells;
    stats->seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return out;
}

PreprocessReport preprocess_paired(const InputSpec& spec, const PreprocessOptions& options) {
  const PairedSeries series = open_paired_series(spec);
  const size_t step_count = series.times.size();
  std::vector<int64_t> source_steps;
  if (options.steps.empty()) {
    for (size_t i = 0; i < step_count; ++i) source_steps.push_back(static_cast<int64_t>(i));
  } else {
    source_steps = parse_index_list(options.steps);
    for (int64_t s : source_steps)
      if (s < 0 || s >= static_cast<int64_t>(step_count))
        fail(ExitCode::usage, "--steps: step {} is outside 0..{} of {}", s, step_count - 1,
             series.name);
  }
  ImportOptions import = options.import;
  StepSource source;
  source.variables = select_variables(list_paired_fields(series), series.name, import);
  if (import.fields.empty())
    for (const PreprocessVariable& v : source.variables) import.fields.push_back(v.name);
  source.name = series.name;
  source.source_steps = source_steps;
  source.times = series.times;
  source.settings = {{"inputs", series.sources},
                     {"pair", spec.pair == PairBy::time ? "time" : "index"},
                     {"fields", import.fields},
                     {"magnitudes", import.magnitudes},
                     {"skip_unsupported_cells", import.skip_unsupported_cells}};
  source.read = [&series, import](int64_t index, uint64_t* flipped_cells) {
    ImportStats stats;
    HybridStep step = read_paired_step(series, static_cast<size_t>(index), import, &stats);
    *flipped_cells = stats.flipped_cells;
    return step;
  };
  return preprocess_source(source, options);
}

}  // namespace hv
