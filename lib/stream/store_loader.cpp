#include "stream/store_loader.h"

#include <utility>

namespace hv {

StepLoader make_store_loader(const StoreReader& reader, StepNeeds needs) {
  return [reader, needs = std::move(needs)](int64_t step, LoadTimes& times, bool page_locked) {
    ReadStats stats;
    HostStep host = reader.read_step(static_cast<size_t>(step), needs, &stats, page_locked);
    times.bytes_read = stats.bytes_read;
    times.read_s = stats.read_s;
    times.decompress_s = stats.decompress_s;
    times.reconstruct_s = stats.reconstruct_s;
    return host;
  };
}

}  // namespace hv
