#include "render/scene_overrides.h"

#include <cctype>

#include "core/error.h"

namespace hv {
namespace {

std::vector<std::string> split_key(const std::string& key, const std::string& where) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? dot : dot - start);
    bool ok = !part.empty();
    for (char c : part) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_');
    if (!ok)
      fail(ExitCode::usage, "{}: \"{}\" is not a dotted scene key (e.g. camera.view_angle)", where,
           key);
    parts.push_back(part);
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return parts;
}

// A word that TOML does not read as a value but a user means as a string: pressure, Viridis.
bool bare_word(const std::string& text) {
  if (text.empty() || !std::isalpha(static_cast<unsigned char>(text[0]))) return false;
  for (char c : text)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
          c == ' ' || c == '/' || c == '(' || c == ')'))
      return false;
  return true;
}

}  // namespace

void apply_scene_overrides(toml::table& root, const std::vector<std::string>& overrides) {
  for (const std::string& item : overrides) {
    const std::string where = kSetSourcePrefix + item;
    const size_t eq = item.find('=');
    if (eq == std::string::npos)
      fail(ExitCode::usage, "{}: expected KEY=VALUE (e.g. --set camera.view_angle=25)", where);
    const std::string key = item.substr(0, eq);
    const std::string value = item.substr(eq + 1);
    const std::vector<std::string> path = split_key(key, where);

    toml::table parsed;
    try {
      parsed = toml::parse("value = " + value, where);
    } catch (const toml::parse_error& e) {
      if (!bare_word(value))
        fail(ExitCode::usage, "{}: the value is not TOML ({}); quote a string as '\"text\"'", where,
             e.description());
      // bare_word admits no quote or backslash, so the quoted form is the string itself.
      parsed = toml::parse("value = \"" + value + "\"", where);
    }
    toml::table* table = &root;
    std::string walked;
    for (size_t i = 0; i + 1 < path.size(); ++i) {
      walked += (walked.empty() ? "" : ".") + path[i];
      toml::node* next = table->get(path[i]);
      if (!next) {
        table->insert_or_assign(path[i], toml::table{});
        next = table->get(path[i]);
      }
      if (!next->is_table())
        fail(ExitCode::usage, "{}: {} is a value, not a table, so it has no key {}", where, walked,
             path[i + 1]);
      table = next->as_table();
    }
    table->insert_or_assign(path.back(), std::move(*parsed.get("value")));
  }
}

}  // namespace hv
