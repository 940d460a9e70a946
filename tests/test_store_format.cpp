// The chunk format on disk: header and section-table offsets frozen (docs/store-format.md),
// 4 KiB alignment, zstd round trip, and a payload reader that refuses to run past its bytes.
#include <cstddef>
#include <cstring>
#include <fstream>
#include <iterator>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "store/chunk_format.h"
#include "store/chunk_io.h"
#include "store/store_sections.h"
#include "store_fixture.h"

using namespace hv;

namespace {

std::vector<uint8_t> file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

template <typename T>
T at(const std::vector<uint8_t>& bytes, size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));
  return value;
}

}  // namespace

TEST_CASE("chunk header and section table offsets are frozen", "[store][format]") {
  // The struct layout (also static_asserted in chunk_format.h).
  CHECK(sizeof(ChunkHeader) == 64);
  CHECK(offsetof(ChunkHeader, magic) == 0);
  CHECK(offsetof(ChunkHeader, version) == 8);
  CHECK(offsetof(ChunkHeader, chunk_kind) == 12);
  CHECK(offsetof(ChunkHeader, step) == 16);
  CHECK(offsetof(ChunkHeader, section_count) == 24);
  CHECK(offsetof(ChunkHeader, table_offset) == 28);
  CHECK(offsetof(ChunkHeader, file_size) == 32);
  CHECK(offsetof(ChunkHeader, fingerprint) == 40);
  CHECK(offsetof(ChunkHeader, table_checksum) == 48);
  CHECK(offsetof(ChunkHeader, header_checksum) == 56);
  CHECK(sizeof(SectionEntry) == 64);
  CHECK(offsetof(SectionEntry, kind) == 0);
  CHECK(offsetof(SectionEntry, variable) == 4);
  CHECK(offsetof(SectionEntry, codec) == 8);
  CHECK(offsetof(SectionEntry, offset) == 16);
  CHECK(offsetof(SectionEntry, size) == 24);
  CHECK(offsetof(SectionEntry, raw_size) == 32);
  CHECK(offsetof(SectionEntry, checksum) == 40);
  CHECK(offsetof(SectionEntry, raw_checksum) == 48);
  // Section kind numbers are part of the format.
  CHECK(uint32_t(SectionKind::summary) == 1);
  CHECK(uint32_t(SectionKind::positions) == 4);
  CHECK(uint32_t(SectionKind::values) == 6);
  CHECK(uint32_t(SectionKind::kd_stage2) == 11);
  CHECK(sizeof(KdNode) == 12);
  CHECK(sizeof(AmrPatchView) == 72);

  // The bytes of a written chunk, read at the documented offsets.
  hv::test::TempDir dir("chunk_format");
  ChunkBuilder builder(ChunkKind::step, 7, 0xfeedull);
  std::vector<uint8_t> first(5000, 1), second(10, 2);
  builder.add(SectionKind::values, 3, first, Codec::none);
  builder.add(SectionKind::kd_stage1, kNoVariable, second, Codec::none);
  const ChunkWriteResult written = builder.write(dir.str("c.chunk"));
  const std::vector<uint8_t> bytes = file_bytes(dir.str("c.chunk"));
  REQUIRE(bytes.size() == written.file_size);
  CHECK(written.file_checksum == xxhash64(bytes.data(), bytes.size()));
  CHECK(std::memcmp(bytes.data(), "HVCHUNK\0", 8) == 0);
  CHECK(at<uint32_t>(bytes, 8) == kChunkVersion);
  CHECK(at<uint32_t>(bytes, 12) == 1);  // step chunk
  CHECK(at<int64_t>(bytes, 16) == 7);
  CHECK(at<uint32_t>(bytes, 24) == 2);
  CHECK(at<uint32_t>(bytes, 28) == 64);
  CHECK(at<uint64_t>(bytes, 32) == bytes.size());
  CHECK(at<uint64_t>(bytes, 40) == 0xfeedull);
  CHECK(at<uint64_t>(bytes, 48) == xxhash64(bytes.data() + 64, 128));
  CHECK(at<uint64_t>(bytes, 56) == xxhash64(bytes.data(), 56));
  // Entry 0 at 64, entry 1 at 128.
  CHECK(at<uint32_t>(bytes, 64 + 0) == uint32_t(SectionKind::values));
  CHECK(at<uint32_t>(bytes, 64 + 4) == 3);
  CHECK(at<uint64_t>(bytes, 64 + 16) == 4096);
  CHECK(at<uint64_t>(bytes, 64 + 24) == 5000);
  CHECK(at<uint64_t>(bytes, 64 + 40) == xxhash64(first.data(), first.size()));
  CHECK(at<uint32_t>(bytes, 128 + 4) == kNoVariable);
  CHECK(at<uint64_t>(bytes, 128 + 16) == 12288);  // next 4 KiB boundary after 4096 + 5000
  CHECK(bytes.size() == 12288 + 10);
  CHECK(bytes[12288] == 2);
  CHECK(bytes[9096] == 0);  // padding
}

TEST_CASE("sections round-trip with and without zstd", "[store][format]") {
  hv::test::TempDir dir("chunk_roundtrip");
  ChunkBuilder builder(ChunkKind::base, -1, 1);
  std::vector<uint8_t> compressible(100000, 7), random(3000);
  for (size_t i = 0; i < random.size(); ++i) random[i] = uint8_t((i * 2654435761u) >> 13);
  builder.add(SectionKind::base_positions, kNoVariable, compressible, Codec::zstd);
  builder.add(SectionKind::base_topology, kNoVariable, random, Codec::zstd);
  builder.add(SectionKind::values, 0, {}, Codec::zstd);
  builder.write(dir.str("b.chunk"));
  const ChunkFile chunk = ChunkFile::open(dir.str("b.chunk"));
  CHECK(chunk.header().step == -1);
  const SectionEntry& a = chunk.require(SectionKind::base_positions);
  CHECK(a.codec == uint32_t(Codec::zstd));
  CHECK(a.size < a.raw_size);
  CHECK(a.offset % kSectionAlignment == 0);
  CHECK(chunk.read(a) == compressible);
  SectionTiming timing;
  CHECK(chunk.read(chunk.require(SectionKind::base_topology), &timing) == random);
  CHECK(timing.bytes_read > 0);
  CHECK(chunk.read(chunk.require(SectionKind::values, 0)).empty());
  CHECK(chunk.find(SectionKind::values, 1) == nullptr);
  try {
    chunk.require(SectionKind::gradients, 2);
    FAIL("a missing section was not reported");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::corrupt_store);
    CHECK(std::string(e.what()).find("b.chunk: missing section gradients[2]") != std::string::npos);
  }
}

TEST_CASE("a zstd section claiming more than zstd can expand to is refused at open",
          "[store][format]") {
  // The table's raw size sizes read()'s buffer: past 32768 x the stored bytes (zstd's largest
  // expansion) it is damage, refused before anything is allocated, even with the checksums
  // of the table and header made to match (the audit of allocations sized by input).
  hv::test::TempDir dir("chunk_raw_size");
  ChunkBuilder builder(ChunkKind::base, -1, 1);
  builder.add(SectionKind::base_positions, kNoVariable, std::vector<uint8_t>(100000, 7),
              Codec::zstd);
  const std::string path = dir.str("b.chunk");
  builder.write(path);
  std::vector<uint8_t> bytes = file_bytes(path);
  ChunkHeader header = at<ChunkHeader>(bytes, 0);
  SectionEntry entry = at<SectionEntry>(bytes, header.table_offset);
  entry.raw_size = entry.size * kMaxZstdExpansion + 1;
  std::memcpy(bytes.data() + header.table_offset, &entry, sizeof entry);
  header.table_checksum = xxhash64(&entry, sizeof entry);
  header.header_checksum = xxhash64(&header, offsetof(ChunkHeader, header_checksum));
  std::memcpy(bytes.data(), &header, sizeof header);
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  try {
    (void)ChunkFile::open(path);
    FAIL("the raw size was accepted");
  } catch (const Error& e) {
    INFO(e.what());
    CHECK(e.code() == ExitCode::corrupt_store);
    CHECK(std::string(e.what()).find("more than zstd can expand to") != std::string::npos);
  }
}

TEST_CASE("a block count larger than its payload can hold is refused before it sizes a list",
          "[store][format]") {
  // A summary of 2^20 blocks in a few bytes: each block's record takes more than 8 bytes, so
  // the count is refused as such, not after a million empty blocks were made.
  hv::test::TempDir dir("chunk_block_count");
  ByteWriter w;
  w.put<int64_t>(0);  // step
  w.put<int64_t>(0);  // source index
  w.put<double>(0);   // time
  w.put<uint32_t>(1u << 20);
  ChunkBuilder builder(ChunkKind::step, 0, 1);
  builder.add(SectionKind::summary, kNoVariable, w.bytes(), Codec::none);
  builder.write(dir.str("s.chunk"));
  try {
    (void)decode_summary(ChunkFile::open(dir.str("s.chunk")), 0, nullptr);
    FAIL("the block count was accepted");
  } catch (const Error& e) {
    INFO(e.what());
    CHECK(e.code() == ExitCode::corrupt_store);
    CHECK(std::string(e.what()).find("1048576 blocks (expected at most") != std::string::npos);
  }
}

TEST_CASE("a payload reader stops at its end", "[store][format]") {
  ByteWriter w;
  w.put<uint32_t>(5);
  w.put_array(std::vector<float>{1, 2, 3});
  ByteReader r(w.bytes(), "x.chunk: section values[0]");
  CHECK(r.get<uint32_t>() == 5);
  CHECK(r.get_array<float>() == std::vector<float>{1, 2, 3});
  r.expect_end();
  CHECK_THROWS_AS(r.get<uint8_t>(), Error);

  // A count larger than the bytes left is refused before anything is allocated.
  ByteWriter lying;
  lying.put<uint64_t>(uint64_t(1) << 60);
  ByteReader r2(lying.bytes(), "x.chunk: section values[0]");
  try {
    r2.get_array<Vec3f>();
    FAIL("an oversized count was accepted");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::corrupt_store);
    CHECK(std::string(e.what()).find("x.chunk: section values[0]") == 0);
  }
}
