// The analytic flow of hv-synth's rotating turbine: a three-bladed rotor (radius 1, axis +z,
// wind +z) in a unit freestream, with the scales a real rotor wake has:
//  - helical tip vortices (Lamb-Oseen cores that grow and decay with age) trailing each blade,
//  - a hub (root) vortex along the axis, and the wake's velocity deficit and swirl,
//  - thin boundary layers on the blades (no slip relative to the moving blade),
//  - small-scale travelling waves in the wake.
// Velocity, vorticity magnitude and a pressure-like scalar come from closed forms, so every
// grid that samples the field agrees exactly; the near-body grid can be given a bounded
// relative mismatch to study seams.
#pragma once

#include <cstdint>

#include "core/math.h"

namespace hv {

struct RotorGeometry {
  int blade_count = 3;
  double tip_radius = 1.0;
  double root_radius = 0.12;  // blade blocks start here, inside the hub block's shell
  double hub_radius = 0.1;    // the nacelle is a cylinder of this radius along z
  double hub_z_min = -0.3, hub_z_max = 0.5;
  double hub_shell = 0.1;     // thickness of the hub block around the nacelle
  double blade_shell = 0.04;  // thickness of a blade block around its surface
  double root_chord = 0.14, tip_chord = 0.05;
  double thickness_ratio = 0.25;               // section thickness / chord
  double root_twist = 0.45, tip_twist = 0.05;  // radians
  double omega = 6.0;                          // rad per time unit (tip speed ratio 6)
  // The tower: a vertical cylinder below the nacelle that does not rotate; near-body cells
  // whose centroids fall inside it are blanked (overset hole cutting).
  double tower_radius = 0.06, tower_z = 0.3;

  double blade_azimuth(int blade, double time) const;
  double chord(double span) const;  // span in [0, 1], root to tip
  double twist(double span) const;
};

struct FlowSample {
  Vec3f velocity;
  float vorticity = 0;  // magnitude
  float pressure = 0;
};

class TurbineField {
 public:
  TurbineField(const RotorGeometry& rotor, uint64_t seed, double seam_mismatch);

  // `resolution` > 0 gives the flow as a grid of that spacing can carry it: vortex cores and
  // boundary layers at least that thick, waves shorter than it faded. Refinement flags come
  // from this view, so a coarse level sees the vortices it must refine around.
  FlowSample sample(const Vec3d& x, double time, double resolution = 0) const;
  // The same flow seen by the near-body grid: each quantity scaled by 1 + m * g(x) with
  // |g| <= 1 a smooth pattern, m = seam_mismatch; identical to sample() when m is 0.
  FlowSample sample_near_body(const Vec3d& x, double time) const;

  const RotorGeometry& rotor() const { return rotor_; }

 private:
  RotorGeometry rotor_;
  double mismatch_;
  // Travelling waves in the wake: wave vectors, amplitudes (perpendicular), phases, speeds.
  static constexpr int kWaves = 4;
  Vec3d wave_k_[kWaves];
  Vec3d wave_a_[kWaves];
  double wave_phase_[kWaves];
  double wave_speed_[kWaves];
  double circulation_;
};

}  // namespace hv
