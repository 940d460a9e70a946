// Camera paths: fixed poses framed on the domain, keyframes (linear and smooth), orbits.
#include <catch2/catch.hpp>

#include <cmath>

#include "render/camera_path.h"
#include "render/scene.h"

using namespace hv;

namespace {

Box3f box(Vec3f lo, Vec3f hi) {
  Box3f b;
  b.extend(lo);
  b.extend(hi);
  return b;
}

void check_vec(const Vec3f& got, const Vec3f& want, float margin) {
  CHECK(got.x == Approx(want.x).margin(margin));
  CHECK(got.y == Approx(want.y).margin(margin));
  CHECK(got.z == Approx(want.z).margin(margin));
}

}  // namespace

TEST_CASE("an unset camera frames the domain's bounding sphere", "[scene][camera]") {
  const Box3f domain = box({0, 0, 0}, {4, 2, 2});
  CameraPath path;
  path.view_angle = 40.0f;
  const CameraPose pose = path.pose_at(3.0, domain);
  check_vec(pose.focal_point, {2, 1, 1}, 1e-6f);
  const float radius = 0.5f * length(Vec3f{4, 2, 2});
  const float distance = length(pose.position - pose.focal_point);
  CHECK(distance * std::sin(20.0f * 3.14159265f / 180.0f) == Approx(radius));
  // Every corner of the box is inside the view cone.
  const CameraView view = make_view(pose, 64, 64);
  const float half = 20.0f * 3.14159265f / 180.0f;
  for (int c = 0; c < 8; ++c) {
    const Vec3f corner{(c & 1) ? 4.0f : 0.0f, (c & 2) ? 2.0f : 0.0f, (c & 4) ? 2.0f : 0.0f};
    const Vec3f to = normalize(corner - view.origin);
    CHECK(std::acos(dot(to, view.forward)) < half);
  }
  // A given position is kept; the focal point still defaults to the centre.
  path.position = Vec3f{10, 10, 10};
  check_vec(path.pose_at(0.0, domain).position, {10, 10, 10}, 0.0f);
}

TEST_CASE("linear keyframes interpolate and clamp at the ends", "[scene][camera]") {
  CameraPath path;
  path.position = Vec3f{0, -10, 0};
  path.focal_point = Vec3f{0, 0, 0};
  path.interpolation = Interpolation::linear;
  CameraKeyframe k0, k1;
  k0.time = 1.0;
  k0.position = Vec3f{0, -10, 0};
  k0.view_angle = 30.0f;
  k1.time = 3.0;
  k1.position = Vec3f{4, -10, 2};
  k1.view_angle = 50.0f;
  k1.focal_point = Vec3f{1, 1, 1};
  path.keyframes = {k0, k1};
  const Box3f domain = box({-1, -1, -1}, {1, 1, 1});
  const CameraPose mid = path.pose_at(2.5, domain);
  check_vec(mid.position, {3, -10, 1.5f}, 1e-5f);
  check_vec(mid.focal_point, {0.75f, 0.75f, 0.75f}, 1e-5f);
  CHECK(mid.view_angle == Approx(45.0f));
  check_vec(path.pose_at(-5.0, domain).position, {0, -10, 0}, 0.0f);
  check_vec(path.pose_at(99.0, domain).position, {4, -10, 2}, 0.0f);
  CHECK(path.pose_at(99.0, domain).view_angle == 50.0f);
}

TEST_CASE("smooth keyframes pass through the keys, reproduce uniform motion and are C1",
          "[scene][camera]") {
  CameraPath path;
  path.focal_point = Vec3f{0, 0, 0};
  // Uneven times on a straight line at constant speed: position(t) = (2t, -10, 0.5t).
  for (double t : {0.0, 1.0, 3.0, 4.0, 7.0}) {
    CameraKeyframe k;
    k.time = t;
    k.position = Vec3f{2.0f * float(t), -10.0f, 0.5f * float(t)};
    path.keyframes.push_back(k);
  }
  const Box3f domain = box({-1, -1, -1}, {1, 1, 1});
  for (double t : {0.0, 0.5, 2.2, 3.0, 3.7, 5.5, 7.0})
    check_vec(path.pose_at(t, domain).position, {2.0f * float(t), -10.0f, 0.5f * float(t)}, 1e-4f);

  // A curved path: through every key exactly, and the velocity continuous at an inner key.
  path.keyframes.clear();
  const Vec3f keys[4] = {{0, -10, 0}, {5, -5, 1}, {8, 2, 0}, {6, 9, -2}};
  const double times[4] = {0.0, 1.0, 2.5, 4.0};
  for (int i = 0; i < 4; ++i) {
    CameraKeyframe k;
    k.time = times[i];
    k.position = keys[i];
    path.keyframes.push_back(k);
  }
  for (int i = 0; i < 4; ++i) check_vec(path.pose_at(times[i], domain).position, keys[i], 1e-5f);
  const double h = 1e-3;
  const Vec3f before =
      (path.pose_at(1.0, domain).position - path.pose_at(1.0 - h, domain).position) / float(h);
  const Vec3f after =
      (path.pose_at(1.0 + h, domain).position - path.pose_at(1.0, domain).position) / float(h);
  check_vec(before, after, 0.05f);
  // The linear path has a kink there instead.
  path.interpolation = Interpolation::linear;
  const Vec3f lin_before =
      (path.pose_at(1.0, domain).position - path.pose_at(1.0 - h, domain).position) / float(h);
  const Vec3f lin_after =
      (path.pose_at(1.0 + h, domain).position - path.pose_at(1.0, domain).position) / float(h);
  CHECK(length(lin_before - lin_after) > 1.0f);
}

TEST_CASE("an orbit turns about its axis once per period", "[scene][camera]") {
  CameraPath path;
  path.position = Vec3f{5, 0, 2};
  path.focal_point = Vec3f{0, 0, 2};
  CameraOrbit orbit;
  orbit.center = Vec3f{0, 0, 0};
  orbit.axis = Vec3f{0, 0, 1};
  orbit.period = 4.0;
  path.orbit = orbit;
  const Box3f domain = box({-1, -1, -1}, {1, 1, 1});
  check_vec(path.pose_at(0.0, domain).position, {5, 0, 2}, 1e-5f);
  check_vec(path.pose_at(1.0, domain).position, {0, 5, 2}, 1e-5f);  // right-handed about +z
  check_vec(path.pose_at(2.0, domain).position, {-5, 0, 2}, 1e-5f);
  check_vec(path.pose_at(4.0, domain).position, {5, 0, 2}, 1e-4f);
  check_vec(path.pose_at(1.0, domain).focal_point, {0, 0, 2}, 1e-5f);
  check_vec(path.pose_at(1.0, domain).up, {0, 0, 1}, 1e-6f);
  // Negative period: the other way round.
  path.orbit->period = -4.0;
  check_vec(path.pose_at(1.0, domain).position, {0, -5, 2}, 1e-5f);

  // Through a scene: frame index over the frame rate is the orbit's time.
  Scene scene;
  scene.camera = path;
  scene.camera.orbit->period = 4.0;
  scene.frame_rate = 10.0;
  scene.width = 32;
  scene.height = 16;
  const CameraView view = scene.camera_view(10, domain);  // t = 1 s
  check_vec(view.origin, {0, 5, 2}, 1e-5f);
  check_vec(view.forward, {0, -1, 0}, 1e-5f);
  CHECK(view.width == 32);
  CHECK(view.height == 16);
}

TEST_CASE("rotate_about follows the right-hand rule and keeps length", "[scene][camera]") {
  check_vec(rotate_about({1, 0, 0}, {0, 0, 1}, 3.14159265358979 / 2), {0, 1, 0}, 1e-6f);
  check_vec(rotate_about({0, 1, 0}, {2, 0, 0}, 3.14159265358979 / 2), {0, 0, 1}, 1e-6f);
  const Vec3f v{1, 2, 3};
  CHECK(length(rotate_about(v, {1, 1, 0}, 0.7)) == Approx(length(v)));
}
