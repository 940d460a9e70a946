// End to end over the solver formats: the CGNS series and plotfiles of tests/cgns_fixture.h
// (three overlapping zones of all four cell types, four steps of rigid motion, vertex and cell
// data, a three-level AMR), and the same data written as VTK XML, are preprocessed and rendered
// by the tools; the frames agree (PSNR >= 50 dB) whichever way the parts were paired. Also
// hv-synth --format cgns against --format vtk.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cgns_fixture.h"
#include "image/image_output.h"
#include "store/store_reader.h"
#include "store/store_sections.h"
#include "synth/synth_writer.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;

namespace {

double frame_psnr(const std::string& a_path, const std::string& b_path) {
  const LoadedImage a = read_image(a_path), b = read_image(b_path);
  REQUIRE(a.width == b.width);
  REQUIRE(a.height == b.height);
  REQUIRE(a.channels == b.channels);
  double sum = 0;
  uint64_t n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < 4; ++c) {
        const double d = double(a.at(x, y, c)) - double(b.at(x, y, c));
        sum += d * d;
        ++n;
      }
  const double rmse = std::sqrt(sum / double(n));
  return rmse > 0 ? 20 * std::log10(1 / rmse) : 200.0;
}

// Preprocesses `input` into DIR/<name>.hvs and renders its steps into DIR/<name>/f.N.exr.
void preprocess_and_render(const std::string& dir, const std::string& name,
                           const std::string& input, const std::string& scene, int frames) {
  const std::string store = dir + "/" + name + ".hvs";
  const test::ToolRun pre =
      test::run_tool("hv-preprocess", input + " -o " + store + " --progress never");
  INFO(pre.output);
  REQUIRE(pre.code == 0);
  const test::ToolRun render = test::run_tool(
      "hv-render", store + " --scene " + scene + " -o " + dir + "/" + name +
                       "/f.%02d.exr --steps 0-" + std::to_string(frames - 1) + " --progress never");
  INFO(render.output);
  REQUIRE(render.code == 0);
}

}  // namespace

TEST_CASE("CGNS with plotfiles, and every pairing with VTK XML parts, render as VTK XML does",
          "[cgns][import_e2e]") {
  const std::string dir = test::fresh_dir("import_e2e").string();
  const test::SeriesFixture fixture = test::write_series_fixture(dir, 4);

  // The same steps as VTK XML: near-body and AMR in one .pvd, and each part in a .pvd of its own.
  std::vector<PvdDataSet> both, near_only, amr_only;
  for (const HybridStep& step : fixture.truth) {
    int part = 0;
    for (const NearBodyBlock& block : step.blocks) {
      const std::string file = fmt::format("{}_{}.vtu", block.name, step.index);
      write_block_vtu(block, dir + "/" + file);
      both.push_back({step.time, part, file, block.name});
      near_only.push_back({step.time, part++, file, block.name});
    }
    const std::string amr = fmt::format("amr_{}.vthb", step.index);
    write_amr_vthb(step.amr, dir + "/" + amr);
    both.push_back({step.time, part, amr, "amr"});
    amr_only.push_back({step.time, 0, amr, "amr"});
  }
  write_pvd(dir + "/series.pvd", both);
  write_pvd(dir + "/near.pvd", near_only);
  write_pvd(dir + "/amr.pvd", amr_only);

  const std::string scene = dir + "/shot.toml";
  std::ofstream(scene) << "field = \"pressure\"\n[image]\nsize = [64, 48]\n"
                          "[transfer_function]\nrange = [0.1, 1.0]\n"
                          "opacity = [[0, 0.0], [0.5, 0.4], [1, 0.9]]\n";
  const std::string fields = " --fields pressure,density";
  preprocess_and_render(dir, "vtk", dir + "/series.pvd" + fields, scene, 4);
  preprocess_and_render(dir, "cgns_plt", fixture.cgns + " --offbody '" + dir + "/plt*'" + fields,
                        scene, 4);
  preprocess_and_render(dir, "cgns_vthb", fixture.cgns + " --offbody " + dir + "/amr.pvd" + fields,
                        scene, 4);
  preprocess_and_render(dir, "vtu_plt", dir + "/near.pvd --offbody '" + dir + "/plt*'" + fields,
                        scene, 4);
  // The AMR part alone, lit (the scene's default): its gradients come from the samples, so a
  // store without near-body vertices (and so without vertex gradients) renders shaded.
  preprocess_and_render(dir, "amr_alone", dir + "/amr.pvd --fields pressure", scene, 1);
  {
    const LoadedImage amr_frame = read_image(dir + "/amr_alone/f.00.exr");
    float amr_alpha = 0;
    for (int y = 0; y < amr_frame.height; ++y)
      for (int x = 0; x < amr_frame.width; ++x)
        amr_alpha = std::max(amr_alpha, amr_frame.at(x, y, 3));
    CHECK(amr_alpha > 0.05f);
  }

  for (const std::string name : {"cgns_plt", "cgns_vthb", "vtu_plt"})
    for (int f = 0; f < 4; ++f) {
      INFO(name << " frame " << f);
      const double psnr = frame_psnr(dir + "/vtk/" + fmt::format("f.{:02d}.exr", f),
                                     dir + "/" + name + "/" + fmt::format("f.{:02d}.exr", f));
      CHECK(psnr >= 50.0);
    }
  // The frames show something: not all empty.
  const LoadedImage frame = read_image(dir + "/cgns_plt/f.03.exr");
  float alpha = 0;
  for (int y = 0; y < frame.height; ++y)
    for (int x = 0; x < frame.width; ++x) alpha = std::max(alpha, frame.at(x, y, 3));
  CHECK(alpha > 0.2f);

  // The CGNS store keeps each zone's declared motion, relative to step 0, as its transform: for
  // the rotating zones a rotation of 0.1 rad per step about z through (1, 0.75) lifted by 0.05.
  const StoreReader reader = StoreReader::open(dir + "/cgns_plt.hvs");
  for (size_t s = 1; s < 4; ++s) {
    const StepSummary summary = reader.read_summary(s);
    REQUIRE(summary.blocks.size() == 3);
    for (const StepSummaryBlock& b : summary.blocks) {
      INFO("step " << s << " block " << b.name);
      CHECK(b.position_mode == PositionMode::rigid);
      if (b.name != "a_mixed") continue;
      const double a = 0.1 * double(s), c = std::cos(a), sn = std::sin(a);
      const auto& r = b.transform.rotation;
      CHECK(r[0] == Approx(c).margin(1e-12));
      CHECK(r[1] == Approx(-sn).margin(1e-12));
      CHECK(r[3] == Approx(sn).margin(1e-12));
      CHECK(r[8] == Approx(1.0).margin(1e-12));
      // p' = R (p - o) + o + (0, 0, 0.05 s), o = (1, 0.75, 0).
      CHECK(b.transform.translation[0] == Approx(1 - (c * 1 - sn * 0.75)).margin(1e-12));
      CHECK(b.transform.translation[1] == Approx(0.75 - (sn * 1 + c * 0.75)).margin(1e-12));
      CHECK(b.transform.translation[2] == Approx(0.05 * double(s)).margin(1e-12));
    }
  }
}

TEST_CASE("hv-synth --format cgns renders as --format vtk", "[cgns][import_e2e][synth]") {
  const std::string dir = test::fresh_dir("synth_cgns").string();
  for (const char* format : {"vtk", "cgns"}) {
    const test::ToolRun run = test::run_tool(
        "hv-synth",
        fmt::format("--size tiny --steps 2 --format {} -o {}/{} -q", format, dir, format));
    INFO(run.output);
    REQUIRE(run.code == 0);
  }
  REQUIRE(fs::exists(dir + "/cgns/near_body.cgns"));
  REQUIRE(fs::is_regular_file(dir + "/cgns/plt00001/Header"));
  const std::string scene = dir + "/shot.toml";
  std::ofstream(scene) << "field = \"vorticity_magnitude\"\n[image]\nsize = [64, 48]\n"
                          "[transfer_function]\nrange = [0, 40]\n"
                          "opacity = [[0, 0], [0.15, 0.0], [0.5, 0.3], [1, 0.8]]\n";
  preprocess_and_render(dir, "vtk_store", dir + "/vtk/series.pvd", scene, 2);
  preprocess_and_render(dir, "cgns_store",
                        dir + "/cgns/near_body.cgns --offbody '" + dir + "/cgns/plt*'", scene, 2);
  for (int f = 0; f < 2; ++f) {
    INFO("frame " << f);
    CHECK(frame_psnr(dir + fmt::format("/vtk_store/f.{:02d}.exr", f),
                     dir + fmt::format("/cgns_store/f.{:02d}.exr", f)) >= 50.0);
  }
}
