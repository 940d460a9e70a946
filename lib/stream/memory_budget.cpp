#include "stream/memory_budget.h"

#include <fstream>
#include <sstream>
#include <string>

namespace hv {

uint64_t available_host_memory() {
  std::ifstream meminfo("/proc/meminfo");
  std::string line;
  while (std::getline(meminfo, line)) {
    std::istringstream fields(line);
    std::string key;
    uint64_t kib = 0;
    if (fields >> key >> kib && key == "MemAvailable:") return kib * 1024;
  }
  return 0;
}

uint64_t default_host_cache_bytes(uint64_t available_bytes) {
  return available_bytes / 2;
}

uint64_t default_device_cache_bytes(uint64_t device_free_bytes) {
  return device_free_bytes / 10 * 7;
}

}  // namespace hv
