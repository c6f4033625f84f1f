// The spacecraft simulator of `fogrig orbit-sim` (sim/orbital/orbital_spacecraft.hpp): rigid-body
// conservation laws and the attitude controller with flexible modes.
#include "sim/orbital/orbital_spacecraft.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace fogrig::sim::orbital {
namespace {

TEST(OrbitalSpacecraft, RigidBodyConservesMomentumAndEnergy) {
  SpacecraftParams p;
  p.inertia_kgm2 = Vec3(300.0, 350.0, 400.0).asDiagonal();
  const Spacecraft sc(p);
  SpacecraftState s = sc.initial_state(Quat::Identity());
  s.omega_B = Vec3(0.02, -0.01, 0.015);
  const Vec3 h0 = s.q_I_B * (p.inertia_kgm2 * s.omega_B);
  const double e0 = s.omega_B.dot(p.inertia_kgm2 * s.omega_B);
  for (int i = 0; i < 20000; ++i) sc.step(s, Vec3::Zero(), 0.01);
  const Vec3 h1 = s.q_I_B * (p.inertia_kgm2 * s.omega_B);
  EXPECT_LT((h1 - h0).norm(), 1e-9 * h0.norm());
  EXPECT_NEAR(s.omega_B.dot(p.inertia_kgm2 * s.omega_B), e0, 1e-9 * e0);
}

TEST(OrbitalSpacecraft, ControllerFollowsSlewWithFlexModes) {
  const SpacecraftParams p = SpacecraftParams::typical();
  const Spacecraft sc(p);
  const Vec3 u = Vec3(1.0, -1.0, 0.5).normalized();
  const ManoeuvreProfile prof(Quat::Identity(),
                              {{ManoeuvreSegment::Kind::hold, "hold", 10.0, Vec3::UnitX(), 0, 0, 0},
                               {ManoeuvreSegment::Kind::slew, "slew", 0, u, 1.0, 0.02, 0.001},
                               {ManoeuvreSegment::Kind::hold, "hold", 100.0, Vec3::UnitX(), 0, 0, 0}});
  SpacecraftState s = sc.initial_state(Quat::Identity());
  const AttitudeController ctrl;
  double max_track = 0.0;
  const double dt = 0.01;
  for (double t = 0.0; t < prof.duration_s(); t += dt) {
    const Reference ref = prof.at(t);
    sc.step(s, ctrl.torque(p, s, ref), dt);
    max_track = std::max(max_track, core::quat_log(prof.at(t + dt).q_I_R.conjugate() * s.q_I_B).norm());
  }
  EXPECT_LT(max_track, 2e-3);  // rad, while slewing at 0.02 rad/s
  EXPECT_LT(core::quat_log(core::quat_exp(u * 1.0).conjugate() * s.q_I_B).norm(), 2e-5);
  SpacecraftParams bad;
  bad.modes = {{0.5, 0.01, Vec3(2.0, 0.0, 0.0)}};  // hub inertia 1 − 4 < 0
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::sim::orbital
