#include "import/field_tools.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <map>

#include "core/error.h"

namespace hv {

namespace {

// "VelocityX" -> ("Velocity", 0), "y_velocity" -> ("velocity", 1); axis -1 when neither.
std::pair<std::string, int> split_component(const std::string& name) {
  if (name.size() > 2 && name[1] == '_' && (name[0] == 'x' || name[0] == 'y' || name[0] == 'z'))
    return {"\x01" + name.substr(2), name[0] - 'x'};  // \x01 keeps the two conventions apart
  if (name.size() > 1) {
    const char last = name.back();
    if (last == 'X' || last == 'Y' || last == 'Z')
      return {name.substr(0, name.size() - 1), last - 'X'};
  }
  return {name, -1};
}

}  // namespace

std::vector<FieldSource> group_components(const std::vector<std::string>& names) {
  std::map<std::string, std::array<std::string, 3>> vectors;
  for (const std::string& name : names) {
    const auto [base, axis] = split_component(name);
    if (axis >= 0) vectors[base][static_cast<size_t>(axis)] = name;
  }
  std::vector<FieldSource> out;
  std::vector<std::string> emitted;
  for (const std::string& name : names) {
    const auto [base, axis] = split_component(name);
    const auto it = vectors.find(base);
    const bool complete = axis >= 0 && it != vectors.end() && !it->second[0].empty() &&
                          !it->second[1].empty() && !it->second[2].empty();
    if (!complete) {
      out.push_back({name, {name}});
      continue;
    }
    if (std::find(emitted.begin(), emitted.end(), base) != emitted.end()) continue;
    emitted.push_back(base);
    const std::string vector_name = base[0] == '\x01' ? base.substr(1) : base;
    out.push_back({vector_name, {it->second[0], it->second[1], it->second[2]}});
  }
  return out;
}

std::vector<FieldSource> select_sources(const std::vector<FieldSource>& sources,
                                        const std::vector<std::string>& wanted,
                                        const std::vector<std::string>& magnitudes) {
  if (wanted.empty()) return sources;
  std::vector<FieldSource> out;
  for (const FieldSource& s : sources) {
    bool keep = std::find(wanted.begin(), wanted.end(), s.name) != wanted.end();
    for (const std::string& m : magnitudes)
      if (m == s.name && std::find(wanted.begin(), wanted.end(), m + "_magnitude") != wanted.end())
        keep = true;
    if (keep) out.push_back(s);
  }
  return out;
}

void add_magnitudes(std::vector<DataArray>& arrays, const std::vector<std::string>& names,
                    const std::string& where) {
  for (const std::string& name : names) {
    const size_t count = arrays.size();
    for (size_t i = 0; i < count; ++i) {
      if (arrays[i].name != name) continue;
      if (arrays[i].components < 2)
        fail(ExitCode::invalid_input, "{}: '{}' has {} component, no magnitude to take", where,
             name, arrays[i].components);
      DataArray magnitude;
      magnitude.name = name + "_magnitude";
      magnitude.association = arrays[i].association;
      const uint64_t tuples = arrays[i].tuple_count();
      const int c = arrays[i].components;
      magnitude.values.resize(tuples);
      for (uint64_t t = 0; t < tuples; ++t) {
        double sum = 0;
        for (int k = 0; k < c; ++k) {
          const double v = arrays[i].values[t * c + static_cast<uint64_t>(k)];
          sum += v * v;
        }
        magnitude.values[t] = static_cast<float>(std::sqrt(sum));
      }
      arrays.push_back(std::move(magnitude));
    }
  }
}

void keep_fields(std::vector<DataArray>& arrays, const std::vector<std::string>& fields,
                 const std::vector<std::string>& also) {
  if (fields.empty()) return;
  std::erase_if(arrays, [&](const DataArray& a) {
    return std::find(fields.begin(), fields.end(), a.name) == fields.end() &&
           std::find(also.begin(), also.end(), a.name) == also.end();
  });
}

bool is_blanking_name(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return lower == "iblank";
}

}  // namespace hv
