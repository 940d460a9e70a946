#include "core/parallel.h"

#include <memory>

#include <tbb/global_control.h>
#include <tbb/info.h>

namespace hv {

namespace {
std::unique_ptr<tbb::global_control> g_control;
int g_threads = 0;
}  // namespace

void set_thread_count(int threads) {
  g_control.reset();
  if (threads > 0) {
    g_control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      static_cast<size_t>(threads));
  }
  g_threads = threads;
}

int thread_count() {
  if (g_threads > 0) return g_threads;
  return tbb::info::default_concurrency();
}

}  // namespace hv
