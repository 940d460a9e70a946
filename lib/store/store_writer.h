// StoreWriter: lays a store out on disk (DESIGN.md decision 6). Each chunk is written to a
// temporary name and renamed into place; the manifest is written last, so a directory without
// manifest.json is an unfinished store that no reader accepts. prepare_store_directory()
// decides what happens to an existing directory (refuse, --force, --resume).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "store/chunk_format.h"
#include "store/manifest.h"
#include "store/store_types.h"

namespace hv {

enum class StoreOpenMode { fresh, force, resume };

// fresh: the directory must not exist or be empty (else Error(usage)); force: an existing
// store's files are removed (the manifest first) — a non-empty directory that is no store is
// refused; resume: the manifest and temporary files go, finished chunks stay for reuse.
// Returns whether the directory was created.
bool prepare_store_directory(const std::string& dir, StoreOpenMode mode);

std::string step_chunk_name(size_t step);  // "step_000042.chunk"

class StoreWriter {
 public:
  StoreWriter(std::string dir, uint64_t fingerprint, Codec codec)
      : dir_(std::move(dir)), fingerprint_(fingerprint), codec_(codec) {}

  ManifestChunk write_base(const StepProduct& base) const;
  ManifestChunk write_step(const StepProduct& step, const StepProduct& base) const;

  // A finished chunk of this run that verifies (header, table, every section checksum, the
  // settings fingerprint and the step index); nullopt otherwise.
  std::optional<ManifestChunk> verified_step_chunk(size_t step) const;

  void finish(const Manifest& manifest) const;  // writes the manifest last
  const std::string& directory() const { return dir_; }

 private:
  std::string dir_;
  uint64_t fingerprint_;
  Codec codec_;
};

}  // namespace hv
