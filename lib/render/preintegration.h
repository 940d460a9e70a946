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

// The kernels' view of a table's entries over [tf_min, tf_max], with the clear ranges at either
// end (entries of zero extinction) that let the AMR march skip the shading of what cannot show.
TfView make_tf_view(const std::vector<Vec4f>& entries, float tf_min, float tf_max);

// The kernels' table from the settings' transfer function (the scene's sample of its colour map,
// transfer_function.h sample_transfer_function), resampled to at most preintegration_table_size
// entries. Throws Error(usage) naming the setting when the transfer function cannot be used:
// fewer than two entries, a non-finite entry, a negative extinction, tf_max <= tf_min, a table
// size below 2.
TfTable prepare_tf_table(const RenderSettings& settings);

}  // namespace hv
