#include "store/store_shards.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "store/store_writer.h"

namespace hv {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kPartFormat = "hv-store-part";
// The most steps a part record may declare: the finalizer sizes tables by the count (a store
// of this many steps would hold millions of chunk files; none is near it).
constexpr uint64_t kMaxPartSteps = uint64_t(1) << 24;

struct Part {
  std::string file;
  Shard shard;
  uint64_t step_count = 0;
  Manifest manifest;
};

// The part at `path`; nullopt when it is gone (a shard that finalized removed it meanwhile).
std::optional<Part> read_part(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::stringstream text;
  text << in.rdbuf();
  const std::string where = path.string();
  const json j = json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object() || j.value("format", "") != kPartFormat ||
      !j.contains("manifest") || !j["shard"].is_number_unsigned() ||
      !j["shards"].is_number_unsigned() || !j["steps"].is_number_unsigned())
    fail(ExitCode::corrupt_store,
         "{}: not a shard's part record (remove it and rerun that shard with --resume)", where);
  // Counts that size the finalizer's tables: steps at most kMaxPartSteps, 1 <= shards <= steps
  // (one shard per step at most), shard < shards.
  const uint64_t steps = j["steps"].get<uint64_t>(), shards = j["shards"].get<uint64_t>(),
                 shard = j["shard"].get<uint64_t>();
  if (steps < 1 || steps > kMaxPartSteps || shards < 1 || shards > steps || shard >= shards)
    fail(ExitCode::corrupt_store,
         "{}: shard {} of {} in a store of {} steps is not a shard's part record (at most {} "
         "steps; remove it and rerun that shard with --resume)",
         where, shard, shards, steps, kMaxPartSteps);
  Part part;
  part.file = path.filename().string();
  part.shard = Shard{int64_t(shard), int64_t(shards), part.file};
  part.step_count = steps;
  part.manifest = manifest_from_json(j["manifest"], where, /*part=*/true);
  return part;
}

// "3-5, 9" of sorted indices.
std::string ranges_text(const std::vector<int64_t>& sorted) {
  std::string text;
  for (size_t i = 0; i < sorted.size();) {
    size_t j = i;
    while (j + 1 < sorted.size() && sorted[j + 1] == sorted[j] + 1) ++j;
    text += fmt::format(
        "{}{}", text.empty() ? "" : ", ",
        i == j ? std::to_string(sorted[i]) : fmt::format("{}-{}", sorted[i], sorted[j]));
    i = j + 1;
  }
  return text;
}

bool same_chunk(const ManifestChunk& a, const ManifestChunk& b) {
  return a.file == b.file && a.bytes == b.bytes && a.checksum == b.checksum;
}

}  // namespace

std::string shard_part_name(const Shard& shard) {
  return fmt::format("shard_{:04d}_of_{:04d}.part", shard.index, shard.count);
}

bool is_shard_part_name(const std::string& name) {
  const std::string suffix = ".part";
  return name.rfind("shard_", 0) == 0 && name.size() > suffix.size() + 6 &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void write_shard_part(const std::string& dir, const Shard& shard, const Manifest& manifest,
                      uint64_t step_count) {
  const json j = {{"format", kPartFormat},
                  {"shard", shard.index},
                  {"shards", shard.count},
                  {"steps", step_count},
                  {"manifest", manifest_to_json(manifest)}};
  write_file_atomically((fs::path(dir) / shard_part_name(shard)).string(), j.dump(2) + "\n");
}

std::string FinalizeResult::describe_missing() const {
  std::string text = fmt::format("step{} {}", missing.size() == 1 ? "" : "s", ranges_text(missing));
  if (!shards.empty()) {
    std::string list;
    for (const std::string& s : shards) list += (list.empty() ? "" : ", ") + s;
    text += fmt::format(" (shard{} {})", shards.size() == 1 ? "" : "s", list);
  }
  return text;
}

FinalizeResult finalize_sharded_store(const std::string& dir) {
  std::vector<Part> parts;
  std::error_code ec;
  std::vector<fs::path> files;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (is_shard_part_name(it->path().filename().string())) files.push_back(it->path());
  if (ec) fail(ExitCode::runtime, "{}: cannot list the store: {}", dir, ec.message());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files)
    if (std::optional<Part> part = read_part(f)) parts.push_back(std::move(*part));

  // A manifest already there (a store finished before; one shard rerun since) counts as the
  // oldest part.
  std::optional<Manifest> existing;
  if (fs::exists(fs::path(dir) / kManifestName, ec)) {
    try {
      existing = read_manifest(dir);
    } catch (const Error&) {
      existing.reset();  // a torn or foreign manifest is rewritten from the parts
    }
  }
  FinalizeResult result;
  if (parts.empty()) {
    if (existing) {
      result.complete = true;
      result.steps = result.steps_done = existing->steps.size();
      return result;
    }
    fail(ExitCode::corrupt_store,
         "{}: no shard has finished there (no shard_*.part and no manifest.json); run "
         "hv-preprocess --shard I/N for every shard first",
         dir);
  }
  const Part& first = parts.front();
  for (const Part& p : parts) {
    if (p.manifest.fingerprint != first.manifest.fingerprint || p.step_count != first.step_count)
      fail(ExitCode::usage,
           "{}: {} and {} were made with other settings or steps (fingerprints {} and {}); "
           "rerun the shards of one run with --force, or remove the stray part",
           dir, first.file, p.file, checksum_hex(first.manifest.fingerprint),
           checksum_hex(p.manifest.fingerprint));
  }
  if (existing && existing->fingerprint != first.manifest.fingerprint) existing.reset();

  Manifest manifest = first.manifest;
  manifest.steps.assign(first.step_count, ManifestStep{});
  std::vector<bool> have(first.step_count, false);
  std::vector<std::string> from(first.step_count);
  manifest.base = ManifestChunk{};
  if (existing && existing->steps.size() == first.step_count) {
    manifest.base = existing->base;
    for (size_t i = 0; i < existing->steps.size(); ++i) {
      manifest.steps[i] = existing->steps[i];
      have[i] = true;
    }
  }
  // Parts are newer than the manifest; among parts, two that list one step must agree.
  std::vector<bool> from_part(first.step_count, false);
  for (const Part& p : parts) {
    if (!p.manifest.base.file.empty()) manifest.base = p.manifest.base;
    for (const ManifestStep& s : p.manifest.steps) {
      if (s.index < 0 || uint64_t(s.index) >= first.step_count)
        fail(ExitCode::corrupt_store, "{}/{}: step {} is not in a store of {} steps", dir, p.file,
             s.index, first.step_count);
      const size_t i = size_t(s.index);
      if (from_part[i] && !same_chunk(manifest.steps[i].chunk, s.chunk))
        fail(ExitCode::usage,
             "{}: {} and {} disagree about step {} ({} of {} and of {} bytes); rerun one of them "
             "with --force",
             dir, from[i], p.file, i, s.chunk.file, manifest.steps[i].chunk.bytes, s.chunk.bytes);
      manifest.steps[i] = s;
      have[i] = from_part[i] = true;
      from[i] = p.file;
    }
  }
  result.steps = first.step_count;
  for (size_t i = 0; i < have.size(); ++i) {
    if (have[i])
      ++result.steps_done;
    else
      result.missing.push_back(int64_t(i));
  }
  if (manifest.base.file.empty()) {
    // Only the shard of step 0 writes the base; it is missing with step 0 itself.
    if (result.missing.empty() || result.missing.front() != 0) {
      result.missing.insert(result.missing.begin(), 0);
      --result.steps_done;
    }
  }
  if (!result.missing.empty()) {
    // Which shards to rerun, as the parts' own split names them.
    const int64_t count = first.shard.count;
    std::vector<bool> named(size_t(count), false);
    for (int64_t step : result.missing) {
      for (int64_t s = 0; s < count; ++s) {
        const Shard shard{s, count, ""};
        if (shard_block(int64_t(first.step_count), shard).contains(step) && !named[size_t(s)]) {
          named[size_t(s)] = true;
          result.shards.push_back(shard.text());
        }
      }
    }
    return result;
  }
  const StoreWriter writer(dir, manifest.fingerprint, Codec::none);
  writer.finish(manifest);
  for (const fs::path& f : files) fs::remove(f, ec);
  result.complete = true;
  return result;
}

void remove_shard_parts(const std::string& dir) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (is_shard_part_name(it->path().filename().string())) files.push_back(it->path());
  for (const fs::path& f : files) fs::remove(f, ec);
}

}  // namespace hv
