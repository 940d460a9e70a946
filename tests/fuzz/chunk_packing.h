// A chunk file without its 4 KiB padding, for fuzzing (fuzz_chunk.cpp): the 64-byte header,
// the section table, then each section's stored bytes back to back in table order. Unpacking
// lays the sections out at aligned offsets and recomputes every size and checksum a writer
// would, so that the fuzzer's changes to the payloads reach the decoders instead of stopping
// at a checksum; the offsets and checksums in the packed table are ignored. The seed maker
// (fuzz_seeds.cpp) packs real chunks with pack_chunk.
#pragma once

#include <xxhash.h>
#include <zstd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "store/chunk_format.h"

namespace hv::fuzz {

inline uint64_t align_4k(uint64_t offset) {
  return (offset + kSectionAlignment - 1) / kSectionAlignment * kSectionAlignment;
}

// The packed form of a well-formed chunk file.
inline std::vector<uint8_t> pack_chunk(const std::vector<uint8_t>& file) {
  ChunkHeader header;
  std::memcpy(&header, file.data(), sizeof header);
  std::vector<uint8_t> packed(
      file.begin(), file.begin() + sizeof header + header.section_count * sizeof(SectionEntry));
  for (uint32_t i = 0; i < header.section_count; ++i) {
    SectionEntry entry;
    std::memcpy(&entry, file.data() + sizeof header + i * sizeof entry, sizeof entry);
    packed.insert(packed.end(), file.begin() + static_cast<std::ptrdiff_t>(entry.offset),
                  file.begin() + static_cast<std::ptrdiff_t>(entry.offset + entry.size));
  }
  return packed;
}

// A chunk file from any bytes read as a packed chunk; empty when there is no header.
inline std::vector<uint8_t> unpack_chunk(const uint8_t* data, size_t size) {
  if (size < sizeof(ChunkHeader)) return {};
  ChunkHeader header;
  std::memcpy(&header, data, sizeof header);
  const size_t table_bytes = size - sizeof header;
  const uint32_t count = static_cast<uint32_t>(
      std::min<uint64_t>({header.section_count, table_bytes / sizeof(SectionEntry), 64}));
  std::vector<SectionEntry> table(count);
  if (count > 0) std::memcpy(table.data(), data + sizeof header, count * sizeof(SectionEntry));
  const uint8_t* payload = data + sizeof header + count * sizeof(SectionEntry);
  size_t left = size - sizeof header - count * sizeof(SectionEntry);
  uint64_t offset = align_4k(sizeof header + count * sizeof(SectionEntry));
  std::vector<std::vector<uint8_t>> stored(count);
  for (uint32_t i = 0; i < count; ++i) {
    SectionEntry& e = table[i];
    const size_t bytes = static_cast<size_t>(std::min<uint64_t>(e.size, left));
    stored[i].assign(payload, payload + bytes);
    payload += bytes;
    left -= bytes;
    e.offset = offset;
    e.size = bytes;
    e.checksum = XXH64(stored[i].data(), bytes, 0);
    if (e.codec == static_cast<uint32_t>(Codec::zstd)) {
      // The decoded checksum, where the frame declares a sane size.
      const unsigned long long raw = ZSTD_getFrameContentSize(stored[i].data(), bytes);
      if (raw != ZSTD_CONTENTSIZE_ERROR && raw != ZSTD_CONTENTSIZE_UNKNOWN && raw <= (8u << 20)) {
        std::vector<uint8_t> decoded(raw);
        const size_t n = ZSTD_decompress(decoded.data(), decoded.size(), stored[i].data(), bytes);
        if (!ZSTD_isError(n) && n == raw) {
          e.raw_size = raw;
          e.raw_checksum = XXH64(decoded.data(), decoded.size(), 0);
        }
      }
    } else {
      e.raw_size = bytes;
      e.raw_checksum = e.checksum;
    }
    offset = align_4k(offset + bytes);
  }
  uint64_t file_size = align_4k(sizeof header + count * sizeof(SectionEntry));
  if (count > 0) file_size = table[count - 1].offset + table[count - 1].size;
  header.section_count = count;
  header.table_offset = sizeof header;
  header.file_size = file_size;
  header.table_checksum = XXH64(table.data(), count * sizeof(SectionEntry), 0);
  header.header_checksum = XXH64(&header, offsetof(ChunkHeader, header_checksum), 0);
  std::vector<uint8_t> file(file_size, 0);
  std::memcpy(file.data(), &header, sizeof header);
  if (count > 0)
    std::memcpy(file.data() + sizeof header, table.data(), count * sizeof(SectionEntry));
  for (uint32_t i = 0; i < count; ++i)
    if (!stored[i].empty())
      std::memcpy(file.data() + table[i].offset, stored[i].data(), stored[i].size());
  return file;
}

}  // namespace hv::fuzz
