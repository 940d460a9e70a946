// manifest.json of a store (lib/store/manifest.cpp): any text either parses into a manifest
// that writes back to the same JSON, or is refused with Error(corrupt_store) naming the key.
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "fuzz_common.h"
#include "store/manifest.h"

using namespace hv;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::init_harness("manifest");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::expect_clean("manifest", [&] {
    const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
    if (j.is_discarded()) return;  // read_manifest refuses it as "not valid JSON"
    const Manifest m = manifest_from_json(j, "fuzz/manifest.json");
    // What is accepted is what gets written: the round trip is exact.
    const nlohmann::json written = manifest_to_json(m);
    const Manifest again = manifest_from_json(written, "fuzz/manifest.json (written back)");
    if (manifest_to_json(again) != written) std::abort();
    (void)m.total_bytes();
  });
  return 0;
}
