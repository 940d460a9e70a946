// Frame and image files (DESIGN.md "Interfaces"), written through OpenImageIO:
//  - EXR: linear, premultiplied, half RGBA plus a float Z channel, with the source step and
//    time (`hv:step`, `hv:time`) and the camera (`worldToCamera`, a 4x4 matrix) as metadata;
//  - PNG: sRGB-encoded, straight (unassociated) alpha, 8 bits per channel.
// Both carry text metadata where given (EXR string attributes, PNG tEXt chunks): hv-render puts
// the digest of what made the frame there (render/frame_digest.h).
// Every file is written to a temporary name in its own directory and renamed into place, so a
// reader never sees half a frame and a failed write leaves nothing behind. Errors throw
// hv::Error(runtime) naming the path.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "image/srgb.h"
#include "kernels/camera.h"

namespace hv {

// Text metadata: key (e.g. "hv:digest") to value. Written as EXR string attributes and PNG
// tEXt chunks; read back from either.
using ImageText = std::map<std::string, std::string>;

// A 4x4 matrix in OpenEXR's convention (Imath::M44f): row-major, row vectors, p' = p * M, so
// the translation is the last row.
using Matrix44 = std::array<float, 16>;

struct ExrMetadata {
  int64_t step = -1;  // hv:step, the store's step index this frame shows; -1: none
  double time = 0.0;  // hv:time, the solver time of that step
  // worldToCamera in OpenEXR's standard-attribute convention: a left-handed camera space with
  // its origin at the eye, +x right, +y up and +z the viewing direction.
  Matrix44 world_to_camera{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  bool has_camera = false;
  ImageText text;  // string attributes
};

// The worldToCamera matrix of a camera view (only its position and axes matter).
Matrix44 world_to_camera_matrix(const CameraView& camera);

// rgba_premultiplied: width*height*4 linear floats, row 0 at the top, colour premultiplied
// by alpha. depth: width*height floats (camera-ray distance; +inf where nothing was hit), or
// empty for no Z channel.
void write_exr(const std::string& path, int width, int height,
               std::span<const float> rgba_premultiplied, std::span<const float> depth,
               const ExrMetadata& metadata);

// Converts premultiplied linear RGBA to straight-alpha sRGB 8-bit and writes a PNG.
void write_png(const std::string& path, int width, int height,
               std::span<const float> rgba_premultiplied_linear, const ImageText& text = {});

// Writes a ready 8-bit image (already sRGB, straight alpha): width*height*channels bytes with
// channels 1 (grey), 3 (RGB) or 4 (RGBA).
void write_png_rgba8(const std::string& path, int width, int height,
                     std::span<const uint8_t> pixels, int channels = 4, const ImageText& text = {});

// Premultiplied linear RGBA -> straight-alpha sRGB 8-bit RGBA (what write_png stores).
std::vector<uint8_t> to_srgb8_straight(std::span<const float> rgba_premultiplied_linear);

// An image read back as floats in the file's own encoding (PNG: 0..1 sRGB values; EXR:
// linear as stored), for tests, golden comparisons and tools.
struct LoadedImage {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<std::string> channel_names;
  std::vector<int> channel_bits;  // stored bits per channel: 8, 16 (half), 32 (float)
  bool associated_alpha = false;  // the file declares premultiplied colour
  std::string color_space;        // OpenImageIO's oiio:ColorSpace ("sRGB", "Linear", ...)
  ExrMetadata metadata;           // hv:step, hv:time, worldToCamera, text where the file has them
  std::vector<float> pixels;      // width*height*channels, row 0 at the top

  float at(int x, int y, int c) const {
    return pixels[(static_cast<size_t>(y) * width + x) * channels + c];
  }
};
LoadedImage read_image(const std::string& path);

// The text metadata of an image file, from its header alone (no pixels are read): what a rerun
// checks for each existing frame. Throws hv::Error(runtime) naming the file when unreadable.
ImageText read_image_text(const std::string& path);

}  // namespace hv
