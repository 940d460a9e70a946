#include "store/store_writer.h"

#include <filesystem>

#include <spdlog/spdlog.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "store/chunk_io.h"
#include "store/store_lock.h"
#include "store/store_sections.h"
#include "store/store_shards.h"

namespace hv {

namespace fs = std::filesystem;

namespace {

// A store holds its manifest, chunks, writer locks, the part records of shards, and
// temporaries of any of these.
bool is_store_name(const std::string& name) {
  const std::string suffix = ".chunk";
  return name == kManifestName || is_lock_file_name(name) || is_shard_part_name(name) ||
         (name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0);
}

bool is_store_file(const std::string& name) {
  if (const auto temporary = parse_temporary_name(name))
    return is_store_name(temporary->final_name);
  return is_store_name(name);
}

std::optional<ManifestChunk> verified_chunk(const std::string& dir, const std::string& name,
                                            ChunkKind kind, int64_t step, uint64_t fingerprint) {
  const std::string path = (fs::path(dir) / name).string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  try {
    const ChunkFile chunk = ChunkFile::open(path);
    const ChunkHeader& h = chunk.header();
    if (h.chunk_kind != static_cast<uint32_t>(kind) || h.step != step ||
        h.fingerprint != fingerprint) {
      return std::nullopt;
    }
    for (const SectionEntry& entry : chunk.sections()) chunk.read(entry);
    return ManifestChunk{name, h.file_size, file_xxhash64(path)};
  } catch (const Error&) {
    return std::nullopt;
  }
}

void refuse_foreign_files(const std::string& dir) {
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (!is_lock_file_name(name) && !is_store_file(name))
      fail(ExitCode::usage,
           "{}: exists and holds files that are not part of a store ({}); refusing to touch it",
           dir, name);
  }
}

}  // namespace

PreparedStore prepare_shard_directory(const std::string& dir, StoreOpenMode mode,
                                      const Shard& shard, IndexBlock steps, bool with_base,
                                      uint64_t fingerprint, const std::string& tool) {
  PreparedStore prepared;
  std::error_code ec;
  // Several shards start at once: the directory may appear between the test and the making.
  if (!fs::is_directory(dir, ec)) {
    prepared.created = fs::create_directories(dir, ec);
    if (!fs::is_directory(dir, ec))
      fail(ExitCode::runtime, "{}: cannot create the store directory: {}", dir,
           ec ? ec.message() : "exists and is not a directory");
  }
  prepared.lock = lock_store(dir, fmt::format("shard-{}-of-{}", shard.index, shard.count), tool);
  refuse_foreign_files(dir);
  // Other shards are at work here: only what dead writers of this host left goes.
  remove_stale_temporaries(dir);
  std::vector<std::string> own;
  if (with_base) own.push_back(kBaseChunkName);
  for (int64_t i = steps.first; i < steps.end(); ++i) own.push_back(step_chunk_name(size_t(i)));
  own.push_back(shard_part_name(shard));
  const bool has_manifest = fs::exists(fs::path(dir) / kManifestName, ec);
  if (mode == StoreOpenMode::fresh) {
    if (has_manifest)
      fail(ExitCode::usage,
           "{}: a store exists there; pass --force to overwrite this shard's part of it or "
           "--resume to finish it",
           dir);
    for (const std::string& name : own)
      if (fs::exists(fs::path(dir) / name, ec))
        fail(ExitCode::usage,
             "{}: {} of shard {} is there already (an earlier run of this shard?); pass --resume "
             "to keep what verifies or --force to redo the shard",
             dir, name, shard.text());
  } else if (mode == StoreOpenMode::force) {
    bool ours = false;
    if (has_manifest) {
      try {
        ours = read_manifest(dir).fingerprint == fingerprint;
      } catch (const Error&) {
        ours = false;
      }
    }
    if (has_manifest && !ours && !fs::remove(fs::path(dir) / kManifestName, ec) && ec)
      fail(ExitCode::runtime, "{}/{}: cannot remove: {}", dir, kManifestName, ec.message());
    const fs::path part = fs::path(dir) / shard_part_name(shard);
    if (!fs::remove(part, ec) && ec)
      fail(ExitCode::runtime, "{}: cannot remove: {}", part.string(), ec.message());
  }
  return prepared;
}

std::string step_chunk_name(size_t step) {
  return fmt::format("step_{:06d}.chunk", step);
}

PreparedStore prepare_store_directory(const std::string& dir, StoreOpenMode mode,
                                      const std::string& tool) {
  PreparedStore prepared;
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    prepared.created = fs::create_directories(dir, ec);
    if (ec) fail(ExitCode::runtime, "{}: cannot create the store directory: {}", dir, ec.message());
  } else if (!fs::is_directory(dir, ec)) {
    fail(ExitCode::usage, "{}: exists and is not a directory", dir);
  }
  // Everything below looks at the directory under the lock, so that what it decides still
  // holds when the run writes.
  prepared.lock = lock_store(dir, kWholeStoreRole, tool);
  refuse_foreign_files(dir);
  // Under the whole-store lock no other writer is at work: any temporary but this process's
  // own is what a killed or failed run left. A lock taker's private file is another matter:
  // a process that is about to be refused may be writing it right now.
  const size_t leftovers = remove_temporaries(dir, [](const TemporaryName& t) {
    return is_lock_file_name(t.final_name) ? t.writer_is_dead() : !t.is_own();
  });
  if (leftovers > 0)
    spdlog::info("{}: removed {} temporary files that earlier runs left", dir, leftovers);
  bool any_store_file = false;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!is_lock_file_name(entry.path().filename().string())) any_store_file = true;
  }
  if (!any_store_file) return prepared;  // empty, or only leftovers
  if (mode == StoreOpenMode::fresh) {
    fail(ExitCode::usage,
         "{}: a store exists there; pass --force to overwrite it or --resume to "
         "finish it",
         dir);
  }
  if (mode == StoreOpenMode::force) {
    // The manifest goes first: from here on the directory is an unfinished store.
    if (fs::exists(fs::path(dir) / kManifestName, ec) &&
        !fs::remove(fs::path(dir) / kManifestName, ec)) {
      fail(ExitCode::runtime, "{}/{}: cannot remove: {}", dir, kManifestName, ec.message());
    }
    for (const auto& entry : fs::directory_iterator(dir)) {
      const std::string name = entry.path().filename().string();
      if (is_lock_file_name(name) || parse_temporary_name(name)) continue;
      if (!fs::remove(entry.path(), ec))
        fail(ExitCode::runtime, "{}: cannot remove: {}", entry.path().string(), ec.message());
    }
  }
  return prepared;
}

ManifestChunk StoreWriter::write_base(const StepProduct& base) const {
  const ChunkBuilder builder = encode_base_chunk(base, fingerprint_, codec_);
  const ChunkWriteResult result = builder.write((fs::path(dir_) / kBaseChunkName).string());
  return {kBaseChunkName, result.file_size, result.file_checksum};
}

ManifestChunk StoreWriter::write_step(const StepProduct& step, const StepProduct& base) const {
  const ChunkBuilder builder = encode_step_chunk(step, base, fingerprint_, codec_);
  const std::string name = step_chunk_name(static_cast<size_t>(step.step));
  const ChunkWriteResult result = builder.write((fs::path(dir_) / name).string());
  return {name, result.file_size, result.file_checksum};
}

std::optional<ManifestChunk> StoreWriter::verified_step_chunk(size_t step) const {
  return verified_chunk(dir_, step_chunk_name(step), ChunkKind::step, static_cast<int64_t>(step),
                        fingerprint_);
}

std::optional<ManifestChunk> StoreWriter::verified_base_chunk() const {
  return verified_chunk(dir_, kBaseChunkName, ChunkKind::base, -1, fingerprint_);
}

std::optional<Manifest> StoreWriter::existing_manifest() const {
  std::error_code ec;
  if (!fs::exists(fs::path(dir_) / kManifestName, ec)) return std::nullopt;
  try {
    return read_manifest(dir_);
  } catch (const Error&) {
    return std::nullopt;
  }
}

void StoreWriter::finish(const Manifest& manifest) const {
  auto check = [&](const ManifestChunk& chunk) {
    const fs::path path = fs::path(dir_) / chunk.file;
    std::error_code ec;
    const uint64_t size = fs::file_size(path, ec);
    if (ec)
      fail(ExitCode::runtime, "{}: gone before the manifest was written ({}); no manifest written",
           path.string(), ec.message());
    if (size != chunk.bytes)
      fail(ExitCode::runtime,
           "{}: {} bytes where {} were written (changed by another process?); no manifest "
           "written",
           path.string(), size, chunk.bytes);
  };
  check(manifest.base);
  for (const ManifestStep& step : manifest.steps) check(step.chunk);
  write_manifest(dir_, manifest);
}

}  // namespace hv
