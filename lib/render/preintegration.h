// The transfer-function table the ray integration reads (kernels/integrate.h). Integration is
// exact for a linear scalar along a segment and a piecewise-linear transfer function, so the
// table keeps the user's entries as they are when there are at most `table size` of them (no
// resampling error at all); a longer function is resampled to the table size, which bounds the
// pieces a segment is cut into.
#pragma once

#include <vector>

#include "core/math.h"
#include "kernels/render_params.h"
#include "render/renderer.h"

namespace hv {

struct TfTable {
  std::vector<Vec4f> entries;
  float tf_min = 0.0f, tf_max = 1.0f;
};

// Where a table's piecewise-linear function bends (TfView::breaks, break_below): entry 0, the
// last entry, and the ends of the longest runs (greedy, from entry 0) whose inner entries all
// lie within `tolerance` times each channel's largest magnitude in the table (at least 1) of the
// line through the run's ends. A segment is then cut at the breaks it crosses instead of at
// every entry: the table's function changes by at most that much (RenderSettings::tf_tolerance).
struct TfBreaks {
  std::vector<int32_t> breaks;
  std::vector<int32_t> below;
};
TfBreaks find_tf_breaks(const std::vector<Vec4f>& entries, float tolerance);

// The kernels' view of a table's entries over [tf_min, tf_max], with the clear ranges at either
// end (entries of zero extinction) that let the AMR march skip the shading of what cannot show,
// and, when given, the table's breaks (find_tf_breaks; without them every entry is one).
TfView make_tf_view(const std::vector<Vec4f>& entries, float tf_min, float tf_max,
                    Span<const int32_t> breaks = {}, Span<const int32_t> break_below = {});

// The kernels' table from the settings' transfer function (the scene's sample of its colour map,
// transfer_function.h sample_transfer_function), resampled to at most preintegration_table_size
// entries. Throws Error(usage) naming the setting when the transfer function cannot be used:
// fewer than two entries, a non-finite entry, a negative extinction, tf_max <= tf_min, a table
// size below 2.
TfTable prepare_tf_table(const RenderSettings& settings);

// Constant-step pre-integration (kernels/render_params.h StepTables): the table of segments of
// length `step` through `tf`, size x size nodes over [lo, hi] (size >= 2, hi > lo), written to
// out (one plane of size * size entries, two when lit). Every node is the exact integral of its
// segment (integrate_segment, whatever the table's resolution against the transfer function's):
// along a diagonal of the table (back node = front node + m) the segments are m cells of the
// node grid of length step / |m| each, so the cells are integrated once per diagonal and each
// node composes its m of them (a sliding window, in double). Cost per table: 2 size cells
// integrated per diagonal, about 2 size^2 cells and 3 size^2 compositions in all, on the pool.
void build_step_table(const TfView& tf, float lo, float hi, int size, float step, bool lit,
                      Vec4f* out);

}  // namespace hv
