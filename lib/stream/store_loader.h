// The cache's loader over the store: each step read with only what the scene needs (DESIGN.md
// decision 10), and the reader's timings passed on to the per-frame stats.
#pragma once

#include "store/store_reader.h"
#include "stream/step_cache.h"

namespace hv {

// `reader` is a handle onto shared state; the loader keeps its own copy.
StepLoader make_store_loader(const StoreReader& reader, StepNeeds needs);

}  // namespace hv
