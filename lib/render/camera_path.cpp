#include "render/camera_path.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace hv {
namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3d to_d(const Vec3f& v) {
  return Vec3d(v);
}
Vec3f to_f(const Vec3d& v) {
  return Vec3f(v);
}

// Cubic Hermite segment between p1 (at t1) and p2 (at t2) with Catmull-Rom tangents from the
// neighbours (non-uniform times: finite differences over the actual spacing); at the ends the
// tangent is the one-sided difference, so the path starts and ends without overshoot.
Vec3d hermite(const Vec3d& p0, double t0, const Vec3d& p1, double t1, const Vec3d& p2, double t2,
              const Vec3d& p3, double t3, double t) {
  const Vec3d m1 = (p2 - p0) / (t2 - t0);
  const Vec3d m2 = (p3 - p1) / (t3 - t1);
  const double h = t2 - t1;
  const double s = (t - t1) / h;
  const double s2 = s * s, s3 = s2 * s;
  return p1 * (2 * s3 - 3 * s2 + 1) + m1 * (h * (s3 - 2 * s2 + s)) + p2 * (-2 * s3 + 3 * s2) +
         m2 * (h * (s3 - s2));
}

struct Track {
  std::vector<double> times;
  std::vector<Vec3d> values;
};

Vec3d sample_track(const Track& track, double time, Interpolation interpolation) {
  const auto& ts = track.times;
  if (time <= ts.front()) return track.values.front();
  if (time >= ts.back()) return track.values.back();
  const size_t i = static_cast<size_t>(std::upper_bound(ts.begin(), ts.end(), time) - ts.begin());
  const size_t a = i - 1, b = i;
  if (interpolation == Interpolation::linear || ts.size() == 2) {
    const double s = (time - ts[a]) / (ts[b] - ts[a]);
    return track.values[a] * (1.0 - s) + track.values[b] * s;
  }
  const size_t before = a == 0 ? a : a - 1;
  const size_t after = b + 1 < ts.size() ? b + 1 : b;
  return hermite(track.values[before], ts[before], track.values[a], ts[a], track.values[b], ts[b],
                 track.values[after], ts[after], time);
}

}  // namespace

Vec3f rotate_about(const Vec3f& v, const Vec3f& axis, double angle) {
  const Vec3d k = to_d(normalize(axis)), x = to_d(v);
  const double c = std::cos(angle), s = std::sin(angle);
  return to_f(x * c + cross(k, x) * s + k * (dot(k, x) * (1.0 - c)));
}

CameraPose CameraPath::base_pose(const Box3f& domain) const {
  CameraPose pose;
  pose.up = up;
  pose.view_angle = view_angle;
  const Vec3f center = domain.empty() ? Vec3f{0, 0, 0} : domain.center();
  const float radius = domain.empty() ? 1.0f : std::max(0.5f * length(domain.size()), 1e-6f);
  pose.focal_point = focal_point.value_or(center);
  if (position) {
    pose.position = *position;
  } else {
    const float half_angle = 0.5f * view_angle * static_cast<float>(kPi) / 180.0f;
    const float distance = radius / std::sin(half_angle);
    pose.position = pose.focal_point + normalize(Vec3f{1.0f, -1.5f, 0.8f}) * distance;
  }
  return pose;
}

CameraPose CameraPath::pose_at(double time, const Box3f& domain) const {
  CameraPose pose = base_pose(domain);
  if (orbit) {
    const Vec3f center = orbit->center.value_or(pose.focal_point);
    const Vec3f axis = orbit->axis.value_or(pose.up);
    const double angle = orbit->start_angle * kPi / 180.0 + 2.0 * kPi * time / orbit->period;
    pose.position = center + rotate_about(pose.position - center, axis, angle);
    pose.focal_point = center + rotate_about(pose.focal_point - center, axis, angle);
    pose.up = rotate_about(pose.up, axis, angle);
    return pose;
  }
  if (keyframes.empty()) return pose;

  Track position_track, focal_track, up_track;
  std::vector<double> angle_times;
  std::vector<double> angles;
  for (const CameraKeyframe& key : keyframes) {
    position_track.times.push_back(key.time);
    position_track.values.push_back(to_d(key.position.value_or(pose.position)));
    focal_track.times.push_back(key.time);
    focal_track.values.push_back(to_d(key.focal_point.value_or(pose.focal_point)));
    up_track.times.push_back(key.time);
    up_track.values.push_back(to_d(key.up.value_or(pose.up)));
    angle_times.push_back(key.time);
    angles.push_back(key.view_angle.value_or(pose.view_angle));
  }
  pose.position = to_f(sample_track(position_track, time, interpolation));
  pose.focal_point = to_f(sample_track(focal_track, time, interpolation));
  // The up vector only needs to be smooth and non-degenerate: interpolate linearly.
  const Vec3f up_vector = to_f(sample_track(up_track, time, Interpolation::linear));
  if (length(up_vector) > 0.0f) pose.up = normalize(up_vector);
  // The view angle too, so that it never overshoots outside the keyed angles.
  Track angle_track;
  angle_track.times = angle_times;
  for (double a : angles) angle_track.values.push_back({a, 0.0, 0.0});
  pose.view_angle = static_cast<float>(sample_track(angle_track, time, Interpolation::linear).x);
  return pose;
}

CameraView make_view(const CameraPose& pose, int width, int height) {
  HV_CHECK(width > 0 && height > 0);
  return make_camera_view(pose.position, pose.focal_point, pose.up, pose.view_angle, width, height);
}

}  // namespace hv
