// Pinhole camera as the ray code sees it: built on the host from a scene's camera (position,
// focal point, up, vertical view angle) and an image size; primary rays are generated per
// pixel on either backend. Pixel (0, 0) is the top-left of the image.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"

namespace hv {

struct CameraView {
  Vec3f origin;
  Vec3f forward;   // unit view direction
  Vec3f right;     // world step per pixel to the right
  Vec3f down;      // world step per pixel downwards, on the image plane at distance 1
  Vec3f top_left;  // direction (unnormalized) through the centre of pixel (0, 0)
  int32_t width = 0;
  int32_t height = 0;
};

// view_angle_deg is the vertical field of view, as VTK's and ParaView's cameras use it.
inline CameraView make_camera_view(const Vec3f& position, const Vec3f& focal_point, const Vec3f& up,
                                   float view_angle_deg, int width, int height) {
  CameraView cam;
  cam.origin = position;
  cam.width = width;
  cam.height = height;
  cam.forward = normalize(focal_point - position);
  Vec3f right = normalize(cross(cam.forward, up));
  if (length(right) == 0.0f) right = normalize(cross(cam.forward, Vec3f{0, 0, 1}));
  if (length(right) == 0.0f) right = normalize(cross(cam.forward, Vec3f{0, 1, 0}));
  const Vec3f true_up = cross(right, cam.forward);
  const float half_h = std::tan(0.5f * view_angle_deg * 3.14159265358979f / 180.0f);
  const float pixel = 2.0f * half_h / static_cast<float>(height);
  cam.right = right * pixel;
  cam.down = true_up * -pixel;
  cam.top_left = cam.forward - cam.right * (0.5f * static_cast<float>(width) - 0.5f) -
                 cam.down * (0.5f * static_cast<float>(height) - 0.5f);
  return cam;
}

// The primary ray through pixel (px, py), offset (jx, jy) in [-0.5, 0.5] from its centre.
HV_HOST_DEVICE inline Ray camera_ray(const CameraView& cam, int px, int py, float jx = 0.0f,
                                     float jy = 0.0f) {
  const Vec3f dir = cam.top_left + cam.right * (static_cast<float>(px) + jx) +
                    cam.down * (static_cast<float>(py) + jy);
  return Ray{cam.origin, normalize(dir)};
}

}  // namespace hv
