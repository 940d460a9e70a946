// The value histograms of the step summaries: counts, percentiles over steps of different
// ranges, an automatic range that one peak cannot flatten, and stores written before the
// histograms read as before.
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "store/chunk_io.h"
#include "store/store_reader.h"
#include "store/store_sections.h"
#include "store/value_histogram.h"
#include "store_fixture.h"

using namespace hv;

TEST_CASE("value histograms weigh each value by the volume it stands for", "[store][histogram]") {
  // A unit cube of six tetrahedra (volume 1) at value 1, and an AMR patch of 2^3 samples of
  // cell volume 1/8 at value 3, one of them NaN.
  StepProduct step;
  step.blocks = {test::cube_block("b", 1, Vec3f(0, 0, 0), 1.0f)};
  StepVariable v;
  v.vertex_values.assign(step.blocks[0].positions.size(), 1.0f);
  AmrPatchView patch{};
  patch.spacing = Vec3f(0.5f, 0.5f, 0.5f);
  patch.dims[0] = patch.dims[1] = patch.dims[2] = 2;
  v.patches = {patch};
  v.amr_values = {3, 3, 3, 3, 3, 3, 3, NAN};
  v.value_min = 1.0f;
  v.value_max = 3.0f;
  step.variables = {v};
  const std::vector<float> w = volume_histogram(step, 0, 2);
  REQUIRE(w.size() == 2);
  CHECK(w[0] == Approx(1.0));    // the block's whole volume
  CHECK(w[1] == Approx(0.875));  // seven samples of 1/8 (3 falls in the last bin)
  // A constant field: everything in bin 0.
  step.variables[0].value_max = 1.0f;
  step.variables[0].amr_values.assign(8, 1.0f);
  const std::vector<float> constant = volume_histogram(step, 0, 4);
  CHECK(constant[0] == Approx(2.0));
  CHECK(constant[3] == 0.0f);
}

TEST_CASE("percentiles over several steps; one peak cannot flatten the range",
          "[store][histogram]") {
  // Step 0: weight spread evenly over [0, 40]; step 1 the same, plus a sliver of volume (0.1%)
  // at 676: a boundary layer's peak.
  std::vector<ValueHistogram> h(2);
  h[0] = {0.0f, 40.0f, std::vector<float>(1024, 1.0f)};
  h[1] = {0.0f, 676.0f, std::vector<float>(1024, 0.0f)};
  for (int i = 0; i < 61; ++i) h[1].weights[size_t(i)] = 1024.0f / 61.0f;  // [0, 40] of 676
  h[1].weights[1023] = 2.0f;
  const auto q = histogram_quantiles(h, 0.005, 0.995);
  REQUIRE(q);
  CHECK(q->first == Approx(0.2f).margin(0.7f));  // 0.5% of [0, 40], within a bin of step 1
  CHECK(q->second == Approx(39.8f).margin(0.7f));
  const auto whole = histogram_quantiles(h, 0.0, 1.0);
  CHECK(whole->second == Approx(676.0f).margin(1.0f));
  CHECK_FALSE(histogram_quantiles({}, 0.005, 0.995));
  CHECK_FALSE(histogram_quantiles({ValueHistogram{}}, 0.005, 0.995));
}

TEST_CASE("a store's summaries carry histograms, and older summaries still read",
          "[store][histogram]") {
  test::TempDir dir("histogram_store");
  const std::string store = dir.str("run.hvs");
  test::write_fixture_store(store, 2, Codec::zstd);
  const StoreReader reader = StoreReader::open(store);
  const StepSummary summary = reader.read_summary(1);
  REQUIRE(summary.variables.size() == 2);
  for (const StepSummaryVariable& v : summary.variables) {
    REQUIRE(v.histogram.weights.size() == kValueHistogramBins);
    double total = 0;
    for (float w : v.histogram.weights) total += w;
    CHECK(total > 0);
    CHECK(v.histogram.lo == v.value_min);
  }
  const auto q = reader.value_quantiles(0, 0.0, 1.0);
  REQUIRE(q);
  const auto [lo, hi] = reader.value_range(0);
  CHECK(q->first >= lo);
  CHECK(q->second <= hi);
  CHECK(q->second - q->first > 0.9f * (hi - lo));  // the fixture's values fill their range

  // The same chunk with its summary cut where the histograms begin: what an older hv wrote.
  const StepProduct base = test::fixture_step(0);
  const ChunkBuilder chunk = encode_step_chunk(test::fixture_step(1), base, 7, Codec::none);
  ChunkBuilder old(ChunkKind::step, 1, 7);
  for (const ChunkBuilder::Pending& p : chunk.sections()) {
    std::vector<uint8_t> bytes = p.stored;
    if (p.entry.kind == uint32_t(SectionKind::summary))
      bytes.resize(bytes.size() - (4 + 2 * (8 + sizeof(float) * kValueHistogramBins)));
    old.add(SectionKind(p.entry.kind), p.entry.variable, bytes, Codec::none);
  }
  old.write(dir.str("old.chunk"));
  const StepSummary old_summary = decode_summary(ChunkFile::open(dir.str("old.chunk")), 2);
  CHECK(old_summary.variables[0].histogram.empty());
  CHECK(old_summary.variables[0].value_max == summary.variables[0].value_max);
  CHECK(old_summary.blocks.size() == summary.blocks.size());
}
