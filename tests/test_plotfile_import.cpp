// AMReX plotfile import: a three-level plotfile written here (tests/cgns_fixture.h) reads back
// as the hierarchy it was written from (levels, ratios, boxes, cell values, vectors from x_/y_/z_
// components), and hv-synth's plotfile writer round-trips through the reader.
#include <filesystem>

#include <catch2/catch.hpp>

#include "cgns_fixture.h"
#include "import/amrex_plotfile.h"
#include "synth/plotfile_writer.h"
#include "tool_run.h"

using namespace hv;

namespace {

void check_same(const AmrHierarchy& got, const AmrHierarchy& want) {
  CHECK(got.origin.x == want.origin.x);
  CHECK(got.spacing.x == want.spacing.x);
  CHECK(got.refinement_ratios == want.refinement_ratios);
  REQUIRE(got.patches.size() == want.patches.size());
  for (size_t p = 0; p < got.patches.size(); ++p) {
    INFO("patch " << p);
    CHECK(got.patches[p].level == want.patches[p].level);
    CHECK(got.patches[p].box.lo == want.patches[p].box.lo);
    CHECK(got.patches[p].box.hi == want.patches[p].box.hi);
    for (const DataArray& w : want.patches[p].arrays) {
      const DataArray* g = find_array(got.patches[p].arrays, w.name);
      REQUIRE(g != nullptr);
      CHECK(g->association == Association::cell);
      CHECK(g->components == w.components);
      CHECK(g->values == w.values);
    }
  }
}

}  // namespace

TEST_CASE("a three-level plotfile reads back as written", "[plotfile]") {
  const std::string dir = test::fresh_dir("plotfile_read").string();
  IndexBox domain;
  const AmrHierarchy amr = test::fixture_amr(&domain);
  test::write_test_plotfile(amr, 0.75, dir + "/plt0003", domain);
  const PlotfileInfo info = read_plotfile_header(dir + "/plt0003");
  CHECK(info.time == 0.75);
  CHECK(info.variables ==
        std::vector<std::string>{"pressure", "x_Velocity", "y_Velocity", "z_Velocity"});
  REQUIRE(info.levels.size() == 3);
  const std::vector<FieldInfo> fields = plotfile_fields(info);
  REQUIRE(fields.size() == 2);
  CHECK((fields[1].name == "Velocity" && fields[1].components == 3 && fields[1].amr));
  check_same(read_plotfile(info, {}, {}), amr);

  // Only the fields asked for; a magnitude from the vector.
  const AmrHierarchy some = read_plotfile(info, {"Velocity_magnitude"}, {"Velocity"});
  REQUIRE(some.patches[0].arrays.size() == 1);
  CHECK(some.patches[0].arrays[0].name == "Velocity_magnitude");
  CHECK_THROWS_WITH(read_plotfile(info, {"temperature"}, {}),
                    Catch::Contains("no field 'temperature'"));
}

TEST_CASE("hv-synth's plotfile writer round-trips through the reader", "[plotfile][synth]") {
  const std::string dir = test::fresh_dir("plotfile_roundtrip").string();
  IndexBox domain;
  const AmrHierarchy amr = test::fixture_amr(&domain);
  write_plotfile(amr, 1.5, 7, dir + "/plt00007");
  const PlotfileInfo info = read_plotfile_header(dir + "/plt00007");
  CHECK(info.time == 1.5);
  check_same(read_plotfile(info, {}, {}), amr);
}
