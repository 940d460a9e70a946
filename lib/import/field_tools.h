// Field handling shared by the CGNS and plotfile readers: both formats store vectors as one
// scalar per component, which hv reads back as one vector array (as VTK files hold them), so
// that a field is named and shaped the same whichever format it came from.
#pragma once

#include <string>
#include <vector>

#include "mesh/hybrid_step.h"

namespace hv {

// A field as hv names it and the stored scalars it is made of (one, or three components in
// x, y, z order).
struct FieldSource {
  std::string name;
  std::vector<std::string> components;
};

// Groups stored scalar names into fields: "<v>X", "<v>Y", "<v>Z" (the CGNS convention, e.g.
// VelocityX) and "x_<v>", "y_<v>", "z_<v>" (the AMReX one, e.g. x_velocity) become the vector
// "<v>" when all three are there; everything else stays a scalar. Order: by first appearance.
std::vector<FieldSource> group_components(const std::vector<std::string>& names);

// The fields whose names `wanted` lists (empty: all), with "<v>_magnitude" selecting "<v>".
std::vector<FieldSource> select_sources(const std::vector<FieldSource>& sources,
                                        const std::vector<std::string>& wanted,
                                        const std::vector<std::string>& magnitudes);

// Appends "<name>_magnitude" for each vector array named in `names` (Error(invalid_input)
// naming `where` for a scalar).
void add_magnitudes(std::vector<DataArray>& arrays, const std::vector<std::string>& names,
                    const std::string& where);

// Keeps only the arrays named in `fields` (all when empty) and those in `also`.
void keep_fields(std::vector<DataArray>& arrays, const std::vector<std::string>& fields,
                 const std::vector<std::string>& also = {});

// True for an overset blanking field's name (IBLANK in any case).
bool is_blanking_name(const std::string& name);

}  // namespace hv
