// EXR and PNG frame output: channels, precision, metadata, alpha and colour encoding, and the
// temporary-name-then-rename rule.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/atomic_file.h"
#include "image/image_output.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;
using hv::test::fresh_dir;

namespace {

size_t file_count(const fs::path& dir) {
  size_t count = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    (void)entry;
    ++count;
  }
  return count;
}

Vec3f apply(const Matrix44& m, const Vec3f& p) {
  return {p.x * m[0] + p.y * m[4] + p.z * m[8] + m[12],
          p.x * m[1] + p.y * m[5] + p.z * m[9] + m[13],
          p.x * m[2] + p.y * m[6] + p.z * m[10] + m[14]};
}

}  // namespace

TEST_CASE("sRGB transfer function matches IEC 61966-2-1", "[image_output]") {
  CHECK(linear_to_srgb(0.0f) == 0.0f);
  CHECK(linear_to_srgb(1.0f) == Approx(1.0f).margin(1e-6));
  CHECK(linear_to_srgb(0.5f) == Approx(0.735357f).margin(1e-5));
  CHECK(linear_to_srgb(0.002f) == Approx(0.02584f).margin(1e-5));  // the linear segment
  CHECK(linear_to_srgb(2.0f) == Approx(1.0f).margin(1e-6));        // clamped
  for (float v : {0.001f, 0.01f, 0.18f, 0.5f, 0.9f})
    CHECK(srgb_to_linear(linear_to_srgb(v)) == Approx(v).margin(1e-5));
}

TEST_CASE("premultiplied linear to straight sRGB bytes", "[image_output]") {
  const std::vector<float> rgba = {0.25f, 0.1f, 0.0f, 0.5f,  // straight (0.5, 0.2, 0)
                                   0.0f,  0.0f, 0.0f, 0.0f,  // empty
                                   1.0f,  1.0f, 1.0f, 1.0f,
                                   NAN,   0.0f, 0.0f, NAN};  // never leaks into the file
  const std::vector<uint8_t> bytes = to_srgb8_straight(rgba);
  REQUIRE(bytes.size() == 16);
  CHECK(bytes[0] == 188);  // round(255 * srgb(0.5)) = round(187.52)
  CHECK(bytes[1] == 124);  // round(255 * srgb(0.2)) = round(123.8)
  CHECK(bytes[2] == 0);
  CHECK(bytes[3] == 128);  // alpha stays straight: round(127.5)
  for (int c = 4; c < 8; ++c) CHECK(bytes[c] == 0);
  for (int c = 8; c < 12; ++c) CHECK(bytes[c] == 255);
  for (int c = 12; c < 16; ++c) CHECK(bytes[c] == 0);
}

TEST_CASE("EXR round trip keeps half RGBA, float Z, premultiplied colour and metadata",
          "[image_output]") {
  const fs::path dir = fresh_dir("exr_round_trip");
  const int width = 5, height = 3;
  std::vector<float> rgba(width * height * 4), depth(width * height);
  for (int i = 0; i < width * height; ++i) {
    const float alpha = 0.1f * static_cast<float>(i % 10);
    rgba[i * 4 + 0] = 0.3f * alpha;
    rgba[i * 4 + 1] = 0.6f * alpha + 0.001f * i;
    rgba[i * 4 + 2] = 2.5f * alpha;  // HDR values survive (linear EXR is not clamped)
    rgba[i * 4 + 3] = alpha;
    depth[i] = 1000.0f + 0.0001f * static_cast<float>(i);  // needs float, not half
  }
  depth[7] = std::numeric_limits<float>::infinity();

  const CameraView camera = make_camera_view({4, 0, 0}, {0, 0, 0}, {0, 0, 1}, 30.0f, width, height);
  ExrMetadata meta;
  meta.step = 37;
  meta.time = 12.625;
  meta.world_to_camera = world_to_camera_matrix(camera);
  meta.has_camera = true;
  const std::string path = (dir / "f.0001.exr").string();
  write_exr(path, width, height, rgba, depth, meta);

  const LoadedImage image = read_image(path);
  REQUIRE(image.width == width);
  REQUIRE(image.height == height);
  REQUIRE(image.channels == 5);
  CHECK(image.channel_names == std::vector<std::string>{"R", "G", "B", "A", "Z"});
  CHECK(image.channel_bits == std::vector<int>{16, 16, 16, 16, 32});
  CHECK(image.associated_alpha);
  CHECK(image.metadata.step == 37);
  CHECK(image.metadata.time == 12.625);
  REQUIRE(image.metadata.has_camera);
  for (int i = 0; i < 16; ++i) CHECK(image.metadata.world_to_camera[i] == meta.world_to_camera[i]);
  for (int i = 0; i < width * height; ++i) {
    const int x = i % width, y = i / width;
    for (int c = 0; c < 4; ++c) {
      const float expected = rgba[i * 4 + c];
      // Half keeps 11 significant bits: relative error below 2^-11.
      CHECK(image.at(x, y, c) == Approx(expected).epsilon(1.0 / 2048).margin(1e-7));
    }
    CHECK(image.at(x, y, 4) == depth[i]);  // float Z is bit exact
  }
  CHECK(file_count(dir) == 1);  // the temporary file was renamed, not left beside it
}

TEST_CASE("EXR without depth has four channels", "[image_output]") {
  const fs::path dir = fresh_dir("exr_no_z");
  const std::vector<float> rgba = {0.5f, 0.25f, 0.125f, 0.5f};
  write_exr((dir / "a.exr").string(), 1, 1, rgba, {}, ExrMetadata{});
  const LoadedImage image = read_image((dir / "a.exr").string());
  CHECK(image.channels == 4);
  CHECK(image.metadata.step == -1);
  CHECK_FALSE(image.metadata.has_camera);
  CHECK(image.at(0, 0, 1) == 0.25f);
}

TEST_CASE("worldToCamera maps the eye to the origin and the view direction to +z",
          "[image_output]") {
  const Vec3f eye{1, 2, 3};
  const CameraView camera = make_camera_view(eye, {1, 2, -7}, {0, 1, 0}, 45.0f, 64, 64);
  const Matrix44 m = world_to_camera_matrix(camera);
  const Vec3f at_eye = apply(m, eye);
  CHECK(length(at_eye) == Approx(0.0f).margin(1e-5));
  const Vec3f ahead = apply(m, {1, 2, -7});
  CHECK(ahead.x == Approx(0.0f).margin(1e-5));
  CHECK(ahead.y == Approx(0.0f).margin(1e-5));
  CHECK(ahead.z == Approx(10.0f).margin(1e-5));
  // Looking down -z with +y up, world +y is camera +y; world +x is camera right (+x) under
  // the left-handed convention.
  const Vec3f up = apply(m, {1, 3, 3});
  CHECK(up.y == Approx(1.0f).margin(1e-5));
  const Vec3f right = apply(m, {2, 2, 3});
  CHECK(right.x == Approx(1.0f).margin(1e-5));
}

TEST_CASE("PNG stores sRGB with straight alpha", "[image_output]") {
  const fs::path dir = fresh_dir("png");
  const std::vector<float> rgba = {0.25f, 0.1f, 0.0f, 0.5f, 0.18f, 0.18f, 0.18f, 1.0f};
  const std::string path = (dir / "f.0000.png").string();
  write_png(path, 2, 1, rgba);
  const LoadedImage image = read_image(path);
  REQUIRE(image.channels == 4);
  CHECK(image.channel_bits == std::vector<int>{8, 8, 8, 8});
  CHECK_FALSE(image.associated_alpha);
  CHECK(image.color_space == "sRGB");
  CHECK(image.at(0, 0, 0) == Approx(188.0f / 255.0f).margin(1e-6));
  CHECK(image.at(0, 0, 1) == Approx(124.0f / 255.0f).margin(1e-6));
  CHECK(image.at(0, 0, 3) == Approx(128.0f / 255.0f).margin(1e-6));
  // 18% grey encodes to about 0.461, not 0.18.
  CHECK(image.at(1, 0, 0) == Approx(118.0f / 255.0f).margin(1e-6));
  CHECK(file_count(dir) == 1);
}

TEST_CASE("write_png_rgba8 writes grey, RGB and RGBA bytes as given", "[image_output]") {
  const fs::path dir = fresh_dir("png8");
  const std::vector<uint8_t> grey = {0, 64, 128, 255};
  write_png_rgba8((dir / "g.png").string(), 2, 2, grey, 1);
  const LoadedImage g = read_image((dir / "g.png").string());
  CHECK(g.channels == 1);
  CHECK(g.at(1, 1, 0) == 1.0f);
  CHECK(g.at(1, 0, 0) == Approx(64.0f / 255.0f).margin(1e-6));

  const std::vector<uint8_t> rgba = {10, 20, 30, 40};
  write_png_rgba8((dir / "c.png").string(), 1, 1, rgba, 4);
  const LoadedImage c = read_image((dir / "c.png").string());
  CHECK(c.at(0, 0, 0) == Approx(10.0f / 255.0f).margin(1e-6));  // not divided by alpha
  CHECK(c.at(0, 0, 3) == Approx(40.0f / 255.0f).margin(1e-6));
}

TEST_CASE("image writes replace atomically and fail naming the path", "[image_output]") {
  const fs::path dir = fresh_dir("atomic");
  const std::string path = (dir / "f.png").string();
  write_png_rgba8(path, 1, 1, std::vector<uint8_t>{1, 2, 3, 4});
  write_png_rgba8(path, 1, 1, std::vector<uint8_t>{9, 9, 9, 255});
  CHECK(read_image(path).at(0, 0, 0) == Approx(9.0f / 255.0f).margin(1e-6));
  CHECK(file_count(dir) == 1);

  const std::string temp = temporary_path_for(path);
  CHECK(fs::path(temp).parent_path() == dir);
  CHECK(fs::path(temp).filename().string().rfind(".f.png.tmp-", 0) == 0);
  CHECK(temporary_path_for(path) != temp);  // unique per call

  const std::string missing = (dir / "no_such_dir" / "f.exr").string();
  CHECK_THROWS_WITH(write_exr(missing, 1, 1, std::vector<float>(4), {}, ExrMetadata{}),
                    Catch::Contains(missing) && Catch::Contains("does not exist"));
  const std::string short_buffer = (dir / "short.exr").string();
  CHECK_THROWS_WITH(write_exr(short_buffer, 2, 2, std::vector<float>(4), {}, ExrMetadata{}),
                    Catch::Contains(short_buffer) && Catch::Contains("needs 16"));
  CHECK_THROWS_WITH(read_image((dir / "absent.png").string()), Catch::Contains("absent.png"));
  CHECK(file_count(dir) == 1);  // failed writes leave nothing behind
}
