// The two texture storages of the AMR samples on the GPU (paper section 7): one CUDA texture
// object per patch, or every patch packed into one 3D texture atlas with a one-texel gutter of
// replicated border samples so hardware filtering never bleeds between patches. Both hand back
// the device patch table to use (the texture object or the atlas corner in
// AmrPatchView::offset, see kernels/step_view.h).
#pragma once

#include <cuda_runtime.h>

#include <cstdint>
#include <vector>

#include "kernels/step_view.h"

namespace hv {

class AmrTextureStorage {
 public:
  AmrTextureStorage() = default;
  ~AmrTextureStorage() { release(); }
  AmrTextureStorage(const AmrTextureStorage&) = delete;
  AmrTextureStorage& operator=(const AmrTextureStorage&) = delete;

  // Builds the storage from the host step's patches and samples. `packed`: the atlas;
  // otherwise one texture per patch. Returns the patch table for the device copy.
  std::vector<AmrPatchView> build(const StepView& host, bool packed, cudaStream_t stream);
  void release();

  uint64_t atlas_texture() const { return atlas_texture_; }
  uint64_t bytes() const { return bytes_; }
  double pack_ms() const { return pack_ms_; }

 private:
  std::vector<cudaArray_t> arrays_;
  std::vector<cudaTextureObject_t> textures_;
  uint64_t atlas_texture_ = 0;
  uint64_t bytes_ = 0;
  double pack_ms_ = 0;
};

}  // namespace hv
