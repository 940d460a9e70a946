// StoreWriter: lays a store out on disk (DESIGN.md decision 6). Each chunk is written to a
// temporary name and renamed into place; the manifest is written last, so a directory without
// manifest.json is an unfinished store that no reader accepts. prepare_store_directory()
// takes the store's writer lock and decides what happens to an existing directory (refuse,
// --force, --resume). docs/reliability.md has what this promises.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "core/launcher.h"
#include "core/writer_lock.h"
#include "store/chunk_format.h"
#include "store/manifest.h"
#include "store/store_types.h"

namespace hv {

enum class StoreOpenMode { fresh, force, resume };

struct PreparedStore {
  WriterLock lock;       // the whole-store lock (store/store_lock.h), held while this lives
  bool created = false;  // the directory was made by this call
};

// Makes the directory when there is none and takes the whole-store lock (Error(usage) naming
// the other writer when one is at work). A directory holding files that are not part of a
// store is refused (Error(usage)). Then temporaries that earlier writers left are removed
// (under the lock no other writer can be at work), and:
//   fresh: the directory must hold no store (else Error(usage));
//   force: the store's files are removed, the manifest first;
//   resume: nothing else is touched (the run keeps what verifies and replaces the rest).
PreparedStore prepare_store_directory(const std::string& dir, StoreOpenMode mode,
                                      const std::string& tool = "hv-preprocess");

// The same for one shard of a store written by several processes (store/store_shards.h): the
// shard's own lock (role "shard-I-of-N", shared with the other shards, not with a whole-store
// writer), temporaries of dead writers of this host removed (live shards' stay), and:
//   fresh: refused when the store has a manifest, or a file of this shard is there (its steps'
//          chunks, `steps` [first, end) of the store, base.chunk when `with_base`, its part);
//   force: this shard's part is removed, and the manifest when it is not of this run's settings
//          (`fingerprint`); the shard's chunks are then rewritten in place, each atomically,
//          so a finished store of these settings stays a store throughout;
//   resume: nothing else is touched.
PreparedStore prepare_shard_directory(const std::string& dir, StoreOpenMode mode,
                                      const Shard& shard, IndexBlock steps, bool with_base,
                                      uint64_t fingerprint,
                                      const std::string& tool = "hv-preprocess");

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
  // The same for base.chunk.
  std::optional<ManifestChunk> verified_base_chunk() const;
  // The store's manifest when there is one that parses; nullopt otherwise.
  std::optional<Manifest> existing_manifest() const;

  // Writes the manifest last, atomically, after checking that every chunk it lists is in
  // place with the size it lists (Error(runtime) naming the file otherwise; nothing written).
  void finish(const Manifest& manifest) const;
  const std::string& directory() const { return dir_; }

 private:
  std::string dir_;
  uint64_t fingerprint_;
  Codec codec_;
};

}  // namespace hv
