#include "render/colormap_presets.h"

#include <cctype>
#include <mutex>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/suggest.h"

namespace hv {

extern const char* const kColormapPresetsJson;  // generated from the JSON file

namespace {

const nlohmann::json& presets() {
  static const nlohmann::json doc = nlohmann::json::parse(kColormapPresetsJson);
  return doc;
}

// "Viridis (matplotlib)" -> "viridis", "Black-Body Radiation" -> "blackbodyradiation".
std::string folded(std::string name) {
  const std::string suffix = "(matplotlib)";
  if (name.size() > suffix.size() &&
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
    name.resize(name.size() - suffix.size());
  std::string out;
  for (char c : name)
    if (std::isalnum(static_cast<unsigned char>(c)))
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// The preset's name as ParaView spells it, or empty when none matches.
std::string matching_name(const std::string& name, const std::vector<std::string>& names) {
  for (const std::string& n : names)
    if (n == name) return n;
  const std::string key = folded(name);
  if (key.empty()) return {};
  for (const std::string& n : names)
    if (folded(n) == key) return n;
  std::vector<std::string> prefixed;
  for (const std::string& n : names)
    if (folded(n).rfind(key, 0) == 0) prefixed.push_back(n);
  return prefixed.size() == 1 ? prefixed.front() : std::string();
}

ColorMap load_preset(const std::string& exact_name) {
  return parse_paraview_colormap(presets().dump(), "hv's presets", exact_name);
}

}  // namespace

std::optional<ColorMap> find_colormap_preset(const std::string& name) {
  const std::string chosen = matching_name(name, colormap_preset_names());
  if (chosen.empty()) return std::nullopt;
  return load_preset(chosen);
}

std::vector<std::string> colormap_preset_names() {
  std::vector<std::string> names;
  for (const auto& preset : presets()) names.push_back(preset.value("Name", std::string()));
  return names;
}

ColorMap colormap_preset(const std::string& name, const std::string& where) {
  const std::vector<std::string> names = colormap_preset_names();
  const std::string chosen = matching_name(name, names);
  if (chosen.empty()) {
    std::string list;
    for (const std::string& n : names) list += (list.empty() ? "" : ", ") + ("\"" + n + "\"");
    // Near misses are looked for among the folded names ("viridsi" is near "viridis").
    std::vector<std::string> keys;
    for (const std::string& n : names) keys.push_back(folded(n));
    std::string hint;
    if (const auto key = closest_match(folded(name), keys))
      for (size_t i = 0; i < keys.size(); ++i)
        if (keys[i] == *key) hint = " (did you mean \"" + names[i] + "\"?)";
    fail(ExitCode::usage,
         "{}: no colour map preset named \"{}\"{}; the presets are {} (or give "
         "a ParaView preset file as transfer_function.colormap)",
         where, name, hint, list);
  }
  return load_preset(chosen);
}

}  // namespace hv
