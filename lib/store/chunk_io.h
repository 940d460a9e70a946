// Writing and reading chunk files (format in store/chunk_format.h), and the bounds-checked byte
// encoding of section payloads. The reader trusts nothing: every size, offset and checksum is
// checked before use, and damage is Error(corrupt_store) naming the file and the section.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "core/error.h"
#include "store/chunk_format.h"

namespace hv {

uint64_t xxhash64(const void* data, uint64_t size, uint64_t seed = 0);
uint64_t file_xxhash64(const std::string& path);  // throws Error(runtime) when unreadable

// Appends little-endian PODs and counted arrays to a growing payload.
class ByteWriter {
 public:
  template <typename T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const uint8_t*>(&value);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  // A u64 count followed by the elements.
  template <typename T>
  void put_array(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    put<uint64_t>(values.size());
    const auto* p = reinterpret_cast<const uint8_t*>(values.data());
    bytes_.insert(bytes_.end(), p, p + values.size() * sizeof(T));
  }
  void put_string(const std::string& text) {
    put<uint64_t>(text.size());
    bytes_.insert(bytes_.end(), text.begin(), text.end());
  }
  std::vector<uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

// Reads what ByteWriter wrote; any read past the end or count larger than the rest of the
// payload is Error(corrupt_store) naming `where` (file and section).
class ByteReader {
 public:
  ByteReader(const std::vector<uint8_t>& bytes, std::string where)
      : data_(bytes.data()), size_(bytes.size()), where_(std::move(where)) {}

  template <typename T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T), "a value");
    T value;
    std::memcpy(&value, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  template <typename T>
  std::vector<T> get_array() {
    static_assert(std::is_trivially_copyable_v<T>);
    const uint64_t count = get<uint64_t>();
    if (count > (size_ - pos_) / sizeof(T)) {
      fail(ExitCode::corrupt_store,
           "{}: array of {} elements of {} bytes exceeds the {} bytes left", where_, count,
           sizeof(T), size_ - pos_);
    }
    std::vector<T> values(count);
    if (count > 0) std::memcpy(values.data(), data_ + pos_, count * sizeof(T));
    pos_ += count * sizeof(T);
    return values;
  }
  std::string get_string() {
    const uint64_t count = get<uint64_t>();
    need(count, "a string");
    std::string text(reinterpret_cast<const char*>(data_ + pos_), count);
    pos_ += count;
    return text;
  }
  void expect_end() const {
    if (pos_ != size_) {
      fail(ExitCode::corrupt_store, "{}: {} unexpected bytes after the payload", where_,
           size_ - pos_);
    }
  }
  const std::string& where() const { return where_; }
  bool at_end() const { return pos_ == size_; }
  uint64_t left() const { return size_ - pos_; }

 private:
  void need(uint64_t bytes, const char* what) const {
    if (bytes > size_ - pos_) {
      fail(ExitCode::corrupt_store, "{}: payload ends while reading {} ({} bytes needed, {} left)",
           where_, what, bytes, size_ - pos_);
    }
  }
  const uint8_t* data_;
  uint64_t size_;
  uint64_t pos_ = 0;
  std::string where_;
};

struct ChunkWriteResult {
  uint64_t file_size = 0;
  uint64_t file_checksum = 0;  // xxhash64 of the whole file
};

// Collects sections, then writes the chunk to `path` atomically (core/atomic_file.h).
class ChunkBuilder {
 public:
  ChunkBuilder(ChunkKind kind, int64_t step, uint64_t fingerprint)
      : kind_(kind), step_(step), fingerprint_(fingerprint) {}
  // Compresses with zstd when asked and when that makes the section smaller.
  void add(SectionKind kind, uint32_t variable, std::vector<uint8_t> raw, Codec codec);
  ChunkWriteResult write(const std::string& path) const;
  // The size and xxhash64 of the file write() would write, without writing it.
  ChunkWriteResult file_checksum() const;

  struct Pending {
    SectionEntry entry;
    std::vector<uint8_t> stored;
  };
  const std::vector<Pending>& sections() const { return sections_; }

 private:
  // Hands the file's bytes, in order, to `emit(data, size)`; returns the file's size and hash.
  template <typename Emit>
  ChunkWriteResult emit_file(Emit&& emit) const;

  ChunkKind kind_;
  int64_t step_;
  uint64_t fingerprint_;
  std::vector<Pending> sections_;
};

struct SectionTiming {
  uint64_t bytes_read = 0;
  double read_s = 0.0;
  double decompress_s = 0.0;
};

// An opened chunk: header and section table validated at open.
class ChunkFile {
 public:
  // `expected_size` (from the manifest) is checked when non-zero.
  static ChunkFile open(const std::string& path, uint64_t expected_size = 0);
  ChunkFile(ChunkFile&& other) noexcept;
  ChunkFile& operator=(ChunkFile&& other) noexcept;
  ChunkFile(const ChunkFile&) = delete;
  ChunkFile& operator=(const ChunkFile&) = delete;
  ~ChunkFile();

  const ChunkHeader& header() const { return header_; }
  const std::vector<SectionEntry>& sections() const { return sections_; }
  const std::string& path() const { return path_; }
  const SectionEntry* find(SectionKind kind, uint32_t variable = kNoVariable) const;
  // find() that fails with Error(corrupt_store) naming the file when the section is missing.
  const SectionEntry& require(SectionKind kind, uint32_t variable = kNoVariable) const;
  // The decoded payload, checksums verified. Thread-safe (pread).
  std::vector<uint8_t> read(const SectionEntry& entry, SectionTiming* timing = nullptr) const;
  // "run.hvs/step_000003.chunk: section values[1]", for messages.
  std::string describe(const SectionEntry& entry) const;

 private:
  ChunkFile() = default;
  std::string path_;
  int fd_ = -1;
  ChunkHeader header_{};
  std::vector<SectionEntry> sections_;
};

}  // namespace hv
