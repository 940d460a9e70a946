#include "mesh/warped_cells.h"

#include <algorithm>
#include <iterator>

#include <fmt/format.h>

namespace hv {

bool WarpedCellStats::same_cells(const WarpedCellStats& o) const {
  return cells == o.cells && warped == o.warped && other_split == o.other_split &&
         cell_point == o.cell_point && face_points == o.face_points && dropped == o.dropped &&
         inverted == o.inverted && followers == o.followers && worst_cell == o.worst_cell &&
         std::equal(std::begin(listed), std::end(listed), std::begin(o.listed));
}

std::string describe_warped_cells(const WarpedCellStats& s) {
  if (!s.any()) return "no warped cells";
  std::string list;
  for (int64_t cell : s.listed)
    if (cell >= 0) list += fmt::format("{}{}", list.empty() ? "" : ", ", cell);
  if (s.warped > kWarpedCellsListed) list += ", ...";
  std::string text = fmt::format(
      "{} of {} cells ({:.3g} %, {:.3g} % of the volume) have no positive split by the rule: "
      "cells {}; {} split from another corner or diagonal, {} from a centre point, {} with "
      "face points",
      s.warped, s.cells, 100.0 * double(s.warped) / double(s.cells ? s.cells : 1),
      100.0 * s.warped_volume, list, s.other_split, s.cell_point, s.face_points);
  if (s.followers > 0) text += fmt::format(" ({} neighbours followed)", s.followers);
  if (s.dropped > 0) {
    text +=
        fmt::format(", {} left out ({:.3g} % of the volume", s.dropped, 100.0 * s.dropped_volume);
    if (s.inverted > 0) text += fmt::format("; {} inverted or flat", s.inverted);
    text += fmt::format("); largest left out: cell {} ({:.3g} % of the volume)", s.worst_cell,
                        100.0 * s.worst_value);
  } else {
    text += fmt::format(
        ", none left out; most warped: cell {} (its rule split's smallest "
        "tetrahedron {:.3g} % of the split's volume)",
        s.worst_cell, 100.0 * s.worst_value);
  }
  return text;
}

}  // namespace hv
