// hv-inspect: see into a store, verify it, and look at a slice.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/cli.h"
#include "core/error.h"
#include "inspect/inspect_report.h"
#include "inspect/inspect_slice.h"
#include "store/store_reader.h"

int main(int argc, char** argv) {
  CLI::App app{"See into a store, verify it, and look at a slice", "hv-inspect"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  std::string store, slice, output, field;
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
  app.add_option("--width", width, "Slice width in pixels")->check(CLI::Range(16, 8192));
  return hv::run_app(app, common, argc, argv, [&]() -> int {
    if (store.empty()) hv::fail(hv::ExitCode::usage, "the store directory is required");
    if (!slice.empty() && output.empty())
      hv::fail(hv::ExitCode::usage, "--slice needs -o FILE.png");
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
      const std::string name = field.empty() ? reader.manifest().variables.at(0).name : field;
      const hv::HostStep host = reader.read_step(chosen, {name, false, false});
      const hv::SliceImage image = hv::render_slice(host.view(), plane, width);
      hv::write_slice_png(output, image);
      out["slice"] = {{"file", output},
                      {"field", name},
                      {"step", chosen},
                      {"width", image.width},
                      {"height", image.height},
                      {"value_min", image.value_min},
                      {"value_max", image.value_max},
                      {"near_body_pixels", image.near_body_pixels},
                      {"amr_pixels", image.amr_pixels}};
      text += "slice " + slice + " of " + name + " at step " + std::to_string(chosen) + " -> " +
              output + " (" + std::to_string(image.width) + "x" + std::to_string(image.height) +
              ", colour bar " + std::to_string(image.value_min) + " (bottom) .. " +
              std::to_string(image.value_max) + " (top))\n";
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
