#include "render/cuda/cuda_amr_storage.cuh"

#include <algorithm>
#include <chrono>
#include <numeric>

#include "core/cuda_check.h"

namespace hv {

namespace {

cudaTextureObject_t make_texture(cudaArray_t array) {
  cudaResourceDesc res{};
  res.resType = cudaResourceTypeArray;
  res.res.array.array = array;
  cudaTextureDesc tex{};
  tex.addressMode[0] = tex.addressMode[1] = tex.addressMode[2] = cudaAddressModeClamp;
  tex.filterMode = cudaFilterModeLinear;
  tex.readMode = cudaReadModeElementType;
  tex.normalizedCoords = 0;
  cudaTextureObject_t object = 0;
  HV_CUDA_CHECK(cudaCreateTextureObject(&object, &res, &tex, nullptr));
  return object;
}

cudaArray_t make_array(const float* host, int nx, int ny, int nz, cudaStream_t stream) {
  const cudaChannelFormatDesc desc = cudaCreateChannelDesc<float>();
  cudaArray_t array = nullptr;
  HV_CUDA_CHECK(cudaMalloc3DArray(&array, &desc, make_cudaExtent(nx, ny, nz)));
  cudaMemcpy3DParms copy{};
  copy.srcPtr = make_cudaPitchedPtr(const_cast<float*>(host), size_t(nx) * sizeof(float), nx, ny);
  copy.dstArray = array;
  copy.extent = make_cudaExtent(nx, ny, nz);
  copy.kind = cudaMemcpyHostToDevice;
  HV_CUDA_CHECK(cudaMemcpy3DAsync(&copy, stream));
  return array;
}

}  // namespace

void AmrTextureStorage::release() {
  for (cudaTextureObject_t t : textures_) cudaDestroyTextureObject(t);
  for (cudaArray_t a : arrays_) cudaFreeArray(a);
  textures_.clear();
  arrays_.clear();
  patch_textures_.clear();
  atlas_corners_.clear();
  atlas_texture_ = 0;
  bytes_ = 0;
  pack_ms_ = 0;
}

void AmrTextureStorage::build(const StepView& host, bool packed, cudaStream_t stream) {
  release();
  const Span<const AmrPatchView> table = host.patches;
  if (table.empty()) return;
  if (!packed) {
    for (const AmrPatchView& patch : table) {
      const float* samples = host.amr_values.data() + patch.sample_offset;
      cudaArray_t array = make_array(samples, patch.dims[0], patch.dims[1], patch.dims[2], stream);
      arrays_.push_back(array);
      textures_.push_back(make_texture(array));
      patch_textures_.push_back(static_cast<uint64_t>(textures_.back()));
      bytes_ += uint64_t(patch.dims[0]) * patch.dims[1] * patch.dims[2] * sizeof(float);
    }
    return;
  }

  // Shelf packing: bricks (patch + gutter) in rows along x, rows stacked in y, slabs in z;
  // tallest and deepest first so that rows and slabs waste little.
  const auto start = std::chrono::steady_clock::now();
  int max_x = 0;
  for (const AmrPatchView& p : table) max_x = std::max(max_x, p.dims[0] + 2);
  const int width = std::max(max_x, 1024);
  int height = 1024;
  for (const AmrPatchView& p : table) height = std::max(height, p.dims[1] + 2);
  std::vector<size_t> order(table.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (table[a].dims[2] != table[b].dims[2]) return table[a].dims[2] > table[b].dims[2];
    return table[a].dims[1] > table[b].dims[1];
  });
  struct Place {
    int x, y, z;
  };
  std::vector<Place> place(table.size());
  int x = 0, y = 0, z = 0, row_h = 0, slab_d = 0, used_h = 0;
  for (size_t i : order) {
    const int bx = table[i].dims[0] + 2, by = table[i].dims[1] + 2, bz = table[i].dims[2] + 2;
    if (x + bx > width) {
      x = 0;
      y += row_h;
      row_h = 0;
    }
    if (y + by > height) {
      x = 0;
      y = 0;
      z += slab_d;
      slab_d = 0;
      row_h = 0;
    }
    place[i] = {x, y, z};
    x += bx;
    row_h = std::max(row_h, by);
    slab_d = std::max(slab_d, bz);
    used_h = std::max(used_h, y + by);
  }
  const int depth = z + slab_d;
  cudaDeviceProp prop{};
  int device = 0;
  HV_CUDA_CHECK(cudaGetDevice(&device));
  HV_CUDA_CHECK(cudaGetDeviceProperties(&prop, device));
  if (width > prop.maxTexture3D[0] || used_h > prop.maxTexture3D[1] ||
      depth > prop.maxTexture3D[2] || width >= (1 << 21) || used_h >= (1 << 21) ||
      depth >= (1 << 21)) {
    fail(ExitCode::runtime,
         "packed AMR atlas of {}x{}x{} texels exceeds the GPU's 3D texture limit {}x{}x{}", width,
         used_h, depth, prop.maxTexture3D[0], prop.maxTexture3D[1], prop.maxTexture3D[2]);
  }
  std::vector<float> atlas(size_t(width) * used_h * depth, 0.0f);
  atlas_corners_.resize(table.size());
  for (size_t i = 0; i < table.size(); ++i) {
    const AmrPatchView& patch = table[i];
    const float* samples = host.amr_values.data() + patch.sample_offset;
    const int nx = patch.dims[0], ny = patch.dims[1], nz = patch.dims[2];
    // Brick texel (a, b, c) in [0, n + 1] holds sample clamp(a - 1, 0, n - 1): the gutter
    // replicates the border.
    for (int c = 0; c < nz + 2; ++c) {
      const int k = std::clamp(c - 1, 0, nz - 1);
      for (int b = 0; b < ny + 2; ++b) {
        const int j = std::clamp(b - 1, 0, ny - 1);
        float* row =
            atlas.data() + (size_t(place[i].z + c) * used_h + place[i].y + b) * width + place[i].x;
        const float* src = samples + (size_t(k) * ny + j) * nx;
        row[0] = src[0];
        std::copy(src, src + nx, row + 1);
        row[nx + 1] = src[nx - 1];
      }
    }
    atlas_corners_[i] = {static_cast<float>(place[i].x + 1), static_cast<float>(place[i].y + 1),
                         static_cast<float>(place[i].z + 1)};
  }
  pack_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  cudaArray_t array = make_array(atlas.data(), width, used_h, depth, stream);
  HV_CUDA_CHECK(cudaStreamSynchronize(stream));  // the host atlas goes out of scope
  arrays_.push_back(array);
  textures_.push_back(make_texture(array));
  atlas_texture_ = static_cast<uint64_t>(textures_.back());
  bytes_ = uint64_t(atlas.size()) * sizeof(float);
}

}  // namespace hv
