#include "store/manifest.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace hv {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json box_json(const Box3f& box) {
  return json{{"lo", {box.lo.x, box.lo.y, box.lo.z}}, {"hi", {box.hi.x, box.hi.y, box.hi.z}}};
}

json chunk_json(const ManifestChunk& chunk) {
  return json{
      {"file", chunk.file}, {"bytes", chunk.bytes}, {"xxh64", checksum_hex(chunk.checksum)}};
}

// Typed access that names the key path on failure.
class Reader {
 public:
  explicit Reader(std::string where) : where_(std::move(where)) {}

  const json& at(const json& object, const char* key, const std::string& path) const {
    if (!object.is_object()) bad(path, "is not an object");
    auto it = object.find(key);
    if (it == object.end()) bad(path + "." + key, "is missing");
    return *it;
  }
  std::string text(const json& object, const char* key, const std::string& path) const {
    const json& v = at(object, key, path);
    if (!v.is_string()) bad(path + "." + key, "is not a string");
    return v.get<std::string>();
  }
  uint64_t count(const json& object, const char* key, const std::string& path) const {
    const json& v = at(object, key, path);
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<int64_t>() >= 0)) {
      bad(path + "." + key, "is not a non-negative integer");
    }
    return v.get<uint64_t>();
  }
  int64_t integer(const json& object, const char* key, const std::string& path) const {
    const json& v = at(object, key, path);
    if (!v.is_number_integer()) bad(path + "." + key, "is not an integer");
    return v.get<int64_t>();
  }
  double number(const json& object, const char* key, const std::string& path) const {
    const json& v = at(object, key, path);
    if (!v.is_number()) bad(path + "." + key, "is not a number");
    return v.get<double>();
  }
  const json& array(const json& object, const char* key, const std::string& path) const {
    const json& v = at(object, key, path);
    if (!v.is_array()) bad(path + "." + key, "is not an array");
    return v;
  }
  Vec3f vec3(const json& object, const char* key, const std::string& path) const {
    const json& v = array(object, key, path);
    if (v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number()) {
      bad(path + "." + key, "is not three numbers");
    }
    return {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
  }
  ManifestChunk chunk(const json& object, const std::string& path) const {
    ManifestChunk c;
    c.file = text(object, "file", path);
    if (c.file.empty() || c.file.find('/') != std::string::npos || c.file == "." ||
        c.file == "..") {
      bad(path + ".file", "is not a plain file name");
    }
    c.bytes = count(object, "bytes", path);
    const std::string hex = text(object, "xxh64", path);
    if (hex.size() != 16 || hex.find_first_not_of("0123456789abcdef") != std::string::npos) {
      bad(path + ".xxh64", "is not 16 hex digits");
    }
    c.checksum = std::stoull(hex, nullptr, 16);
    return c;
  }
  [[noreturn]] void bad(const std::string& path, const char* what) const {
    fail(ExitCode::corrupt_store, "{}: key {} {}", where_, path, what);
  }

 private:
  std::string where_;
};

}  // namespace

int Manifest::variable_index(const std::string& name) const {
  for (size_t i = 0; i < variables.size(); ++i) {
    if (variables[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

uint64_t Manifest::total_bytes() const {
  uint64_t total = base.bytes;
  for (const ManifestStep& s : steps) total += s.chunk.bytes;
  return total;
}

std::string checksum_hex(uint64_t checksum) {
  return fmt::format("{:016x}", checksum);
}

json manifest_to_json(const Manifest& m) {
  json blocks = json::array();
  for (const ManifestBlock& b : m.blocks) {
    blocks.push_back(
        {{"name", b.name}, {"points", b.points}, {"cells", b.cells}, {"tets", b.tets}});
  }
  json variables = json::array();
  for (const ManifestVariable& v : m.variables) {
    variables.push_back({{"name", v.name}, {"association", v.association}});
  }
  json steps = json::array();
  for (const ManifestStep& s : m.steps) {
    steps.push_back({{"index", s.index},
                     {"source_index", s.source_index},
                     {"time", s.time},
                     {"chunk", chunk_json(s.chunk)}});
  }
  return json{{"format", "hv-store"},
              {"format_version", m.format_version},
              {"source", m.source},
              {"created_by", m.created_by},
              {"fingerprint", checksum_hex(m.fingerprint)},
              {"settings", m.settings},
              {"dataset",
               {{"blocks", blocks},
                {"amr_levels", m.amr_levels},
                {"amr_patches", m.amr_patches},
                {"domain", box_json(m.domain)}}},
              {"variables", variables},
              {"base", m.base.file.empty() ? json(nullptr) : chunk_json(m.base)},
              {"steps", steps}};
}

Manifest manifest_from_json(const json& j, const std::string& where, bool part) {
  Reader r(where);
  Manifest m;
  if (r.text(j, "format", "") != "hv-store") r.bad(".format", "is not \"hv-store\"");
  m.format_version = static_cast<int>(r.integer(j, "format_version", ""));
  if (m.format_version != kStoreFormatVersion) {
    fail(ExitCode::corrupt_store, "{}: format_version {} (this build reads {})", where,
         m.format_version, kStoreFormatVersion);
  }
  m.source = r.text(j, "source", "");
  m.created_by = r.text(j, "created_by", "");
  const std::string fingerprint = r.text(j, "fingerprint", "");
  if (fingerprint.size() != 16 ||
      fingerprint.find_first_not_of("0123456789abcdef") != std::string::npos) {
    r.bad(".fingerprint", "is not 16 hex digits");
  }
  m.fingerprint = std::stoull(fingerprint, nullptr, 16);
  m.settings = r.at(j, "settings", "");
  const json& dataset = r.at(j, "dataset", "");
  const json& blocks = r.array(dataset, "blocks", ".dataset");
  for (size_t i = 0; i < blocks.size(); ++i) {
    const std::string path = fmt::format(".dataset.blocks[{}]", i);
    m.blocks.push_back({r.text(blocks[i], "name", path), r.count(blocks[i], "points", path),
                        r.count(blocks[i], "cells", path), r.count(blocks[i], "tets", path)});
  }
  m.amr_levels = static_cast<int32_t>(r.count(dataset, "amr_levels", ".dataset"));
  m.amr_patches = r.count(dataset, "amr_patches", ".dataset");
  const json& domain = r.at(dataset, "domain", ".dataset");
  m.domain.lo = r.vec3(domain, "lo", ".dataset.domain");
  m.domain.hi = r.vec3(domain, "hi", ".dataset.domain");
  const json& variables = r.array(j, "variables", "");
  for (size_t i = 0; i < variables.size(); ++i) {
    const std::string path = fmt::format(".variables[{}]", i);
    ManifestVariable v{r.text(variables[i], "name", path),
                       r.text(variables[i], "association", path)};
    if (v.name.empty()) r.bad(path + ".name", "is empty");
    if (m.variable_index(v.name) >= 0) r.bad(path + ".name", "repeats an earlier variable");
    m.variables.push_back(std::move(v));
  }
  if (!part || !r.at(j, "base", "").is_null()) m.base = r.chunk(r.at(j, "base", ""), ".base");
  const json& steps = r.array(j, "steps", "");
  for (size_t i = 0; i < steps.size(); ++i) {
    const std::string path = fmt::format(".steps[{}]", i);
    ManifestStep s;
    s.index = r.integer(steps[i], "index", path);
    const bool in_order = part ? s.index >= 0 && (m.steps.empty() || s.index > m.steps.back().index)
                               : s.index == static_cast<int64_t>(i);
    if (!in_order) r.bad(path + ".index", "is out of sequence");
    s.source_index = r.integer(steps[i], "source_index", path);
    s.time = r.number(steps[i], "time", path);
    s.chunk = r.chunk(r.at(steps[i], "chunk", path), path + ".chunk");
    m.steps.push_back(std::move(s));
  }
  if (m.steps.empty() && !part) r.bad(".steps", "is empty");
  return m;
}

void write_manifest(const std::string& store_dir, const Manifest& manifest) {
  const fs::path path = fs::path(store_dir) / kManifestName;
  write_file_atomically(path.string(), manifest_to_json(manifest).dump(2) + "\n");
}

Manifest read_manifest(const std::string& store_dir) {
  const fs::path path = fs::path(store_dir) / kManifestName;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    fail(ExitCode::corrupt_store, "{}: cannot open (not a store, or an unfinished one)",
         path.string());
  }
  std::stringstream text;
  text << in.rdbuf();
  json j = json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) fail(ExitCode::corrupt_store, "{}: not valid JSON", path.string());
  return manifest_from_json(j, path.string());
}

}  // namespace hv
