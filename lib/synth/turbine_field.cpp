#include "synth/turbine_field.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace hv {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFreestream = 1.0;
constexpr double kInduction = 0.25;               // axial induction of the rotor
constexpr double kConvection = 1.0 - kInduction;  // speed at which the wake travels
constexpr double kCoreRadius = 0.03;              // tip-vortex core at its birth
constexpr double kCoreGrowth = 2e-4;              // viscous core growth (4 nu per time unit)
constexpr double kVortexDecay = 3.0;              // circulation e-folding time
constexpr double kVortexReach = 0.15;             // the induced velocity fades beyond this
constexpr double kHubCirculation = -0.3, kHubCore = 0.05;
constexpr double kBoundaryLayer = 0.01;
constexpr double kWakeExpansion = 0.08;  // wake radius grows by this per unit downstream

double unit_random(std::mt19937_64& engine) {
  return static_cast<double>(engine() >> 11) * 0x1.0p-53;
}

Vec3d cross3(const Vec3d& a, const Vec3d& b) {
  return cross(a, b);
}

}  // namespace

double RotorGeometry::blade_azimuth(int blade, double time) const {
  return omega * time + 2.0 * kPi * blade / blade_count;
}

double RotorGeometry::chord(double span) const {
  return root_chord + (tip_chord - root_chord) * span;
}

double RotorGeometry::twist(double span) const {
  return root_twist + (tip_twist - root_twist) * span;
}

TurbineField::TurbineField(const RotorGeometry& rotor, uint64_t seed, double seam_mismatch)
    : rotor_(rotor), mismatch_(seam_mismatch) {
  std::mt19937_64 engine(seed * 0x9E3779B97F4A7C15ull + 12345);
  for (int w = 0; w < kWaves; ++w) {
    // Wave numbers 8, 16, 32, 64 with amplitudes halving: a cascade of scales.
    const double z = 2 * unit_random(engine) - 1, azimuth = 2 * kPi * unit_random(engine);
    const double s = std::sqrt(1 - z * z);
    const Vec3d direction(s * std::cos(azimuth), s * std::sin(azimuth), z);
    wave_k_[w] = direction * (8.0 * std::pow(2.0, w));
    Vec3d helper = std::abs(direction.z) < 0.9 ? Vec3d(0, 0, 1) : Vec3d(1, 0, 0);
    wave_a_[w] = normalize(cross3(direction, helper)) * (0.02 / std::pow(2.0, w));
    wave_phase_[w] = 2 * kPi * unit_random(engine);
    wave_speed_[w] = 2.0 + 4.0 * unit_random(engine);
  }
  circulation_ = -0.2 * (1.0 + 0.1 * (2 * unit_random(engine) - 1));
}

FlowSample TurbineField::sample(const Vec3d& x, double time, double resolution) const {
  const double resolution2 = resolution * resolution;
  const RotorGeometry& g = rotor_;
  const double r = std::sqrt(x.x * x.x + x.y * x.y);
  const double phi = std::atan2(x.y, x.x);
  const Vec3d e_r = r > 1e-12 ? Vec3d(x.x / r, x.y / r, 0) : Vec3d(1, 0, 0);
  const Vec3d e_phi(-e_r.y, e_r.x, 0);
  const Vec3d e_z(0, 0, 1);

  // Wake: deficit inside the expanding streamtube behind the rotor, and its shear layer.
  const double downstream = std::max(x.z, 0.0);
  const double wake_radius = g.tip_radius * (1 + kWakeExpansion * downstream);
  const double along = 0.5 * (1 + std::tanh(x.z / 0.15));
  const double rr = r / wake_radius;
  const double radial = std::exp(-std::pow(rr, 8));
  const double wake = along * radial;
  Vec3d u = e_z * (kFreestream * (1 - 2 * kInduction * wake));
  // d(u_z)/dr, whose curl is azimuthal vorticity.
  const double du_dr =
      2 * kInduction * kFreestream * along * radial * 8 * std::pow(rr, 7) / wake_radius;
  Vec3d vorticity = e_phi * (-du_dr);
  // Swirl behind the rotor, against its rotation.
  u += e_phi * (-0.04 * g.omega * r * wake * std::exp(-downstream / 4));
  double pressure_dip = 0;

  // Helical tip vortices: blade b's filament crosses azimuth phi at ages (delta + 2 pi n) /
  // omega, downstream by the convection speed times the age.
  const double per_turn = 2 * kPi * kConvection / g.omega;
  for (int b = 0; b < g.blade_count; ++b) {
    double delta = std::fmod(g.blade_azimuth(b, time) - phi, 2 * kPi);
    if (delta < 0) delta += 2 * kPi;
    const double z0 = kConvection * delta / g.omega;
    const int nearest = static_cast<int>(std::lround((x.z - z0) / per_turn));
    for (int n = std::max(nearest - 1, 0); n <= std::max(nearest + 1, 0); ++n) {
      const double age = (delta + 2 * kPi * n) / g.omega;
      const double zn = kConvection * age;
      const double rn = g.tip_radius * (1 + kWakeExpansion * zn);
      const double dr = r - rn, dz = x.z - zn;
      const double d2 = dr * dr + dz * dz;
      if (d2 > 16 * kVortexReach * kVortexReach) continue;
      const double core2 = std::max(kCoreRadius * kCoreRadius + kCoreGrowth * age, resolution2);
      const double gamma = circulation_ * std::exp(-age / kVortexDecay);
      const double window = std::exp(-d2 / (kVortexReach * kVortexReach));
      const double d = std::sqrt(d2);
      if (d > 1e-12) {
        const double swirl = gamma / (2 * kPi * d) * (1 - std::exp(-d2 / core2)) * window;
        u += (e_r * dz - e_z * dr) * (swirl / d);
      }
      const double core_shape = std::exp(-d2 / core2);
      vorticity += e_phi * (gamma / (kPi * core2) * core_shape);
      const double edge = gamma / (2 * kPi * std::sqrt(core2));
      pressure_dip += 0.5 * edge * edge * core_shape;
    }
  }

  // Hub vortex along the axis behind the nacelle.
  {
    const double onset = 0.5 * (1 + std::tanh((x.z - g.hub_z_max) / 0.1));
    const double strength = kHubCirculation * onset * std::exp(-downstream / 3);
    const double core2 = std::max(kHubCore * kHubCore, resolution2);
    if (r > 1e-12) u += e_phi * (strength / (2 * kPi * r) * (1 - std::exp(-r * r / core2)));
    vorticity += e_z * (strength / (kPi * core2) * std::exp(-r * r / core2));
  }

  // Small scales: travelling waves in the wake (divergence-free, amplitude perpendicular).
  for (int w = 0; w < kWaves; ++w) {
    const double arg = dot(wave_k_[w], x) - wave_speed_[w] * time + wave_phase_[w];
    // A wave the resolution cannot carry is faded out (a Gaussian filter of that width).
    const double kh = length(wave_k_[w]) * resolution;
    const double amplitude = wake * std::exp(-0.5 * kh * kh);
    u += wave_a_[w] * (amplitude * std::sin(arg));
    vorticity += cross3(wave_k_[w], wave_a_[w]) * (amplitude * std::cos(arg));
  }

  // Boundary layers: no slip relative to the moving blade or hub within a few thicknesses.
  double layer_vorticity = 0;
  const Vec3d wall_velocity = cross3(Vec3d(0, 0, g.omega), x);
  const double layer = std::max(kBoundaryLayer, resolution);
  auto apply_layer = [&](double distance) {
    if (distance > 8 * layer) return;
    const double blend = 1 - std::exp(-std::max(distance, 0.0) / layer);
    const Vec3d slip = u - wall_velocity;
    layer_vorticity += length(slip) / layer * (1 - blend);
    u = wall_velocity + slip * blend;
  };
  for (int b = 0; b < g.blade_count; ++b) {
    const double azimuth = g.blade_azimuth(b, time);
    const Vec3d b_r(std::cos(azimuth), std::sin(azimuth), 0), b_t(-b_r.y, b_r.x, 0);
    const double radius = dot(x, b_r);
    if (radius < g.root_radius - 0.1 || radius > g.tip_radius + 0.1 || std::abs(x.z) > 0.2)
      continue;
    const double span =
        std::clamp((radius - g.root_radius) / (g.tip_radius - g.root_radius), 0.0, 1.0);
    const double beta = g.twist(span), c = g.chord(span);
    const double a = 0.5 * c, bb = 0.5 * c * g.thickness_ratio;
    const double tu = dot(x, b_t), tv = x.z;
    const double su = tu * std::cos(beta) + tv * std::sin(beta);
    const double sv = -tu * std::sin(beta) + tv * std::cos(beta);
    const double q = std::sqrt((su / a) * (su / a) + (sv / bb) * (sv / bb));
    const double grad = std::sqrt(std::pow(su / (a * a), 2) + std::pow(sv / (bb * bb), 2));
    double section = q > 1e-12 && grad > 1e-12 ? (q - 1) * q / grad : 0;
    section = std::max(section, 0.0);
    const double beyond = std::max({radius - g.tip_radius, g.root_radius - radius, 0.0});
    apply_layer(std::sqrt(section * section + beyond * beyond));
  }
  if (x.z > g.hub_z_min - 0.1 && x.z < g.hub_z_max + 0.1) {
    const double beyond = std::max({x.z - g.hub_z_max, g.hub_z_min - x.z, 0.0});
    const double radial_gap = std::max(r - g.hub_radius, 0.0);
    apply_layer(std::sqrt(radial_gap * radial_gap + beyond * beyond));
  }

  FlowSample sample;
  sample.velocity = Vec3f(u);
  sample.vorticity = static_cast<float>(length(vorticity) + layer_vorticity);
  sample.pressure =
      static_cast<float>(0.5 * (kFreestream * kFreestream - dot(u, u)) - pressure_dip);
  return sample;
}

FlowSample TurbineField::sample_near_body(const Vec3d& x, double time) const {
  FlowSample s = sample(x, time);
  if (mismatch_ == 0) return s;
  const double pattern =
      std::sin(7.3 * x.x + 1.1) * std::sin(5.9 * x.y + 0.4) * std::sin(6.7 * x.z + 2.3);
  const float scale = static_cast<float>(1 + mismatch_ * pattern);
  s.velocity = s.velocity * scale;
  s.vorticity *= scale;
  s.pressure *= scale;
  return s;
}

}  // namespace hv
