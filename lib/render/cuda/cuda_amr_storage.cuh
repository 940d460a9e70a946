// The two texture storages of the AMR samples on the GPU (paper section 7): one CUDA texture
// object per patch, or every patch packed into one 3D texture atlas with a one-texel gutter of
// replicated border samples so hardware filtering never bleeds between patches. Both leave the
// step's patch table as it is and give, per patch, its texture object or its atlas corner
// (kernels/render_params.h AmrTextures, which the backend uploads).
#pragma once

#include <cuda_runtime.h>

#include <cstdint>
#include <vector>

#include "kernels/render_params.h"
#include "kernels/step_view.h"

namespace hv {

class AmrTextureStorage {
 public:
  AmrTextureStorage() = default;
  ~AmrTextureStorage() { release(); }
  AmrTextureStorage(const AmrTextureStorage&) = delete;
  AmrTextureStorage& operator=(const AmrTextureStorage&) = delete;

  // Builds the storage from the host step's patches and samples. `packed`: the atlas;
  // otherwise one texture per patch.
  void build(const StepView& host, bool packed, cudaStream_t stream);
  void release();

  // Per patch, index-parallel to the step's patches (host memory).
  const std::vector<uint64_t>& patch_textures() const { return patch_textures_; }
  const std::vector<AtlasCorner>& atlas_corners() const { return atlas_corners_; }
  uint64_t atlas_texture() const { return atlas_texture_; }
  uint64_t bytes() const { return bytes_; }
  double pack_ms() const { return pack_ms_; }

 private:
  std::vector<cudaArray_t> arrays_;
  std::vector<cudaTextureObject_t> textures_;
  std::vector<uint64_t> patch_textures_;
  std::vector<AtlasCorner> atlas_corners_;
  uint64_t atlas_texture_ = 0;
  uint64_t bytes_ = 0;
  double pack_ms_ = 0;
};

}  // namespace hv
