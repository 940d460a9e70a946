#include "inspect/inspect_slice.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/parallel.h"
#include "image/annotate.h"
#include "image/image_output.h"
#include "kernels/block_select.h"

namespace hv {

namespace {

constexpr int kBarGap = 8;
constexpr int kBarWidth = 24;
constexpr int kLabelWidth = 72;  // room for the bar's numbers ("-1.25e+05")
constexpr int kBarMargin = 12;   // above and below the bar, for its end labels
constexpr double kRangeLow = 0.005, kRangeHigh = 0.995;
constexpr int kBinsPerSide = 64;
constexpr uint8_t kBackground[3] = {40, 40, 40};

// Barycentric weights of p in tet (a, b, c, d); false when degenerate.
bool barycentric(const Vec3f& p, const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& d,
                 double w[4]) {
  const Vec3d A(a), B(b), C(c), D(d), P(p);
  const double volume = dot(cross(B - A, C - A), D - A);
  if (volume == 0.0) return false;
  w[1] = dot(cross(P - A, C - A), D - A) / volume;
  w[2] = dot(cross(B - A, P - A), D - A) / volume;
  w[3] = dot(cross(B - A, C - A), P - A) / volume;
  w[0] = 1.0 - w[1] - w[2] - w[3];
  return true;
}

float sample_patch(const StepView& step, const AmrPatchView& patch, const Vec3f& p) {
  float f[3];
  int i0[3];
  for (int a = 0; a < 3; ++a) {
    const float x = (p[a] - patch.origin[a]) / patch.spacing[a];
    const float hi = float(patch.dims[a] - 1);
    const float clamped = std::min(std::max(x, 0.0f), hi);
    i0[a] = std::min(int(std::floor(clamped)), std::max(patch.dims[a] - 2, 0));
    f[a] = patch.dims[a] > 1 ? clamped - float(i0[a]) : 0.0f;
  }
  auto at = [&](int i, int j, int k) {
    i = std::min(i, patch.dims[0] - 1);
    j = std::min(j, patch.dims[1] - 1);
    k = std::min(k, patch.dims[2] - 1);
    return step.amr_values[patch.sample_offset + uint64_t(i) +
                           uint64_t(patch.dims[0]) * (uint64_t(j) + uint64_t(patch.dims[1]) * k)];
  };
  float result = 0.0f;
  for (int corner = 0; corner < 8; ++corner) {
    const int di = corner & 1, dj = (corner >> 1) & 1, dk = (corner >> 2) & 1;
    const float w = (di ? f[0] : 1 - f[0]) * (dj ? f[1] : 1 - f[1]) * (dk ? f[2] : 1 - f[2]);
    if (w != 0.0f) result += w * at(i0[0] + di, i0[1] + dj, i0[2] + dk);
  }
  return result;
}

}  // namespace

SlicePlane parse_slice_plane(const std::string& text) {
  SlicePlane plane;
  if (text.size() < 3 || text[1] != '=' || (text[0] != 'x' && text[0] != 'y' && text[0] != 'z')) {
    fail(ExitCode::usage, "--slice '{}': expected x=VALUE, y=VALUE or z=VALUE", text);
  }
  plane.axis = text[0] - 'x';
  char* end = nullptr;
  const std::string number = text.substr(2);
  plane.value = std::strtof(number.c_str(), &end);
  if (end == number.c_str() || *end != '\0' || !std::isfinite(plane.value)) {
    fail(ExitCode::usage, "--slice '{}': '{}' is not a number", text, number);
  }
  return plane;
}

Vec3f SliceImage::pixel_position(int x, int y, float plane_value, int plane_axis) const {
  Vec3f p;
  p[plane_axis] = plane_value;
  p[u_axis] = u_lo + (float(x) + 0.5f) * (u_hi - u_lo) / float(field_width);
  p[v_axis] = v_hi - (float(y) + 0.5f) * (v_hi - v_lo) / float(height);
  return p;
}

void slice_color(float t, uint8_t rgb[3]) {
  // Five stops of a viridis-like map (sRGB), interpolated linearly.
  static const float kStops[5][3] = {
      {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  t = std::min(std::max(std::isfinite(t) ? t : 0.0f, 0.0f), 1.0f);
  const float x = t * 4.0f;
  const int i = std::min(int(x), 3);
  const float f = x - float(i);
  for (int c = 0; c < 3; ++c) {
    rgb[c] = uint8_t(std::lround(kStops[i][c] + f * (kStops[i + 1][c] - kStops[i][c])));
  }
}

SliceImage render_slice(const StepView& step, const SlicePlane& plane, int field_width,
                        std::optional<std::pair<float, float>> range) {
  HV_CHECK(plane.axis >= 0 && plane.axis < 3 && field_width > 0);
  SliceImage image;
  image.u_axis = plane.axis == 0 ? 1 : 0;
  image.v_axis = plane.axis == 2 ? 1 : 2;
  const Box3f& domain = step.domain;
  if (domain.empty()) fail(ExitCode::usage, "the step has an empty domain");
  if (plane.value < domain.lo[plane.axis] || plane.value > domain.hi[plane.axis]) {
    fail(ExitCode::usage, "--slice {}={}: outside the domain {} .. {}", char('x' + plane.axis),
         plane.value, domain.lo[plane.axis], domain.hi[plane.axis]);
  }
  image.u_lo = domain.lo[image.u_axis];
  image.u_hi = domain.hi[image.u_axis];
  image.v_lo = domain.lo[image.v_axis];
  image.v_hi = domain.hi[image.v_axis];
  const float u_size = std::max(image.u_hi - image.u_lo, 1e-30f);
  const float v_size = std::max(image.v_hi - image.v_lo, 1e-30f);
  image.field_width = field_width;
  image.height = std::clamp(int(std::lround(field_width * v_size / u_size)), 16, 8192);
  image.width = field_width + kBarGap + kBarWidth + kLabelWidth;
  image.values.assign(size_t(field_width) * image.height, std::numeric_limits<float>::quiet_NaN());

  // Tets that the plane cuts, binned by their extent in the image plane.
  std::vector<std::vector<int32_t>> bins(size_t(kBinsPerSide) * kBinsPerSide);
  auto bin_of = [&](float u, float v, int& bu, int& bv) {
    bu = std::clamp(int((u - image.u_lo) / u_size * kBinsPerSide), 0, kBinsPerSide - 1);
    bv = std::clamp(int((v - image.v_lo) / v_size * kBinsPerSide), 0, kBinsPerSide - 1);
  };
  for (size_t t = 0; t < step.tets.size(); ++t) {
    Box3f box;
    for (int k = 0; k < 4; ++k) box.extend(step.vertices[step.tets[t].v[k]]);
    if (plane.value < box.lo[plane.axis] || plane.value > box.hi[plane.axis]) continue;
    int u0, v0, u1, v1;
    bin_of(box.lo[image.u_axis], box.lo[image.v_axis], u0, v0);
    bin_of(box.hi[image.u_axis], box.hi[image.v_axis], u1, v1);
    for (int bv = v0; bv <= v1; ++bv)
      for (int bu = u0; bu <= u1; ++bu) bins[size_t(bv) * kBinsPerSide + bu].push_back(int32_t(t));
  }
  // Finest patches first.
  std::vector<uint32_t> patch_order(step.patches.size());
  for (uint32_t i = 0; i < patch_order.size(); ++i) patch_order[i] = i;
  std::stable_sort(patch_order.begin(), patch_order.end(), [&](uint32_t a, uint32_t b) {
    return step.patches[a].level > step.patches[b].level;
  });

  std::vector<uint8_t> source(image.values.size(), 0);  // 1 near-body, 2 AMR
  parallel_for(0, image.height, [&](int64_t y) {
    for (int x = 0; x < field_width; ++x) {
      const Vec3f p = image.pixel_position(x, int(y), plane.value, plane.axis);
      const size_t pixel = size_t(y) * field_width + x;
      int bu, bv;
      bin_of(p[image.u_axis], p[image.v_axis], bu, bv);
      // Where blocks overlap, the finest tetrahedron wins, as in the renderer
      // (kernels/block_select.h).
      int32_t winner = -1, winner_block = 0;
      float winner_rank = 0.0f;
      double winner_value = 0.0;
      for (int32_t t : bins[size_t(bv) * kBinsPerSide + bu]) {
        const Tet& tet = step.tets[t];
        double w[4];
        if (!barycentric(p, step.vertices[tet.v[0]], step.vertices[tet.v[1]],
                         step.vertices[tet.v[2]], step.vertices[tet.v[3]], w)) {
          continue;
        }
        if (w[0] < -1e-6 || w[1] < -1e-6 || w[2] < -1e-6 || w[3] < -1e-6) continue;
        const int32_t block = step.tet_block.empty() ? 0 : step.tet_block[t];
        const float rank = tet_size_rank(step, t);
        if (winner >= 0 && !tet_beats(rank, block, winner_rank, winner_block)) continue;
        double value = 0;
        for (int k = 0; k < 4; ++k) value += w[k] * step.vertex_values[tet.v[k]];
        winner = t, winner_block = block, winner_rank = rank, winner_value = value;
        if (step.block_count <= 1) break;  // one block: the first cell found is the cell
      }
      if (winner >= 0) {
        image.values[pixel] = float(winner_value);
        source[pixel] = 1;
        continue;
      }
      for (uint32_t i : patch_order) {
        if (!step.patches[i].bounds.contains(p)) continue;
        image.values[pixel] = sample_patch(step, step.patches[i], p);
        source[pixel] = 2;
        break;
      }
    }
  });
  for (uint8_t s : source) {
    image.near_body_pixels += s == 1;
    image.amr_pixels += s == 2;
  }
  // The colour range: the one asked for, or the percentiles of what the slice shows, so that
  // a stagnation peak or a boundary layer does not leave the rest one colour.
  std::vector<float> finite;
  for (float v : image.values)
    if (std::isfinite(v)) finite.push_back(v);
  if (!finite.empty()) {
    std::sort(finite.begin(), finite.end());
    image.data_min = finite.front();
    image.data_max = finite.back();
    auto at = [&](double q) { return finite[size_t(q * double(finite.size() - 1) + 0.5)]; };
    image.value_min = at(kRangeLow);
    image.value_max = at(kRangeHigh);
  }
  if (range) {
    image.value_min = range->first;
    image.value_max = range->second;
  }

  // Colour, patch outlines, colour bar.
  image.rgba.assign(size_t(image.width) * image.height * 4, 0);
  auto put = [&](int x, int y, const uint8_t rgb[3]) {
    uint8_t* px = &image.rgba[(size_t(y) * image.width + x) * 4];
    px[0] = rgb[0];
    px[1] = rgb[1];
    px[2] = rgb[2];
    px[3] = 255;
  };
  const float span = image.value_max - image.value_min;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) put(x, y, kBackground);
    for (int x = 0; x < field_width; ++x) {
      const float v = image.values[size_t(y) * field_width + x];
      if (!std::isfinite(v)) continue;
      uint8_t rgb[3];
      slice_color(span > 0 ? (v - image.value_min) / span : 0.5f, rgb);
      put(x, y, rgb);
    }
  }
  for (const AmrPatchView& patch : step.patches) {
    if (plane.value < patch.bounds.lo[plane.axis] || plane.value > patch.bounds.hi[plane.axis]) {
      continue;
    }
    const uint8_t shade = uint8_t(255 - std::min(patch.level, 5) * 30);
    const uint8_t rgb[3] = {shade, shade, shade};
    auto column = [&](float u) {
      return std::clamp(int((u - image.u_lo) / u_size * field_width), 0, field_width - 1);
    };
    auto row = [&](float v) {
      return std::clamp(int((image.v_hi - v) / v_size * image.height), 0, image.height - 1);
    };
    const int x0 = column(patch.bounds.lo[image.u_axis]),
              x1 = column(patch.bounds.hi[image.u_axis]);
    const int y0 = row(patch.bounds.hi[image.v_axis]), y1 = row(patch.bounds.lo[image.v_axis]);
    for (int x = x0; x <= x1; ++x) {
      put(x, y0, rgb);
      put(x, y1, rgb);
    }
    for (int y = y0; y <= y1; ++y) {
      put(x0, y, rgb);
      put(x1, y, rgb);
    }
  }
  // The bar: the map from bottom to top over the colour range, with round numbers beside it.
  ColorBar bar;
  bar.x = field_width + kBarGap;
  bar.width = kBarWidth;
  bar.y = std::min(kBarMargin, image.height / 4);
  bar.height = std::max(1, image.height - 2 * bar.y);
  for (int i = 0; i < 256; ++i) {
    uint8_t rgb[3];
    slice_color(float(i) / 255.0f, rgb);
    bar.colors.push_back({rgb[0], rgb[1], rgb[2]});
  }
  const std::vector<double> ticks =
      nice_ticks(image.value_min, image.value_max, std::clamp(image.height / 48, 2, 6));
  const double spacing = ticks.size() > 1 ? ticks[1] - ticks[0] : 1.0;
  for (double t : ticks) {
    bar.tick_positions.push_back(
        float((t - image.value_min) / (image.value_max - image.value_min)));
    bar.tick_labels.push_back(tick_label(t, spacing));
  }
  bar.labels_left = false;
  bar.style.size = 12;
  draw_color_bar(Rgba8View{image.rgba, image.width, image.height}, bar);
  return image;
}

void write_slice_png(const std::string& path, const SliceImage& image) {
  // A killed earlier run of this host may have left its temporary beside the file.
  const std::string dir = std::filesystem::path(path).parent_path().string();
  remove_stale_temporaries(dir.empty() ? "." : dir);
  write_png_rgba8(path, image.width, image.height, image.rgba, 4);
}

}  // namespace hv
