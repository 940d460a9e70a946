// The colour maps users know from ParaView, by name, without a file: Viridis, Inferno, Magma,
// Plasma, Cividis, Turbo, Cool to Warm, Rainbow Uniform, Black-Body Radiation, Jet, X Ray. They
// ship in ParaView's preset JSON as configs/colormaps/paraview_presets.json (installed to
// share/hv/configs/colormaps; made by scripts/make_colormap_presets.py) and are compiled in.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "render/colormap.h"

namespace hv {

// The presets' names as ParaView spells them ("Viridis (matplotlib)", "Black-Body Radiation").
std::vector<std::string> colormap_preset_names();

// The preset `name` names: its exact name, or the same ignoring case, spaces, punctuation and a
// "(matplotlib)" suffix ("viridis", "cool to warm", "XRay"), or the one name it begins
// ("black-body"). Throws hv::Error(usage) naming `where`, with the names and the nearest one.
ColorMap colormap_preset(const std::string& name, const std::string& where);
// The same, or nothing when no preset has that name.
std::optional<ColorMap> find_colormap_preset(const std::string& name);

}  // namespace hv
