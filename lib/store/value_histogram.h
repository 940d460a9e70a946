// A step's values of one variable as a histogram over their own range, each value weighted by
// the volume it stands for, kept in the step's summary section (docs/store-format.md). From the
// summaries alone, a few KiB per step, the renderer then knows a range that one peak cannot
// flatten: the 0.5 and 99.5 percentiles of the field over the volume of every step. Weighting
// by volume matters in CFD: a near-body boundary layer holds many vertices in little volume, and
// counted per sample its peak values would set the range for the whole flow.
#pragma once

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "store/store_types.h"

namespace hv {

inline constexpr uint32_t kValueHistogramBins = 1024;

struct ValueHistogram {
  float lo = 0.0f, hi = 0.0f;  // the step's finite range; the bins split [lo, hi] evenly
  std::vector<float> weights;  // kValueHistogramBins entries: volume per bin; empty: none

  bool empty() const { return weights.empty(); }
};

// The histogram of `step`'s variable `variable` over [value_min, value_max]: each near-body
// vertex weighted by a quarter of the volume of its tetrahedra (its share of the block), each
// AMR sample by its patch's cell volume. Non-finite values are left out; a constant field puts
// everything in bin 0.
std::vector<float> volume_histogram(const StepProduct& step, size_t variable,
                                    uint32_t bins = kValueHistogramBins);

// The values below which the fractions `lo_fraction` and `hi_fraction` (e.g. 0.005, 0.995) of
// all the histograms' weight lie, each bin's weight spread evenly over its interval. Nothing
// when every histogram is empty or weightless.
std::optional<std::pair<float, float>> histogram_quantiles(
    const std::vector<ValueHistogram>& histograms, double lo_fraction, double hi_fraction);

}  // namespace hv
