// Chunk files and their section payloads (lib/store/chunk_io.cpp, store_sections.cpp,
// store_delta.cpp, store_validate.cpp, host_step.cpp): every input is read twice, as a chunk
// file as it is (header and table validation) and as a packed chunk (chunk_packing.h: sizes
// and checksums made right, so that the payload decoders see the fuzzer's bytes). A base
// chunk is decoded and its blocks checked; a step chunk is decoded against the base of
// tests/fixtures/store_fixture.h, as StoreReader::read_step does, and every variable assembled into
// a HostStep and validated. The outcome is a sound step or an Error(corrupt_store).
#include <unistd.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "chunk_packing.h"
#include "fixtures/store_fixture.h"
#include "fuzz_common.h"
#include "store/chunk_io.h"
#include "store/store_sections.h"
#include "store/store_validate.h"

using namespace hv;

namespace {

constexpr size_t kVariables = 2;  // the fixture's
std::unique_ptr<StepProduct> g_base;
std::string g_path;

void decode(const std::vector<uint8_t>& file) {
  fuzz::write_file(g_path, file.data(), file.size());
  fuzz::expect_clean("chunk", [&] {
    const ChunkFile chunk = ChunkFile::open(g_path, 0);
    for (const SectionEntry& entry : chunk.sections()) (void)chunk.read(entry);
    if (chunk.header().chunk_kind == static_cast<uint32_t>(ChunkKind::base)) {
      const StepProduct base = decode_base(chunk);
      for (const StepBlock& block : base.blocks) (void)check_block(block, g_path);
      return;
    }
    const StepSummary summary = decode_summary(chunk, kVariables);
    StepProduct product;
    product.step = summary.step;
    product.domain = summary.domain;
    product.blocks = decode_blocks(chunk, *g_base, summary);
    uint64_t vertex_count = 0;
    for (const StepBlock& b : product.blocks) vertex_count += b.positions.size();
    product.variables.resize(kVariables);
    for (size_t v = 0; v < kVariables; ++v) {
      product.variables[v] = decode_variable(chunk, static_cast<uint32_t>(v), vertex_count,
                                             summary.variables[v].has_gradients);
    }
    decode_kd(chunk, true, product.kd_stage1, product.kd_stage2);
    for (size_t v = 0; v < kVariables; ++v) {
      const bool gradients = summary.variables[v].has_gradients;
      const HostStep host = assemble_host_step(product, v, "field", gradients, true);
      require_sound_step(host.view(), g_path);
    }
  });
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::init_harness("chunk");
  g_path = fuzz::scratch_dir() + "/step.chunk";
  // The base as a reader has it: the fixture's step 0 through its own chunk.
  const std::string base_path = fuzz::scratch_dir() + "/base.chunk";
  encode_base_chunk(test::fixture_step(0), 1, Codec::none).write(base_path);
  g_base = std::make_unique<StepProduct>(decode_base(ChunkFile::open(base_path)));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  decode(std::vector<uint8_t>(data, data + size));
  const std::vector<uint8_t> unpacked = fuzz::unpack_chunk(data, size);
  if (!unpacked.empty()) decode(unpacked);
  return 0;
}
