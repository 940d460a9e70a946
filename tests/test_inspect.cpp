// hv-inspect: the summary and --json agree with what was written; --verify passes on a fresh
// store and exits 4 naming the file and section for each kind of damage; the slice of a linear
// field has the expected values and colours.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "image/image_output.h"
#include "inspect/inspect_report.h"
#include "inspect/inspect_slice.h"
#include "store/chunk_io.h"
#include "store/store_reader.h"
#include "store_fixture.h"
#include "tool_run.h"

using namespace hv;
namespace fs = std::filesystem;

namespace {

using hv::test::ToolRun;

ToolRun inspect(const std::string& args) {
  return hv::test::run_tool("hv-inspect", args);
}

void flip_byte(const std::string& path, uint64_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  REQUIRE(f);
  f.seekg(std::streamoff(offset));
  char c = 0;
  f.read(&c, 1);
  c = char(c ^ 0x21);
  f.seekp(std::streamoff(offset));
  f.write(&c, 1);
}

float linear(const Vec3f& p) {
  return 1.0f + 2.0f * p.x + 3.0f * p.y - p.z;
}

}  // namespace

TEST_CASE("hv-inspect summary and --json agree with the store", "[inspect]") {
  hv::test::TempDir dir("inspect_summary");
  const std::string store = dir.str("s.hvs");
  const Manifest written = hv::test::write_fixture_store(store, 3, Codec::zstd);

  const ToolRun run = inspect(store + " --json");
  REQUIRE(run.code == 0);
  const nlohmann::json j = nlohmann::json::parse(run.output);
  const nlohmann::json& s = j["summary"];
  CHECK(s["format_version"] == kStoreFormatVersion);
  CHECK(s["variables"].size() == 2);
  CHECK(s["variables"][1]["name"] == "density");
  REQUIRE(s["steps"].size() == 3);
  uint64_t total = fs::file_size(store + "/base.chunk") + fs::file_size(store + "/manifest.json");
  for (size_t i = 0; i < 3; ++i) {
    CHECK(s["steps"][i]["time"].get<double>() == written.steps[i].time);
    CHECK(s["steps"][i]["source_index"].get<int64_t>() == written.steps[i].source_index);
    const uint64_t bytes = fs::file_size(store + "/" + written.steps[i].chunk.file);
    CHECK(s["steps"][i]["bytes"].get<uint64_t>() == bytes);
    CHECK(bytes == written.steps[i].chunk.bytes);
    total += bytes;
  }
  CHECK(s["bytes_on_disk"].get<uint64_t>() == total);
  CHECK(s["blocks"][0]["name"] == "rotor");

  const ToolRun table = inspect(store);
  CHECK(table.code == 0);
  CHECK(table.output.find("steps        3") != std::string::npos);
  CHECK(table.output.find("step_000002.chunk") != std::string::npos);
  CHECK(table.output.find("pressure (point)") != std::string::npos);

  // --step: modes, delta sizes, KD-tree, sections (fixture: rotor rigid, stator blanked).
  const StoreReader reader = StoreReader::open(store);
  const nlohmann::json d = inspect_step(reader, 2);
  CHECK(d["blocks"][0]["positions"] == "rigid");
  CHECK(d["blocks"][0].contains("transform"));
  CHECK(d["blocks"][1]["positions"] == "same");
  CHECK(d["blocks"][1]["removed_tets"] == 18);
  CHECK(d["blocks"][1]["cells"]["hexahedron"] == 5);
  CHECK(d["blocks"][3]["topology"] == "full");
  CHECK(d["kd_tree"]["nodes"] == 5);
  CHECK(d["kd_tree"]["leaves"] == 3);
  CHECK(d["kd_tree"]["max_depth"] == 2);
  CHECK(d["amr_levels"].size() == 2);
  CHECK(d["table2"]["kd_nodes"] == 5);
  uint64_t section_total = 0;
  for (const auto& sec : d["sections"]) section_total += sec["bytes"].get<uint64_t>();
  CHECK(section_total < d["chunk_bytes"].get<uint64_t>());
  const nlohmann::json h = inspect_kdtree(reader, 2);
  uint64_t leaves = 0;
  for (const auto& bin : h["leaf_depth"]) leaves += bin["count"].get<uint64_t>();
  CHECK(leaves == 3);
  uint64_t tets = 0;
  for (const auto& bin : h["tets_per_stage2_leaf"]) {
    tets += bin["value"].get<uint64_t>() * bin["count"].get<uint64_t>();
  }
  CHECK(tets <= reader.read_step(2, {"pressure"}).view().tets.size());
  const ToolRun step_text = inspect(store + " --step 2 --kdtree");
  CHECK(step_text.code == 0);
  CHECK(step_text.output.find("positions rigid") != std::string::npos);
  CHECK(step_text.output.find("leaf depth:") != std::string::npos);
}

TEST_CASE("hv-inspect --verify names the first damaged file and section", "[inspect]") {
  hv::test::TempDir dir("inspect_verify");
  const std::string store = dir.str("s.hvs");
  auto fresh = [&] { hv::test::write_fixture_store(store, 2, Codec::none); };
  fresh();
  const ToolRun ok = inspect(store + " --verify");
  CHECK(ok.code == 0);
  CHECK(ok.output.find("ok: 2 steps") != std::string::npos);

  std::vector<SectionEntry> sections = ChunkFile::open(store + "/step_000001.chunk").sections();
  // The tool on a few section kinds (each kind, of both chunk types, goes through the same
  // validator in test_store.cpp's damage test; process start-up makes every kind slow here).
  for (const SectionEntry& e : sections) {
    const auto kind = SectionKind(e.kind);
    if (kind != SectionKind::summary && kind != SectionKind::topology &&
        !(kind == SectionKind::amr_values && e.variable == 1) && kind != SectionKind::kd_stage2) {
      continue;
    }
    const std::string label = section_kind_name(kind);
    INFO(label << "[" << e.variable << "]");
    fresh();
    flip_byte(store + "/step_000001.chunk", e.offset + e.size / 3);
    const ToolRun bad = inspect(store + " --verify");
    CHECK(bad.code == 4);
    CHECK(bad.output.find("step_000001.chunk [" + label) != std::string::npos);
  }
  auto expect_4 = [&](const std::function<void()>& damage, const std::string& named) {
    fresh();
    damage();
    const ToolRun bad = inspect(store + " --verify");
    CHECK(bad.code == 4);
    CHECK(bad.output.find(named) != std::string::npos);
  };
  const std::string chunk = store + "/step_000001.chunk";
  expect_4([&] { fs::resize_file(chunk, fs::file_size(chunk) - 100); }, "step_000001.chunk");
  expect_4([&] { fs::remove(chunk); }, "missing chunk file");
  expect_4([&] { flip_byte(store + "/base.chunk", 4096 + 10); }, "base.chunk [base_positions");
  expect_4(
      [&] {
        Manifest m = read_manifest(store);
        m.steps[0].chunk.checksum ^= 1;  // edited manifest
        write_manifest(store, m);
      },
      "step_000000.chunk");
  expect_4([&] { std::ofstream(store + "/manifest.json") << "{ not json"; }, "manifest.json");
}

TEST_CASE("a slice of a linear field has the expected pixels", "[inspect]") {
  // Near-body: 2^3 unit cubes over [0,2]^3; AMR: one patch of point samples over [2,4]x[0,2]^2.
  StepProduct product;
  product.blocks = {hv::test::cube_block("b", 2, Vec3f(0, 0, 0), 1.0f)};
  StepVariable var;
  for (const Vec3f& p : product.blocks[0].positions) var.vertex_values.push_back(linear(p));
  AmrPatchView patch{};
  patch.origin = Vec3f(2, 0, 0);
  patch.spacing = Vec3f(0.5f, 0.5f, 0.5f);
  patch.bounds.lo = Vec3f(2, 0, 0);
  patch.bounds.hi = Vec3f(4, 2, 2);
  patch.dims[0] = patch.dims[1] = patch.dims[2] = 5;
  patch.sample_offset = 0;
  var.patches = {patch};
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 5; ++i)
        var.amr_values.push_back(linear(Vec3f(2 + 0.5f * i, 0.5f * j, 0.5f * k)));
  compute_value_range(var);
  product.variables = {var};
  product.kd_stage1.nodes = {{0.0f, KdNode::pack(KdNode::kLeaf, 0), -1}};
  product.kd_stage1.domain.lo = Vec3f(2, 0, 0);
  product.kd_stage1.domain.hi = Vec3f(4, 2, 2);
  product.domain = step_domain(product);
  const HostStep host = assemble_host_step(product, 0, "f", false, false);
  const StepView step = host.view();

  const SlicePlane plane = parse_slice_plane("z=0.7");
  CHECK(plane.axis == 2);
  CHECK(plane.value == 0.7f);
  const SliceImage image = render_slice(step, plane, 64);
  CHECK(image.height == 32);
  CHECK(image.near_body_pixels + image.amr_pixels == uint64_t(64 * 32));  // both grids, no gaps
  CHECK(image.near_body_pixels == uint64_t(32 * 32));
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.field_width; ++x) {
      const Vec3f p = image.pixel_position(x, y, plane.value, plane.axis);
      CHECK(image.values[size_t(y) * image.field_width + x] == Approx(linear(p)).margin(1e-4));
    }
  }
  // The colour range is the slice's 0.5-99.5 percentiles. A field linear in x and y is spread
  // like a sum of two uniform values, whose 0.5% tails end 5% of its span in from either end.
  CHECK(image.data_min < image.value_min);
  CHECK(image.value_max < image.data_max);
  CHECK(image.value_max - image.value_min > 0.85f * (image.data_max - image.data_min));
  // Colour of an interior pixel (away from the patch outline), and of the bar's top row.
  const int x = 10, y = 20;
  const float v = image.values[size_t(y) * image.field_width + x];
  uint8_t rgb[3];
  slice_color((v - image.value_min) / (image.value_max - image.value_min), rgb);
  const uint8_t* px = &image.rgba[(size_t(y) * image.width + x) * 4];
  CHECK(int(px[0]) == int(rgb[0]));
  CHECK(int(px[1]) == int(rgb[1]));
  CHECK(int(px[2]) == int(rgb[2]));
  const int bar_x = image.field_width + 8 + 12, bar_y = std::min(12, image.height / 4);
  const int bar_height = image.height - 2 * bar_y;
  const int top_index = std::min(255, int((1.0f - 0.5f / float(bar_height)) * 256.0f));
  slice_color(float(top_index) / 255.0f, rgb);
  CHECK(int(image.rgba[(size_t(bar_y) * image.width + bar_x) * 4]) == int(rgb[0]));
  // The bar's numbers are drawn right of it (where a font is installed).
  size_t label_pixels = 0;
  for (int yy = 0; yy < image.height; ++yy)
    for (int xx = image.field_width + 8 + 24 + 9; xx < image.width; ++xx)  // past the ticks
      label_pixels += image.rgba[(size_t(yy) * image.width + xx) * 4] != 40 ? 1 : 0;
  CHECK(label_pixels > 10);
  // A range asked for is the bar's.
  const SliceImage ranged = render_slice(step, plane, 64, std::make_pair(-1.0f, 9.0f));
  CHECK(ranged.value_min == -1.0f);
  CHECK(ranged.value_max == 9.0f);

  CHECK_THROWS_AS(parse_slice_plane("w=1"), Error);
  CHECK_THROWS_AS(parse_slice_plane("x=abc"), Error);
  CHECK_THROWS_AS(render_slice(step, parse_slice_plane("z=5"), 64), Error);

  // The tool writes the PNG.
  hv::test::TempDir dir("inspect_slice");
  const std::string store = dir.str("s.hvs");
  hv::test::write_fixture_store(store, 1, Codec::none);
  const ToolRun run =
      inspect(store + " --slice z=0.5 --width 100 -o " + dir.str("s.png") + " --json");
  REQUIRE(run.code == 0);
  const LoadedImage png = read_image(dir.str("s.png"));
  CHECK(png.width == 100 + 8 + 24 + 72);  // the field, the bar and its numbers
  CHECK(png.height > 0);
  CHECK(inspect(store + " --slice z=0.5").code == 2);
  const ToolRun ranged_run = inspect(store + " --slice z=0.5 --range 0,2 --field density -o " +
                                     dir.str("r.png") + " --json");
  INFO(ranged_run.output);
  REQUIRE(ranged_run.code == 0);
  const nlohmann::json report = nlohmann::json::parse(ranged_run.output);
  CHECK(report["slice"]["field"] == "density");
  CHECK(report["slice"]["value_max"] == 2.0);
  const ToolRun bad_field = inspect(store + " --slice z=0.5 --field densty -o " + dir.str("b.png"));
  CHECK(bad_field.code == 2);
  CHECK_THAT(bad_field.output, Catch::Contains("--field densty: not in the store (did you mean "
                                               "density?)"));
  CHECK(inspect(store + " --range 0,1").code == 2);  // only with --slice
}
