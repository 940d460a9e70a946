// The chunk file format of the store (DESIGN.md decision 6; docs/store-format.md).
// A chunk is a fixed 64-byte header, a section table of 64-byte entries, then the sections,
// each starting on a 4 KiB boundary so that it can be read straight into pinned memory.
// All integers are little-endian (the only byte order hv runs on; checked below).
// Every field below is commented with its offset and size; tests/test_store_format.cpp
// freezes them, and the static_asserts keep the structs in step with the comments.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace hv {

inline constexpr char kChunkMagic[8] = {'H', 'V', 'C', 'H', 'U', 'N', 'K', '\0'};
inline constexpr uint32_t kChunkVersion = 1;
inline constexpr uint64_t kSectionAlignment = 4096;
inline constexpr uint32_t kNoVariable = 0xFFFFFFFFu;
inline constexpr uint32_t kMaxSections = 4096;        // a reader refuses larger tables
inline constexpr uint64_t kMaxZstdExpansion = 32768;  // raw_size <= this x stored size

enum class ChunkKind : uint32_t { base = 0, step = 1 };

// What a section holds. The numbers are part of the format: never renumber, only append.
enum class SectionKind : uint32_t {
  summary = 1,         // step: time, per-block counts and modes, domain, value ranges
  base_positions = 2,  // base: step-0 float positions of every block (reference of transforms)
  base_topology = 3,   // base: step-0 tets, neighbours, boundary of every block
  positions = 4,       // step: per block same-as-base | rigid transform | explicit positions
  topology = 5,        // step: per block delta vs base (removed/added tets, changed
                       //       neighbours, removed/added boundary) or the full topology
  values = 6,          // step, per variable: vertex values of all blocks concatenated
  gradients = 7,       // step, per variable: vertex gradients (Vec3f) of all blocks
  amr_patches = 8,     // step, per variable: the AmrPatchView table of the variable's samples
  amr_values = 9,      // step, per variable: the patch samples
  kd_stage1 = 10,      // step: domain box and the stage-1 nodes
  kd_stage2 = 11,      // step: grafted leaves, grafted roots, stage-2 nodes
};
const char* section_kind_name(SectionKind kind);
bool is_known_section_kind(uint32_t kind);

enum class Codec : uint32_t { none = 0, zstd = 1 };

// Chunk header, 64 bytes at file offset 0.
struct ChunkHeader {
  char magic[8];             //  0  8  "HVCHUNK\0"
  uint32_t version;          //  8  4  kChunkVersion
  uint32_t chunk_kind;       // 12  4  ChunkKind
  int64_t step;              // 16  8  store step index; -1 for the base chunk
  uint32_t section_count;    // 24  4  entries in the section table
  uint32_t table_offset;     // 28  4  byte offset of the section table (64)
  uint64_t file_size;        // 32  8  total bytes of the file
  uint64_t fingerprint;      // 40  8  xxhash64 of the run's settings (resume keeps only
                             //        chunks made with the same settings)
  uint64_t table_checksum;   // 48  8  xxhash64 of the section table bytes
  uint64_t header_checksum;  // 56  8  xxhash64 of header bytes 0..55
};
static_assert(sizeof(ChunkHeader) == 64);
static_assert(offsetof(ChunkHeader, version) == 8);
static_assert(offsetof(ChunkHeader, chunk_kind) == 12);
static_assert(offsetof(ChunkHeader, step) == 16);
static_assert(offsetof(ChunkHeader, section_count) == 24);
static_assert(offsetof(ChunkHeader, table_offset) == 28);
static_assert(offsetof(ChunkHeader, file_size) == 32);
static_assert(offsetof(ChunkHeader, fingerprint) == 40);
static_assert(offsetof(ChunkHeader, table_checksum) == 48);
static_assert(offsetof(ChunkHeader, header_checksum) == 56);

// Section table entry, 64 bytes each, starting at ChunkHeader::table_offset.
struct SectionEntry {
  uint32_t kind;          //  0  4  SectionKind
  uint32_t variable;      //  4  4  index into the manifest's variables; kNoVariable if none
  uint32_t codec;         //  8  4  Codec of the stored bytes
  uint32_t reserved0;     // 12  4  0
  uint64_t offset;        // 16  8  byte offset of the stored bytes, a multiple of 4096
  uint64_t size;          // 24  8  stored bytes on disk
  uint64_t raw_size;      // 32  8  bytes after decoding (== size when codec is none)
  uint64_t checksum;      // 40  8  xxhash64 of the stored bytes
  uint64_t raw_checksum;  // 48  8  xxhash64 of the decoded bytes
  uint64_t reserved1;     // 56  8  0
};
static_assert(sizeof(SectionEntry) == 64);
static_assert(offsetof(SectionEntry, variable) == 4);
static_assert(offsetof(SectionEntry, codec) == 8);
static_assert(offsetof(SectionEntry, offset) == 16);
static_assert(offsetof(SectionEntry, size) == 24);
static_assert(offsetof(SectionEntry, raw_size) == 32);
static_assert(offsetof(SectionEntry, checksum) == 40);
static_assert(offsetof(SectionEntry, raw_checksum) == 48);
static_assert(offsetof(SectionEntry, reserved1) == 56);

static_assert(std::is_trivially_copyable_v<ChunkHeader>);
static_assert(std::is_trivially_copyable_v<SectionEntry>);

inline constexpr uint64_t align_up(uint64_t value, uint64_t alignment) {
  return (value + alignment - 1) / alignment * alignment;
}

}  // namespace hv
