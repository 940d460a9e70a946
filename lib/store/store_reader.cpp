#include "store/store_reader.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <optional>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "store/chunk_io.h"
#include "store/store_validate.h"

namespace hv {

namespace fs = std::filesystem;

struct StoreReader::State {
  std::string dir;
  Manifest manifest;
  mutable std::mutex base_mutex;
  mutable std::shared_ptr<const StepProduct> base;
};

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string section_label(const SectionEntry& e) {
  const char* name = section_kind_name(static_cast<SectionKind>(e.kind));
  return e.variable == kNoVariable ? std::string(name) : fmt::format("{}[{}]", name, e.variable);
}

}  // namespace

StoreReader StoreReader::open(const std::string& store_dir) {
  // What the path is decides the code: nothing there is a usage error (a mistyped name), a
  // file or a directory without any store file is not a store (invalid input), chunks without
  // a manifest are a store whose writing stopped (corrupt), as is a damaged manifest.
  std::error_code ec;
  const fs::file_status status = fs::status(store_dir, ec);
  if (!fs::exists(status))
    fail(ExitCode::usage, "{}: no such store (nothing is there; hv-preprocess makes one)",
         store_dir);
  if (!fs::is_directory(status))
    fail(ExitCode::invalid_input,
         "{}: not a store: a store is the directory hv-preprocess writes (this is a file)",
         store_dir);
  if (!fs::exists(fs::path(store_dir) / kManifestName, ec)) {
    bool chunks = false;
    for (const auto& entry : fs::directory_iterator(store_dir, ec))
      chunks = chunks || entry.path().extension() == ".chunk";
    if (chunks)
      fail(ExitCode::corrupt_store,
           "{}: an unfinished store: chunks but no {} (hv-preprocess stopped before the end; "
           "--resume finishes it)",
           store_dir, kManifestName);
    fail(ExitCode::invalid_input,
         "{}: not a store: the directory has no {} (hv-preprocess makes "
         "a store from a series)",
         store_dir, kManifestName);
  }
  auto state = std::make_shared<State>();
  state->dir = store_dir;
  state->manifest = read_manifest(store_dir);
  const std::string where = (fs::path(store_dir) / kManifestName).string();
  for (const ManifestStep& s : state->manifest.steps) {
    if (s.chunk.file == kBaseChunkName || s.chunk.file == kManifestName) {
      fail(ExitCode::corrupt_store, "{}: step {} names chunk {}", where, s.index, s.chunk.file);
    }
  }
  return StoreReader(std::move(state));
}

const Manifest& StoreReader::manifest() const {
  return state_->manifest;
}
size_t StoreReader::step_count() const {
  return state_->manifest.steps.size();
}
const std::string& StoreReader::directory() const {
  return state_->dir;
}

std::string StoreReader::chunk_path(size_t step) const {
  HV_CHECK(step < step_count());
  return (fs::path(state_->dir) / state_->manifest.steps[step].chunk.file).string();
}

std::string StoreReader::base_path() const {
  return (fs::path(state_->dir) / state_->manifest.base.file).string();
}

std::shared_ptr<const StepProduct> StoreReader::base() const {
  std::lock_guard<std::mutex> lock(state_->base_mutex);
  if (!state_->base) {
    const ChunkFile chunk = ChunkFile::open(base_path(), state_->manifest.base.bytes);
    if (chunk.header().fingerprint != state_->manifest.fingerprint) {
      fail(ExitCode::corrupt_store, "{}: header: made with other settings than the manifest",
           base_path());
    }
    state_->base = std::make_shared<const StepProduct>(decode_base(chunk));
  }
  return state_->base;
}

StepSummary StoreReader::read_summary(size_t step) const {
  if (step >= step_count()) {
    fail(ExitCode::usage, "{}: step {} out of range (the store has {} steps)", state_->dir, step,
         step_count());
  }
  const ChunkFile chunk =
      ChunkFile::open(chunk_path(step), state_->manifest.steps[step].chunk.bytes);
  return decode_summary(chunk, state_->manifest.variables.size());
}

std::vector<StepSummary> StoreReader::readable_summaries(const std::string& what) const {
  std::vector<StepSummary> summaries;
  std::optional<Error> first_error;
  for (size_t step = 0; step < step_count(); ++step) {
    // A step that cannot be read fails its own frames later; the rest still count.
    try {
      summaries.push_back(read_summary(step));
    } catch (const Error& e) {
      spdlog::warn("{}: step {} left out: {}", what, step, e.what());
      if (!first_error) first_error = e;
    }
  }
  if (summaries.empty() && first_error) throw *first_error;  // no step could be read
  return summaries;
}

std::pair<float, float> StoreReader::value_range(size_t variable) const {
  HV_CHECK(variable < state_->manifest.variables.size());
  bool any = false;
  float lo = 0.0f, hi = 0.0f;
  for (const StepSummary& summary :
       readable_summaries("value range of " + state_->manifest.variables[variable].name)) {
    const StepSummaryVariable& v = summary.variables.at(variable);
    if (v.value_min == 0.0f && v.value_max == 0.0f) continue;  // no finite value
    lo = any ? std::min(lo, v.value_min) : v.value_min;
    hi = any ? std::max(hi, v.value_max) : v.value_max;
    any = true;
  }
  return {lo, hi};
}

std::optional<std::pair<float, float>> StoreReader::value_quantiles(size_t variable,
                                                                    double lo_fraction,
                                                                    double hi_fraction) const {
  HV_CHECK(variable < state_->manifest.variables.size());
  std::vector<ValueHistogram> histograms;
  for (StepSummary& summary :
       readable_summaries("value range of " + state_->manifest.variables[variable].name)) {
    ValueHistogram& h = summary.variables.at(variable).histogram;
    if (h.empty()) return std::nullopt;  // a store written before the histograms
    histograms.push_back(std::move(h));
  }
  return histogram_quantiles(histograms, lo_fraction, hi_fraction);
}

uint64_t StoreReader::step_read_bytes(size_t step, const StepNeeds& needs) const {
  const int variable = state_->manifest.variable_index(needs.field);
  HV_CHECK(variable >= 0);
  const ChunkFile chunk =
      ChunkFile::open(chunk_path(step), state_->manifest.steps[step].chunk.bytes);
  // The sections read_parts decodes for these needs (ChunkFile::read counts entry.size).
  uint64_t bytes = 0;
  for (const SectionEntry& e : chunk.sections()) {
    const auto kind = static_cast<SectionKind>(e.kind);
    const bool per_variable = kind == SectionKind::values || kind == SectionKind::gradients ||
                              kind == SectionKind::amr_patches || kind == SectionKind::amr_values;
    if (per_variable && e.variable != static_cast<uint32_t>(variable)) continue;
    if (kind == SectionKind::gradients && !needs.gradients) continue;
    if (kind == SectionKind::kd_stage2 && !needs.kd_stage2) continue;
    bytes += e.size;
  }
  return bytes;
}

StepProduct StoreReader::read_parts(size_t step, int variable, bool gradients, bool kd_stage2,
                                    SectionTiming* timing) const {
  if (step >= step_count()) {
    fail(ExitCode::usage, "{}: step {} out of range (the store has {} steps)", state_->dir, step,
         step_count());
  }
  const Manifest& m = state_->manifest;
  const std::string path = chunk_path(step);
  const ChunkFile chunk = ChunkFile::open(path, m.steps[step].chunk.bytes);
  if (chunk.header().step != static_cast<int64_t>(step)) {
    fail(ExitCode::corrupt_store, "{}: header: step {} where the manifest expects {}", path,
         chunk.header().step, step);
  }
  if (chunk.header().fingerprint != m.fingerprint) {
    fail(ExitCode::corrupt_store, "{}: header: made with other settings than the manifest", path);
  }
  const std::shared_ptr<const StepProduct> base_product = base();
  const StepSummary summary = decode_summary(chunk, m.variables.size(), timing);
  StepProduct product;
  product.step = summary.step;
  product.source_index = summary.source_index;
  product.time = summary.time;
  product.domain = summary.domain;
  product.counters = summary.counters;
  product.blocks = decode_blocks(chunk, *base_product, summary, timing);
  uint64_t vertex_count = 0;
  for (const StepBlock& b : product.blocks) vertex_count += b.positions.size();
  product.variables.resize(m.variables.size());
  for (size_t v = 0; v < m.variables.size(); ++v) {
    if (variable >= 0 && static_cast<size_t>(variable) != v) continue;
    const bool want_gradients = gradients && summary.variables[v].has_gradients;
    // A step without near-body vertices (an AMR-only store) has no vertex gradients to store:
    // lighting needs none there (the AMR's come from its samples).
    if (gradients && !summary.variables[v].has_gradients && variable >= 0 && vertex_count > 0) {
      fail(ExitCode::usage, "{}: no gradients stored for {}", path, m.variables[v].name);
    }
    product.variables[v] =
        decode_variable(chunk, static_cast<uint32_t>(v), vertex_count, want_gradients, timing);
    product.variables[v].value_min = summary.variables[v].value_min;
    product.variables[v].value_max = summary.variables[v].value_max;
  }
  decode_kd(chunk, kd_stage2, product.kd_stage1, product.kd_stage2, timing);
  return product;
}

HostStep StoreReader::read_step(size_t step, const StepNeeds& needs, ReadStats* stats,
                                bool page_locked) const {
  const auto start = std::chrono::steady_clock::now();
  const int variable = state_->manifest.variable_index(needs.field);
  if (variable < 0) {
    std::string names;
    for (const ManifestVariable& v : state_->manifest.variables) {
      names += (names.empty() ? "" : ", ") + v.name;
    }
    fail(ExitCode::usage, "{}: no variable '{}' in the store (it has: {})", state_->dir,
         needs.field, names);
  }
  SectionTiming timing;
  const StepProduct product = read_parts(step, variable, needs.gradients, needs.kd_stage2, &timing);
  HostStep host = assemble_host_step(product, static_cast<size_t>(variable), needs.field,
                                     needs.gradients, needs.kd_stage2, page_locked);
  require_sound_step(host.view(), chunk_path(step));
  if (stats != nullptr) {
    stats->bytes_read += timing.bytes_read;
    stats->read_s += timing.read_s;
    stats->decompress_s += timing.decompress_s;
    stats->reconstruct_s += seconds_since(start) - timing.read_s - timing.decompress_s;
  }
  return host;
}

StepProduct StoreReader::read_product(size_t step) const {
  return read_parts(step, -1, true, true, nullptr);
}

std::vector<StoreProblem> StoreReader::verify() const {
  std::vector<StoreProblem> problems;
  const Manifest& m = state_->manifest;
  // File level and section level first, so that damage is named by its section.
  auto check_file = [&](const std::string& path, const ManifestChunk& expected) -> bool {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) {
      problems.push_back({path, "", "missing chunk file"});
      return false;
    }
    try {
      const ChunkFile chunk = ChunkFile::open(path, expected.bytes);
      if (chunk.header().fingerprint != m.fingerprint) {
        problems.push_back({path, "header", "made with other settings than the manifest"});
        return false;
      }
      for (const SectionEntry& entry : chunk.sections()) {
        try {
          chunk.read(entry);
        } catch (const Error& e) {
          problems.push_back({path, section_label(entry), e.what()});
          return false;
        }
      }
    } catch (const Error& e) {
      const std::string message = e.what();
      const bool table = message.find("section table") != std::string::npos;
      problems.push_back({path, table ? "section table" : "header", message});
      return false;
    }
    if (file_xxhash64(path) != expected.checksum) {
      problems.push_back({path, "", "file checksum differs from the manifest's"});
      return false;
    }
    return true;
  };
  const bool base_ok = check_file(base_path(), m.base);
  if (base_ok) {
    try {
      base();
    } catch (const Error& e) {
      problems.push_back({base_path(), "", e.what()});
      return problems;
    }
  } else {
    return problems;  // nothing can be rebuilt without the base
  }
  for (size_t s = 0; s < step_count(); ++s) {
    const std::string path = chunk_path(s);
    if (!check_file(path, m.steps[s].chunk)) continue;
    try {
      const StepProduct product = read_product(s);
      if (product.time != m.steps[s].time || product.source_index != m.steps[s].source_index) {
        problems.push_back({path, "summary", "time or source index differs from the manifest"});
        continue;
      }
      for (size_t v = 0; v < m.variables.size(); ++v) {
        const HostStep host = assemble_host_step(product, v, m.variables[v].name, true, true);
        const std::vector<std::string> found = check_step(host.view(), path, 1);
        if (!found.empty()) {
          problems.push_back({path, "", found.front()});
          break;
        }
      }
    } catch (const Error& e) {
      problems.push_back({path, "", e.what()});
    }
  }
  return problems;
}

}  // namespace hv
