// hv-inspect: see into a store, verify it, and look at a slice.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/cli.h"
#include "core/error.h"
#include "core/suggest.h"
#include "inspect/inspect_report.h"
#include "inspect/inspect_slice.h"
#include "store/store_reader.h"

int main(int argc, char** argv) {
  CLI::App app{"See into a store, verify it, and look at a slice", "hv-inspect"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  std::string store, slice, output, field, range;
  bool json = false, verify = false, kdtree = false;
  int64_t step = -1;
  int width = 512;
  app.add_option("store", store, "The store directory (run.hvs)");
  app.add_flag("--json", json, "Machine-readable output (JSON)");
  app.add_option("--step", step, "Details of this step (Table 2 columns)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--kdtree", kdtree, "Histograms of KD leaf depth and tets per stage-2 leaf");
  app.add_flag("--verify", verify, "Check every checksum and invariant; exit 4 on damage");
  app.add_option("--slice", slice, "Cut plane x=V, y=V or z=V (needs -o)");
  app.add_option("-o,--output", output, "PNG file for --slice");
  app.add_option("--field", field, "Variable for --slice (default: the first)");
  app.add_option("--range", range,
                 "Colour range LO,HI of --slice (default: the 0.5-99.5 percentiles of the slice)");
  app.add_option("--width", width, "Slice width in pixels")->check(CLI::Range(16, 8192));
  return hv::run_app(app, common, argc, argv, [&]() -> int {
    if (store.empty()) hv::fail(hv::ExitCode::usage, "the store directory is required");
    if (!slice.empty() && output.empty())
      hv::fail(hv::ExitCode::usage, "--slice needs -o FILE.png");
    for (const auto& [flag, given] :
         {std::pair{"--field", !field.empty()}, std::pair{"--range", !range.empty()},
          std::pair{"-o", !output.empty()}})
      if (given && slice.empty())
        hv::fail(hv::ExitCode::usage, "{} is for --slice (e.g. --slice z=0.5 -o s.png)", flag);
    std::optional<std::pair<float, float>> slice_range;
    if (!range.empty()) {
      const size_t comma = range.find(',');
      char* end = nullptr;
      bool ok = comma != std::string::npos;
      float lo = 0, hi = 0;
      if (ok) {
        const std::string a = range.substr(0, comma), b = range.substr(comma + 1);
        lo = std::strtof(a.c_str(), &end);
        ok = end != a.c_str() && *end == '\0';
        hi = std::strtof(b.c_str(), &end);
        ok = ok && end != b.c_str() && *end == '\0' && std::isfinite(lo) && std::isfinite(hi);
      }
      if (!ok)
        hv::fail(hv::ExitCode::usage, "--range {}: expected LO,HI (e.g. --range 0,40)", range);
      if (!(hi > lo))
        hv::fail(hv::ExitCode::usage, "--range {}: {} is not below {}", range, lo, hi);
      slice_range = std::make_pair(lo, hi);
    }
    const hv::StoreReader reader = hv::StoreReader::open(store);
    nlohmann::json out = {{"summary", hv::inspect_summary(reader)}};
    std::string text;
    int code = 0;
    if (verify) {
      const std::vector<hv::StoreProblem> problems = reader.verify();
      nlohmann::json list = nlohmann::json::array();
      for (const hv::StoreProblem& p : problems) {
        list.push_back({{"file", p.file}, {"section", p.section}, {"message", p.message}});
        text += "damaged: " + p.file + (p.section.empty() ? "" : " [" + p.section + "]") + ": " +
                p.message + "\n";
      }
      out["verify"] = {{"ok", problems.empty()}, {"problems", list}};
      if (problems.empty()) {
        text +=
            "ok: " + std::to_string(reader.step_count()) + " steps and the base chunk verified\n";
      } else {
        code = static_cast<int>(hv::ExitCode::corrupt_store);
      }
    }
    const size_t chosen = step < 0 ? 0 : static_cast<size_t>(step);
    if (step >= 0) {
      out["step"] = hv::inspect_step(reader, chosen);
      text += hv::format_step(out["step"]);
    }
    if (kdtree) {
      out["kdtree"] = hv::inspect_kdtree(reader, chosen);
      text += hv::format_kdtree(out["kdtree"]);
    }
    if (!slice.empty()) {
      const hv::SlicePlane plane = hv::parse_slice_plane(slice);
      const hv::Manifest& manifest = reader.manifest();
      if (manifest.variables.empty())
        hv::fail(hv::ExitCode::invalid_input, "{}: the store holds no variable", store);
      const std::string name = field.empty() ? manifest.variables.at(0).name : field;
      if (manifest.variable_index(name) < 0) {
        std::vector<std::string> names;
        std::string list;
        for (const auto& v : manifest.variables) {
          names.push_back(v.name);
          list += (list.empty() ? "" : ", ") + v.name;
        }
        hv::fail(hv::ExitCode::usage, "--field {}: not in the store{} (it has {})", name,
                 hv::did_you_mean(name, names), list);
      }
      const hv::HostStep host = reader.read_step(chosen, {name, false, false});
      const hv::SliceImage image = hv::render_slice(host.view(), plane, width, slice_range);
      hv::write_slice_png(output, image);
      out["slice"] = {{"file", output},
                      {"field", name},
                      {"step", chosen},
                      {"width", image.width},
                      {"height", image.height},
                      {"value_min", image.value_min},
                      {"value_max", image.value_max},
                      {"data_min", image.data_min},
                      {"data_max", image.data_max},
                      {"near_body_pixels", image.near_body_pixels},
                      {"amr_pixels", image.amr_pixels}};
      text += "slice " + slice + " of " + name + " at step " + std::to_string(chosen) + " -> " +
              output + " (" + std::to_string(image.width) + "x" + std::to_string(image.height) +
              ", colours " + fmt::format("{:g}", image.value_min) + " (bottom of the bar) to " +
              fmt::format("{:g}", image.value_max) + " (top), " +
              (slice_range ? std::string("from --range")
                           : "the 0.5-99.5 percentiles of values " +
                                 fmt::format("{:g} to {:g}", image.data_min, image.data_max)) +
              ")\n";
    }
    if (!verify && step < 0 && !kdtree && slice.empty()) text = hv::format_summary(out["summary"]);
    if (json) {
      std::printf("%s\n", out.dump(2).c_str());
    } else {
      std::fputs(text.c_str(), stdout);
    }
    return code;
  });
}
