#include "store/chunk_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "core/atomic_file.h"

namespace hv {

static_assert(std::endian::native == std::endian::little, "the chunk format is little-endian");

namespace {

constexpr int kZstdLevel = 3;

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Reads exactly `size` bytes at `offset`: 0, kEndOfFile when the file ends first, or the errno
// of a failed read (EIO from a failing disk is not damage to the store, and is named as such).
constexpr int kEndOfFile = -1;
int read_at(int fd, void* data, uint64_t size, uint64_t offset) {
  auto* p = static_cast<uint8_t*>(data);
  while (size > 0) {
    const ssize_t n = ::pread(fd, p, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    if (n == 0) return kEndOfFile;
    p += n;
    size -= static_cast<uint64_t>(n);
    offset += static_cast<uint64_t>(n);
  }
  return 0;
}

// Fails for a read_at result that is not 0: Error(runtime) naming the errno for an I/O error,
// Error(corrupt_store) for a file that ends early.
void require_read(int result, const std::string& where, const char* what) {
  if (result == 0) return;
  if (result == kEndOfFile)
    fail(ExitCode::corrupt_store, "{}: {}: the file ends early", where, what);
  fail(ExitCode::runtime, "{}: {}: read failed: {}", where, what, std::strerror(result));
}

}  // namespace

const char* section_kind_name(SectionKind kind) {
  switch (kind) {
    case SectionKind::summary:
      return "summary";
    case SectionKind::base_positions:
      return "base_positions";
    case SectionKind::base_topology:
      return "base_topology";
    case SectionKind::positions:
      return "positions";
    case SectionKind::topology:
      return "topology";
    case SectionKind::values:
      return "values";
    case SectionKind::gradients:
      return "gradients";
    case SectionKind::amr_patches:
      return "amr_patches";
    case SectionKind::amr_values:
      return "amr_values";
    case SectionKind::kd_stage1:
      return "kd_stage1";
    case SectionKind::kd_stage2:
      return "kd_stage2";
  }
  return "unknown";
}

bool is_known_section_kind(uint32_t kind) {
  return kind >= static_cast<uint32_t>(SectionKind::summary) &&
         kind <= static_cast<uint32_t>(SectionKind::kd_stage2);
}

uint64_t xxhash64(const void* data, uint64_t size, uint64_t seed) {
  return XXH64(data, size, seed);
}

uint64_t file_xxhash64(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(ExitCode::runtime, "{}: cannot open: {}", path, std::strerror(errno));
  std::unique_ptr<XXH64_state_t, decltype(&XXH64_freeState)> state(XXH64_createState(),
                                                                   XXH64_freeState);
  XXH64_reset(state.get(), 0);
  std::vector<uint8_t> buffer(1 << 20);
  for (;;) {
    const ssize_t n = ::read(fd, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      ::close(fd);
      fail(ExitCode::runtime, "{}: read failed: {}", path, std::strerror(errno));
    }
    if (n == 0) break;
    XXH64_update(state.get(), buffer.data(), static_cast<size_t>(n));
  }
  ::close(fd);
  return XXH64_digest(state.get());
}

// ---- writing ---------------------------------------------------------------------------------

void ChunkBuilder::add(SectionKind kind, uint32_t variable, std::vector<uint8_t> raw, Codec codec) {
  Pending pending{};
  pending.entry.kind = static_cast<uint32_t>(kind);
  pending.entry.variable = variable;
  pending.entry.raw_size = raw.size();
  pending.entry.raw_checksum = xxhash64(raw.data(), raw.size());
  pending.entry.codec = static_cast<uint32_t>(Codec::none);
  if (codec == Codec::zstd && !raw.empty()) {
    std::vector<uint8_t> packed(ZSTD_compressBound(raw.size()));
    const size_t n =
        ZSTD_compress(packed.data(), packed.size(), raw.data(), raw.size(), kZstdLevel);
    HV_CHECK_MSG(!ZSTD_isError(n), "zstd: {}", ZSTD_getErrorName(n));
    if (n < raw.size()) {
      packed.resize(n);
      pending.stored = std::move(packed);
      pending.entry.codec = static_cast<uint32_t>(Codec::zstd);
    }
  }
  if (pending.entry.codec == static_cast<uint32_t>(Codec::none)) pending.stored = std::move(raw);
  pending.entry.size = pending.stored.size();
  pending.entry.checksum = xxhash64(pending.stored.data(), pending.stored.size());
  sections_.push_back(std::move(pending));
}

template <typename Emit>
ChunkWriteResult ChunkBuilder::emit_file(Emit&& sink) const {
  HV_CHECK(sections_.size() <= kMaxSections);
  std::vector<SectionEntry> table;
  uint64_t offset =
      align_up(sizeof(ChunkHeader) + sections_.size() * sizeof(SectionEntry), kSectionAlignment);
  for (const Pending& pending : sections_) {
    SectionEntry entry = pending.entry;
    entry.offset = offset;
    table.push_back(entry);
    offset = align_up(offset + entry.size, kSectionAlignment);
  }
  // The file ends right after the last section's bytes (no trailing padding).
  uint64_t file_size =
      align_up(sizeof(ChunkHeader) + table.size() * sizeof(SectionEntry), kSectionAlignment);
  if (!table.empty()) file_size = table.back().offset + table.back().size;

  ChunkHeader header{};
  std::memcpy(header.magic, kChunkMagic, sizeof header.magic);
  header.version = kChunkVersion;
  header.chunk_kind = static_cast<uint32_t>(kind_);
  header.step = step_;
  header.section_count = static_cast<uint32_t>(table.size());
  header.table_offset = sizeof(ChunkHeader);
  header.file_size = file_size;
  header.fingerprint = fingerprint_;
  header.table_checksum = xxhash64(table.data(), table.size() * sizeof(SectionEntry));
  header.header_checksum = xxhash64(&header, offsetof(ChunkHeader, header_checksum));

  std::unique_ptr<XXH64_state_t, decltype(&XXH64_freeState)> state(XXH64_createState(),
                                                                   XXH64_freeState);
  XXH64_reset(state.get(), 0);
  uint64_t written = 0;
  auto emit = [&](const void* data, uint64_t size) {
    sink(data, size);
    XXH64_update(state.get(), data, size);
    written += size;
  };
  emit(&header, sizeof header);
  emit(table.data(), table.size() * sizeof(SectionEntry));
  static const std::vector<uint8_t> zeros(kSectionAlignment, 0);
  for (size_t i = 0; i < table.size(); ++i) {
    emit(zeros.data(), table[i].offset - written);
    emit(sections_[i].stored.data(), sections_[i].stored.size());
  }
  if (written < file_size) emit(zeros.data(), file_size - written);
  return {file_size, XXH64_digest(state.get())};
}

ChunkWriteResult ChunkBuilder::write(const std::string& path) const {
  AtomicFile file(path);
  const ChunkWriteResult result =
      emit_file([&](const void* data, uint64_t size) { file.write(data, size); });
  file.commit();
  return result;
}

ChunkWriteResult ChunkBuilder::file_checksum() const {
  return emit_file([](const void*, uint64_t) {});
}

// ---- reading ---------------------------------------------------------------------------------

ChunkFile::ChunkFile(ChunkFile&& other) noexcept
    : path_(std::move(other.path_)),
      fd_(other.fd_),
      header_(other.header_),
      sections_(std::move(other.sections_)) {
  other.fd_ = -1;
}

ChunkFile& ChunkFile::operator=(ChunkFile&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    fd_ = other.fd_;
    header_ = other.header_;
    sections_ = std::move(other.sections_);
    other.fd_ = -1;
  }
  return *this;
}

ChunkFile::~ChunkFile() {
  if (fd_ >= 0) ::close(fd_);
}

ChunkFile ChunkFile::open(const std::string& path, uint64_t expected_size) {
  ChunkFile chunk;
  chunk.path_ = path;
  chunk.fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (chunk.fd_ < 0) {
    fail(ExitCode::corrupt_store, "{}: cannot open chunk: {}", path, std::strerror(errno));
  }
  struct stat info {};
  if (::fstat(chunk.fd_, &info) != 0) {
    fail(ExitCode::corrupt_store, "{}: cannot stat chunk: {}", path, std::strerror(errno));
  }
  const auto actual_size = static_cast<uint64_t>(info.st_size);
  auto corrupt = [&](const std::string& what) {
    fail(ExitCode::corrupt_store, "{}: header: {}", path, what);
  };
  if (actual_size < sizeof(ChunkHeader)) {
    corrupt(fmt::format("file of {} bytes is shorter than the 64-byte header", actual_size));
  }
  ChunkHeader& h = chunk.header_;
  require_read(read_at(chunk.fd_, &h, sizeof h, 0), path, "header");
  if (std::memcmp(h.magic, kChunkMagic, sizeof h.magic) != 0) corrupt("bad magic (not a chunk)");
  if (xxhash64(&h, offsetof(ChunkHeader, header_checksum)) != h.header_checksum) {
    corrupt("header checksum mismatch");
  }
  if (h.version != kChunkVersion) {
    corrupt(fmt::format("format version {} (this build reads {})", h.version, kChunkVersion));
  }
  if (h.chunk_kind > static_cast<uint32_t>(ChunkKind::step)) {
    corrupt(fmt::format("unknown chunk kind {}", h.chunk_kind));
  }
  if (h.file_size != actual_size) {
    corrupt(fmt::format("header says {} bytes, file has {} (truncated or extended)", h.file_size,
                        actual_size));
  }
  if (expected_size != 0 && actual_size != expected_size) {
    corrupt(fmt::format("manifest says {} bytes, file has {}", expected_size, actual_size));
  }
  if (h.table_offset != sizeof(ChunkHeader)) {
    corrupt(fmt::format("section table at {} (expected 64)", h.table_offset));
  }
  if (h.section_count > kMaxSections) {
    corrupt(fmt::format("{} sections (at most {})", h.section_count, kMaxSections));
  }
  const uint64_t table_end = h.table_offset + uint64_t(h.section_count) * sizeof(SectionEntry);
  if (table_end > actual_size) corrupt("section table runs past the end of the file");
  chunk.sections_.resize(h.section_count);
  if (h.section_count > 0) {
    require_read(read_at(chunk.fd_, chunk.sections_.data(), h.section_count * sizeof(SectionEntry),
                         h.table_offset),
                 path, "section table");
  }
  if (xxhash64(chunk.sections_.data(), h.section_count * sizeof(SectionEntry)) !=
      h.table_checksum) {
    fail(ExitCode::corrupt_store, "{}: section table: checksum mismatch", path);
  }
  uint64_t previous_end = table_end;
  for (uint32_t i = 0; i < h.section_count; ++i) {
    const SectionEntry& e = chunk.sections_[i];
    auto bad = [&](const std::string& what) {
      fail(ExitCode::corrupt_store, "{}: section table entry {}: {}", path, i, what);
    };
    if (!is_known_section_kind(e.kind)) bad(fmt::format("unknown section kind {}", e.kind));
    if (e.codec > static_cast<uint32_t>(Codec::zstd)) bad(fmt::format("unknown codec {}", e.codec));
    if (e.offset % kSectionAlignment != 0)
      bad(fmt::format("offset {} not 4 KiB aligned", e.offset));
    if (e.offset < previous_end) bad("section overlaps the table or the previous section");
    if (e.size > actual_size || e.offset > actual_size - e.size) {
      bad(fmt::format("bytes {}..{} run past the end of the file ({} bytes)", e.offset,
                      e.offset + e.size, actual_size));
    }
    if (e.codec == static_cast<uint32_t>(Codec::none) && e.raw_size != e.size) {
      bad("uncompressed section whose raw size differs from its size");
    }
    // zstd expands at most 32768:1 (a 3-byte RLE block header and one byte per 128 KiB
    // block): a larger raw size is damage, refused before read() allocates it.
    if (e.codec == static_cast<uint32_t>(Codec::zstd) && e.raw_size > e.size * kMaxZstdExpansion)
      bad(fmt::format("raw size {} from {} stored bytes is more than zstd can expand to",
                      e.raw_size, e.size));
    for (uint32_t j = 0; j < i; ++j) {
      if (chunk.sections_[j].kind == e.kind && chunk.sections_[j].variable == e.variable) {
        bad("duplicate section");
      }
    }
    previous_end = e.offset + e.size;
  }
  return chunk;
}

const SectionEntry* ChunkFile::find(SectionKind kind, uint32_t variable) const {
  for (const SectionEntry& e : sections_) {
    if (e.kind == static_cast<uint32_t>(kind) && e.variable == variable) return &e;
  }
  return nullptr;
}

const SectionEntry& ChunkFile::require(SectionKind kind, uint32_t variable) const {
  const SectionEntry* e = find(kind, variable);
  if (e == nullptr) {
    if (variable == kNoVariable) {
      fail(ExitCode::corrupt_store, "{}: missing section {}", path_, section_kind_name(kind));
    }
    fail(ExitCode::corrupt_store, "{}: missing section {}[{}]", path_, section_kind_name(kind),
         variable);
  }
  return *e;
}

std::string ChunkFile::describe(const SectionEntry& entry) const {
  const char* name = section_kind_name(static_cast<SectionKind>(entry.kind));
  if (entry.variable == kNoVariable) return fmt::format("{}: section {}", path_, name);
  return fmt::format("{}: section {}[{}]", path_, name, entry.variable);
}

std::vector<uint8_t> ChunkFile::read(const SectionEntry& entry, SectionTiming* timing) const {
  // Sizes were bounded by the file size at open, raw_size by the stored size (zstd's largest
  // expansion), and it must equal what the zstd frame declares before it is allocated.
  const auto read_start = std::chrono::steady_clock::now();
  std::vector<uint8_t> stored(entry.size);
  if (entry.size > 0)
    require_read(read_at(fd_, stored.data(), entry.size, entry.offset), describe(entry),
                 "stored bytes");
  if (xxhash64(stored.data(), stored.size()) != entry.checksum) {
    fail(ExitCode::corrupt_store, "{}: checksum mismatch", describe(entry));
  }
  if (timing != nullptr) {
    timing->bytes_read += entry.size;
    timing->read_s += seconds_since(read_start);
  }
  if (entry.codec == static_cast<uint32_t>(Codec::none)) return stored;

  const auto decode_start = std::chrono::steady_clock::now();
  const unsigned long long frame = ZSTD_getFrameContentSize(stored.data(), stored.size());
  if (frame == ZSTD_CONTENTSIZE_ERROR || frame == ZSTD_CONTENTSIZE_UNKNOWN ||
      frame != entry.raw_size) {
    fail(ExitCode::corrupt_store, "{}: zstd frame does not declare the raw size {}",
         describe(entry), entry.raw_size);
  }
  std::vector<uint8_t> raw(entry.raw_size);
  const size_t n = ZSTD_decompress(raw.data(), raw.size(), stored.data(), stored.size());
  if (ZSTD_isError(n) || n != entry.raw_size) {
    fail(ExitCode::corrupt_store, "{}: zstd decompression failed: {}", describe(entry),
         ZSTD_isError(n) ? ZSTD_getErrorName(n) : "wrong size");
  }
  if (xxhash64(raw.data(), raw.size()) != entry.raw_checksum) {
    fail(ExitCode::corrupt_store, "{}: decoded checksum mismatch", describe(entry));
  }
  if (timing != nullptr) timing->decompress_s += seconds_since(decode_start);
  return raw;
}

}  // namespace hv
