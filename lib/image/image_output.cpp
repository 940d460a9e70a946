#include "image/image_output.h"

#include <cmath>
#include <filesystem>
#include <memory>
#include <system_error>

#include <OpenImageIO/imageio.h>

#include "core/atomic_file.h"
#include "core/error.h"

namespace hv {
namespace {

namespace fs = std::filesystem;

void check_size(const std::string& path, int width, int height, size_t values, int channels,
                const char* what) {
  if (width <= 0 || height <= 0)
    fail(ExitCode::runtime, "{}: image size {}x{} is not positive", path, width, height);
  const size_t expected = static_cast<size_t>(width) * static_cast<size_t>(height) * channels;
  if (values != expected)
    fail(ExitCode::runtime, "{}: {} holds {} values, a {}x{} image needs {}", path, what, values,
         width, height, expected);
}

// Opens `format` ("openexr", "png") on the temporary file, writes the float or byte pixels,
// closes and renames. OpenImageIO converts the uniform buffer type to each channel's format.
void write_with_oiio(const std::string& path, const char* format, const OIIO::ImageSpec& spec,
                     OIIO::TypeDesc buffer_type, const void* pixels) {
  AtomicFile temp(path);
  auto out = OIIO::ImageOutput::create(format);
  if (!out)
    fail(ExitCode::runtime, "{}: OpenImageIO has no {} writer: {}", path, format, OIIO::geterror());
  if (!out->open(temp.temp_path(), spec))
    fail(ExitCode::runtime, "{}: cannot open for writing: {}", path, out->geterror());
  if (!out->write_image(buffer_type, pixels)) {
    const std::string message = out->geterror();
    out->close();
    fail(ExitCode::runtime, "{}: writing failed: {}", path, message);
  }
  if (!out->close()) fail(ExitCode::runtime, "{}: closing failed: {}", path, out->geterror());
  temp.commit();
}

void add_text(OIIO::ImageSpec& spec, const ImageText& text) {
  for (const auto& [key, value] : text) spec.attribute(key, value);
}

// The string attributes of a spec whose names start with "hv:" (our own; a file's other
// attributes are the writer's business).
ImageText text_of(const OIIO::ImageSpec& spec) {
  ImageText text;
  for (const OIIO::ParamValue& p : spec.extra_attribs) {
    const std::string name = p.name().string();
    if (name.rfind("hv:", 0) == 0 && p.type() == OIIO::TypeDesc::STRING)
      text[name] = std::string(p.get_string());
  }
  return text;
}

uint8_t quantize(float v) {
  const float c = clamp_to(v, 0.0f, 1.0f);
  return static_cast<uint8_t>(std::lround(c * 255.0f));
}

}  // namespace

Matrix44 world_to_camera_matrix(const CameraView& camera) {
  // Camera axes in world space: +x right, +y up, +z forward (left-handed, OpenEXR's rule).
  const Vec3f x = normalize(camera.right);
  const Vec3f y = normalize(-camera.down);
  const Vec3f z = normalize(camera.forward);
  const Vec3f o = camera.origin;
  // Row vectors: p_cam = (p - o) * R, with the axes as the columns of R.
  return Matrix44{x.x,        y.x,        z.x,        0,  //
                  x.y,        y.y,        z.y,        0,  //
                  x.z,        y.z,        z.z,        0,  //
                  -dot(o, x), -dot(o, y), -dot(o, z), 1};
}

void write_exr(const std::string& path, int width, int height,
               std::span<const float> rgba_premultiplied, std::span<const float> depth,
               const ExrMetadata& metadata) {
  check_size(path, width, height, rgba_premultiplied.size(), 4, "the RGBA buffer");
  const bool with_z = !depth.empty();
  if (with_z) check_size(path, width, height, depth.size(), 1, "the depth buffer");

  const int channels = with_z ? 5 : 4;
  OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::HALF);
  spec.channelnames = {"R", "G", "B", "A"};
  spec.channelformats = {OIIO::TypeDesc::HALF, OIIO::TypeDesc::HALF, OIIO::TypeDesc::HALF,
                         OIIO::TypeDesc::HALF};
  if (with_z) {
    spec.channelnames.push_back("Z");
    spec.channelformats.push_back(OIIO::TypeDesc::FLOAT);
    spec.z_channel = 4;
  }
  spec.alpha_channel = 3;
  spec.attribute("compression", "zip");
  spec.attribute("oiio:ColorSpace", "Linear");
  if (metadata.step >= 0) {
    spec.attribute("hv:step", static_cast<int>(metadata.step));
    spec.attribute("hv:time", OIIO::TypeDesc::DOUBLE, &metadata.time);
  }
  add_text(spec, metadata.text);
  if (metadata.has_camera) {
    spec.attribute("worldToCamera", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::MATRIX44),
                   metadata.world_to_camera.data());
  }

  std::vector<float> interleaved;
  const float* pixels = rgba_premultiplied.data();
  if (with_z) {
    const size_t count = static_cast<size_t>(width) * height;
    interleaved.resize(count * 5);
    for (size_t i = 0; i < count; ++i) {
      for (int c = 0; c < 4; ++c) interleaved[i * 5 + c] = rgba_premultiplied[i * 4 + c];
      interleaved[i * 5 + 4] = depth[i];
    }
    pixels = interleaved.data();
  }
  write_with_oiio(path, "openexr", spec, OIIO::TypeDesc::FLOAT, pixels);
}

std::vector<uint8_t> to_srgb8_straight(std::span<const float> rgba) {
  std::vector<uint8_t> out(rgba.size());
  for (size_t i = 0; i + 3 < rgba.size(); i += 4) {
    const float alpha = rgba[i + 3];
    // A pixel without coverage has no colour to keep; NaN alpha counts as none.
    const bool covered = alpha > 0.0f && std::isfinite(alpha);
    for (int c = 0; c < 3; ++c) {
      const float straight = covered ? rgba[i + c] / alpha : 0.0f;
      out[i + c] = quantize(std::isfinite(straight) ? linear_to_srgb(straight) : 0.0f);
    }
    out[i + 3] = covered ? quantize(alpha) : 0;
  }
  return out;
}

void write_png(const std::string& path, int width, int height,
               std::span<const float> rgba_premultiplied_linear, const ImageText& text) {
  check_size(path, width, height, rgba_premultiplied_linear.size(), 4, "the RGBA buffer");
  const std::vector<uint8_t> bytes = to_srgb8_straight(rgba_premultiplied_linear);
  write_png_rgba8(path, width, height, bytes, 4, text);
}

void write_png_rgba8(const std::string& path, int width, int height,
                     std::span<const uint8_t> pixels, int channels, const ImageText& text) {
  if (channels != 1 && channels != 3 && channels != 4)
    fail(ExitCode::runtime, "{}: a PNG has 1, 3 or 4 channels, not {}", path, channels);
  check_size(path, width, height, pixels.size(), channels, "the pixel buffer");
  OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
  if (channels == 4) {
    spec.alpha_channel = 3;
    // The bytes are straight alpha already: OpenImageIO must not divide them again.
    spec.attribute("oiio:UnassociatedAlpha", 1);
  }
  spec.attribute("oiio:ColorSpace", "sRGB");
  add_text(spec, text);
  write_with_oiio(path, "png", spec, OIIO::TypeDesc::UINT8, pixels.data());
}

LoadedImage read_image(const std::string& path) {
  // Keep PNG alpha as stored (straight): OpenImageIO would premultiply it by default.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in) fail(ExitCode::runtime, "{}: cannot read image: {}", path, OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  LoadedImage image;
  image.width = spec.width;
  image.height = spec.height;
  image.channels = spec.nchannels;
  image.channel_names = spec.channelnames;
  for (int c = 0; c < spec.nchannels; ++c)
    image.channel_bits.push_back(static_cast<int>(spec.channelformat(c).size() * 8));
  image.color_space = spec.get_string_attribute("oiio:ColorSpace");
  // OpenEXR is associated by definition; PNG readers report unassociated data explicitly.
  image.associated_alpha = spec.alpha_channel >= 0 &&
                           spec.get_int_attribute("oiio:UnassociatedAlpha", 0) == 0 &&
                           in->format_name() == std::string("openexr");
  if (const OIIO::ParamValue* step = spec.find_attribute("hv:step", OIIO::TypeDesc::INT)) {
    image.metadata.step = step->get_int();
  }
  if (const OIIO::ParamValue* time = spec.find_attribute("hv:time", OIIO::TypeDesc::DOUBLE)) {
    image.metadata.time = *static_cast<const double*>(time->data());
  }
  if (const OIIO::ParamValue* m = spec.find_attribute(
          "worldToCamera", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::MATRIX44))) {
    const float* values = static_cast<const float*>(m->data());
    for (int i = 0; i < 16; ++i) image.metadata.world_to_camera[i] = values[i];
    image.metadata.has_camera = true;
  }
  image.metadata.text = text_of(spec);
  image.pixels.resize(static_cast<size_t>(image.width) * image.height * image.channels);
  if (!in->read_image(0, 0, 0, image.channels, OIIO::TypeDesc::FLOAT, image.pixels.data()))
    fail(ExitCode::runtime, "{}: reading pixels failed: {}", path, in->geterror());
  in->close();
  return image;
}

ImageText read_image_text(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) fail(ExitCode::runtime, "{}: cannot read image: {}", path, OIIO::geterror());
  ImageText text = text_of(in->spec());
  in->close();
  return text;
}

}  // namespace hv
