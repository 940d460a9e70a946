// The one frame driver of both backends (pbrt-v4's ParallelFor over a host-chosen backend is the
// model): it picks the method and the AMR storage once per frame and runs the kernels/ pixel
// passes (kernels/pixel_passes.h) through a launcher, which runs a pass over every pixel on the
// CPU pool or as a CUDA grid and sums the per-ray counters. The multi-pass peel loop, with its
// bound, lives here once for both.
//
// A launcher provides:
//   PixelOutput output();          the frame's image buffers (camera width x height)
//   MultiPassRay* rays();          per-pixel peel state, for the per-pass launch
//   void each(const F& f);         f(px, py, i) for every pixel
//   void each_counted(const F& f); f(px, py, i, PixelStats&), the stats summed into the frame's
//   uint64_t count(const F& f);    how many pixels f(px, py, i) returns true for
//   void add_bound_hits(uint64_t); void add_pass();
//   static constexpr bool kTextures;  whether the texture storages exist there
#pragma once

#include <cstdint>

#include "core/error.h"
#include "kernels/pixel_passes.h"
#include "kernels/render_params.h"
#include "render/render_options.h"

namespace hv {

template <AmrStorage S, typename Launch>
void run_method(Launch& launch, const RenderParams& params, Method method, MultiPassLaunch mode) {
  const PixelOutput out = launch.output();
  switch (method) {
    case Method::single_pass:
      launch.each_counted(WholePixel<Method::single_pass, S>{params, out});
      return;
    case Method::reference:
      launch.each_counted(WholePixel<Method::reference, S>{params, out});
      return;
    case Method::multi_pass:
      break;
  }
  if (mode == MultiPassLaunch::one_kernel) {
    launch.each_counted(WholePixel<Method::multi_pass, S>{params, out});
    return;
  }
  MultiPassRay* rays = launch.rays();
  launch.each(PeelBegin<S>{params, rays});
  // One pass per layer until no ray peels one. As in multi_pass_pixel, a ray that has peeled
  // max_walk_steps layers stops there and counts as a walk-bound hit.
  for (int32_t pass = 0;;) {
    const uint64_t peeled = launch.count(Peel<S>{params, rays});
    launch.add_pass();
    if (peeled == 0) break;
    if (++pass >= params.max_walk_steps) {
      launch.add_bound_hits(peeled);
      break;
    }
  }
  launch.each_counted(PeelEnd<S>{params, rays, out});
}

template <typename Launch>
void run_frame(Launch& launch, const RenderParams& params, Method method, AmrStorage storage,
               MultiPassLaunch mode) {
  switch (storage) {
    case AmrStorage::linear:
      run_method<AmrStorage::linear>(launch, params, method, mode);
      return;
    case AmrStorage::texture:
    case AmrStorage::packed:
      if constexpr (Launch::kTextures) {
        if (storage == AmrStorage::texture)
          run_method<AmrStorage::texture>(launch, params, method, mode);
        else
          run_method<AmrStorage::packed>(launch, params, method, mode);
        return;
      }
      break;
  }
  fail(ExitCode::usage, "AMR storage {} is not available on this backend",
       amr_storage_name(storage));
}

}  // namespace hv
