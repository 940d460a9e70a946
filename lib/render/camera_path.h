// The scene's camera as a function of movie time, independent of the data's time steps: a
// fixed pose, keyframes (interpolated linearly or smoothly), or an orbit around a centre.
// Movie time is the output frame index over the frame rate. A pose whose position or focal
// point is unset is framed automatically on the data's domain.
#pragma once

#include <optional>
#include <vector>

#include "core/math.h"
#include "kernels/camera.h"

namespace hv {

struct CameraPose {
  Vec3f position;
  Vec3f focal_point;
  Vec3f up{0.0f, 0.0f, 1.0f};
  float view_angle = 30.0f;  // vertical, degrees, as VTK/ParaView
};

// A keyframe sets any of the pose's parts at a movie time; the parts it leaves unset take the
// camera's base pose.
struct CameraKeyframe {
  double time = 0.0;
  std::optional<Vec3f> position, focal_point, up;
  std::optional<float> view_angle;
};

enum class Interpolation { linear, smooth };

struct CameraOrbit {
  std::optional<Vec3f> center;  // unset: the base pose's focal point
  std::optional<Vec3f> axis;    // unset: the base pose's up vector
  double period = 10.0;         // movie seconds per revolution (negative: the other way)
  double start_angle = 0.0;     // degrees, added at time 0
};

struct CameraPath {
  // Unset parts are framed on the domain: the focal point at its centre, the position on the
  // direction (1, -1.5, 0.8) from it at the distance where the bounding sphere fills the
  // vertical view angle.
  std::optional<Vec3f> position, focal_point;
  Vec3f up{0.0f, 0.0f, 1.0f};
  float view_angle = 30.0f;
  std::vector<CameraKeyframe> keyframes;  // strictly increasing times
  Interpolation interpolation = Interpolation::smooth;
  std::optional<CameraOrbit> orbit;  // keyframes and an orbit exclude each other

  // The base pose, framed on `domain` where position or focal point are unset.
  CameraPose base_pose(const Box3f& domain) const;
  // The pose at movie time `time` (seconds).
  CameraPose pose_at(double time, const Box3f& domain) const;
};

CameraView make_view(const CameraPose& pose, int width, int height);

// Rotates v about the unit axis by angle (radians), right-handed (Rodrigues).
Vec3f rotate_about(const Vec3f& v, const Vec3f& axis, double angle);

}  // namespace hv
