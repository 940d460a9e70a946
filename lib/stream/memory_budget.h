// How much memory the cache levels may take when no capacity is given.
#pragma once

#include <cstdint>

namespace hv {

// MemAvailable of /proc/meminfo (bytes), or 0 when it cannot be read.
uint64_t available_host_memory();

// The host cache capacity when --host-cache is not given: half of the available memory, so that
// the reader's working buffers, the renderer and the rest of the machine keep room.
uint64_t default_host_cache_bytes(uint64_t available_bytes);

// The GPU cache capacity when --gpu-cache is not given: 70% of the device's free memory (the
// renderer's images and tables and the CUDA context need the rest).
uint64_t default_device_cache_bytes(uint64_t device_free_bytes);

}  // namespace hv
