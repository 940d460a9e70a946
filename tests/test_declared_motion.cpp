// A rigid motion the input declares (CGNS RigidGridMotion, handed through the HybridStep) is
// stored as declared, relative to step 0's motion, instead of a least-squares fit; points that
// do not follow it fall back to the fit or to explicit positions.
#include <cmath>

#include <catch2/catch.hpp>

#include "cgns_fixture.h"
#include "preprocess/preprocess.h"
#include "store/store_delta.h"

using namespace hv;

namespace {

DeclaredMotion rotation_z(double angle, Vec3d translation) {
  DeclaredMotion m;
  const double c = std::cos(angle), s = std::sin(angle);
  m.rotation = {c, -s, 0, s, c, 0, 0, 0, 1};
  m.translation = {translation.x, translation.y, translation.z};
  m.reference = "file:/Base/Zone/GridCoordinates";
  return m;
}

HybridStep moved_step(const NearBodyBlock& reference, const DeclaredMotion& motion, bool declare) {
  HybridStep step;
  NearBodyBlock block = reference;
  const auto& r = motion.rotation;
  const auto& t = motion.translation;
  for (Vec3d& p : block.points) {
    const Vec3d q = p;
    p = {r[0] * q.x + r[1] * q.y + r[2] * q.z + t[0], r[3] * q.x + r[4] * q.y + r[5] * q.z + t[1],
         r[6] * q.x + r[7] * q.y + r[8] * q.z + t[2]};
  }
  DataArray values{"p", Association::point, 1, {}};
  for (const Vec3d& p : block.points) values.values.push_back(float(p.x + 2 * p.y));
  block.arrays = {values};
  if (declare) block.motion = motion;
  step.blocks.push_back(block);
  return step;
}

StepSettings settings() {
  StepSettings s;
  PreprocessVariable v;
  v.name = "p";
  v.in_blocks = true;
  s.variables = {v};
  return s;
}

}  // namespace

TEST_CASE("relative_motion composes the step's declared motion with the inverse of the base's",
          "[declared_motion]") {
  const DeclaredMotion base = rotation_z(0.3, {1, 2, 3}), step = rotation_z(0.8, {-1, 0.5, 2});
  const RigidTransform rel = relative_motion(base, step);
  // rel(base(r)) == step(r) for any r.
  const Vec3d r{0.7, -1.3, 2.1};
  auto apply = [](const std::array<double, 9>& m, const std::array<double, 3>& t, Vec3d p) {
    return Vec3d{m[0] * p.x + m[1] * p.y + m[2] * p.z + t[0],
                 m[3] * p.x + m[4] * p.y + m[5] * p.z + t[1],
                 m[6] * p.x + m[7] * p.y + m[8] * p.z + t[2]};
  };
  const Vec3d via_base =
      apply(rel.rotation, rel.translation, apply(base.rotation, base.translation, r));
  const Vec3d direct = apply(step.rotation, step.translation, r);
  CHECK(length(via_base - direct) < 1e-14);
  CHECK(rel.rotation[0] == Approx(std::cos(0.5)).margin(1e-15));
}

TEST_CASE("a declared rigid motion becomes the stored transform as declared", "[declared_motion]") {
  const NearBodyBlock reference = test::lattice_block("z", {0, 0, 0}, {2, 1, 1}, 4, 2, 2).block;
  const DeclaredMotion m0 = rotation_z(0.2, {0.1, 0, 0}), m1 = rotation_z(0.9, {0.3, -0.2, 0.4});
  const StepSettings s = settings();
  const StepProduct base = preprocess_step(moved_step(reference, m0, true), s, nullptr, "step 0");
  const RigidTransform expected = relative_motion(m0, m1);

  SECTION("declared on both: the transform is exactly the declared one") {
    const StepProduct p = preprocess_step(moved_step(reference, m1, true), s, &base, "step 1");
    REQUIRE(p.blocks[0].position_mode == PositionMode::rigid);
    CHECK(p.blocks[0].transform.rotation == expected.rotation);
    CHECK(p.blocks[0].transform.translation == expected.translation);
  }
  SECTION("not declared: the fit finds nearly the same motion, but not bit for bit") {
    const StepProduct p = preprocess_step(moved_step(reference, m1, false), s, &base, "step 1");
    REQUIRE(p.blocks[0].position_mode == PositionMode::rigid);
    for (int i = 0; i < 9; ++i)
      CHECK(p.blocks[0].transform.rotation[size_t(i)] ==
            Approx(expected.rotation[size_t(i)]).margin(1e-5));
  }
  SECTION("points that do not follow the declared motion are not given it") {
    HybridStep deformed = moved_step(reference, m1, true);
    for (size_t i = 0; i < deformed.blocks[0].points.size(); ++i)
      deformed.blocks[0].points[i].z += 0.01 * double(i % 3);
    const StepProduct p = preprocess_step(deformed, s, &base, "step 1");
    CHECK(p.blocks[0].position_mode == PositionMode::explicit_positions);
  }
}
