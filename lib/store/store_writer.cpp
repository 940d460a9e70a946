#include "store/store_writer.h"

#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "store/chunk_io.h"
#include "store/store_sections.h"

namespace hv {

namespace fs = std::filesystem;

namespace {

// A store holds its manifest, chunks, and temporaries of either (core/atomic_file.h).
bool is_store_name(const std::string& name) {
  const std::string suffix = ".chunk";
  return name == kManifestName ||
         (name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0);
}

bool is_store_file(const fs::path& path) {
  const std::string name = path.filename().string();
  if (const auto temporary = parse_temporary_name(name))
    return is_store_name(temporary->final_name);
  return is_store_name(name);
}

}  // namespace

std::string step_chunk_name(size_t step) {
  return fmt::format("step_{:06d}.chunk", step);
}

bool prepare_store_directory(const std::string& dir, StoreOpenMode mode) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    fs::create_directories(dir, ec);
    if (ec) fail(ExitCode::runtime, "{}: cannot create the store directory: {}", dir, ec.message());
    return true;
  }
  if (!fs::is_directory(dir, ec)) {
    fail(ExitCode::usage, "{}: exists and is not a directory", dir);
  }
  bool store_like = false, foreign = false;
  for (const auto& entry : fs::directory_iterator(dir)) {
    (is_store_file(entry.path()) ? store_like : foreign) = true;
  }
  if (!store_like && !foreign) return false;  // an empty directory
  if (foreign) {
    fail(ExitCode::usage,
         "{}: exists and holds files that are not part of a store; refusing to "
         "touch it",
         dir);
  }
  if (mode == StoreOpenMode::fresh) {
    fail(ExitCode::usage,
         "{}: a store exists there; pass --force to overwrite it or --resume to "
         "finish it",
         dir);
  }
  // The manifest goes first: from here on the directory is an unfinished store.
  fs::remove(fs::path(dir) / kManifestName, ec);
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    const bool temporary = parse_temporary_name(name).has_value();
    if (mode == StoreOpenMode::force || temporary) fs::remove(entry.path(), ec);
  }
  return false;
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
  const std::string name = step_chunk_name(step);
  const std::string path = (fs::path(dir_) / name).string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  try {
    const ChunkFile chunk = ChunkFile::open(path);
    const ChunkHeader& h = chunk.header();
    if (h.chunk_kind != static_cast<uint32_t>(ChunkKind::step) ||
        h.step != static_cast<int64_t>(step) || h.fingerprint != fingerprint_) {
      return std::nullopt;
    }
    for (const SectionEntry& entry : chunk.sections()) chunk.read(entry);
    return ManifestChunk{name, h.file_size, file_xxhash64(path)};
  } catch (const Error&) {
    return std::nullopt;
  }
}

void StoreWriter::finish(const Manifest& manifest) const {
  write_manifest(dir_, manifest);
}

}  // namespace hv
