#include "mesh/cell_to_point.h"

#include <cmath>
#include <limits>

#include "core/error.h"
#include "mesh/cell_geometry.h"

namespace hv {

std::vector<float> cell_to_point(const NearBodyBlock& block, const DataArray& cell_array) {
  const uint64_t cell_count = block.cell_count();
  const auto components = static_cast<uint64_t>(cell_array.components);
  if (cell_array.association != Association::cell || cell_array.components < 1 ||
      cell_array.tuple_count() != cell_count ||
      cell_array.values.size() != cell_count * components) {
    fail(ExitCode::invalid_input,
         "block '{}': array '{}' is not a cell array of this block ({} data, {} components, {} "
         "values for {} cells)",
         block.name, cell_array.name, association_name(cell_array.association),
         cell_array.components, cell_array.values.size(), cell_count);
  }
  const uint64_t point_count = block.points.size();
  // Scattering into shared vertices; serial because neighbouring cells write the same vertex
  // and a pass over the cells is cheap next to tetrahedralization.
  std::vector<double> sum(point_count * components, 0.0);
  std::vector<double> weight(point_count * components, 0.0);
  for (uint64_t c = 0; c < cell_count; ++c) {
    const auto type = cell_type_from_vtk(block.cell_types[c]);
    const int size = block.cell_size(c);
    if (!type || size != cell_node_count(*type)) {
      fail(ExitCode::invalid_input, "block '{}': cell {} ({}) is not a supported linear cell",
           block.name, c, vtk_cell_type_name(block.cell_types[c]));
    }
    const int32_t* ids = block.cell_nodes(c);
    Vec3d nodes[8];
    for (int i = 0; i < size; ++i) {
      if (ids[i] < 0 || static_cast<uint64_t>(ids[i]) >= point_count)
        fail(ExitCode::invalid_input, "block '{}': cell {} uses point {} of {}", block.name, c,
             ids[i], point_count);
      nodes[i] = block.points[static_cast<size_t>(ids[i])];
    }
    const double volume = std::abs(cell_signed_volume(*type, nodes));
    for (uint64_t k = 0; k < components; ++k) {
      const double value = cell_array.values[c * components + k];
      if (!std::isfinite(value)) continue;
      for (int i = 0; i < size; ++i) {
        const size_t slot = static_cast<size_t>(ids[i]) * components + k;
        sum[slot] += volume * value;
        weight[slot] += volume;
      }
    }
  }
  std::vector<float> out(point_count * components);
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = weight[i] > 0.0 ? static_cast<float>(sum[i] / weight[i])
                             : std::numeric_limits<float>::quiet_NaN();
  return out;
}

}  // namespace hv
