// The drift observer: gains from the settling time, sign convention (it converges), and the
// predicted steady-state noise.
#include "procedures/pipelines/orbital_observer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "procedures/pipelines/orbital_fog_axes.hpp"

namespace fogrig::pipelines::orbital {
namespace {

TEST(OrbitalObserver, GainsFromSettlingTime) {
  const auto g = ObserverGains::from_settling(100.0, 0.7);
  EXPECT_NEAR(g.omega_n, 4.0 / 70.0, 1e-12);
  EXPECT_NEAR(g.K_B, 4.0 * 0.7 * g.omega_n, 1e-12);
  EXPECT_NEAR(g.K_U, 2.0 * g.omega_n * g.omega_n, 1e-12);
  EXPECT_NEAR(g.settling_s(), 100.0, 1e-9);
  EXPECT_THROW(ObserverGains::from_settling(0.0, 0.7), std::invalid_argument);
  EXPECT_THROW(ObserverGains::from_settling(10.0, -1.0), std::invalid_argument);
}

// Noise-free: a rotating body, a constant drift; the estimate must settle to the drift within
// about the design settling time and the attitude error must vanish.
TEST(OrbitalObserver, ConvergesToDriftWithinSettlingTime) {
  const double settle = 60.0;
  const auto g = ObserverGains::from_settling(settle, 0.8);
  const Vec3 drift(1e-4, 2e-4, -1.5e-4);
  const Vec3 w(0.001, -0.0005, 0.0008);
  Quat q_true = core::quat_exp(Vec3(0.3, -0.2, 0.1));
  DriftObserver obs(g, q_true);
  const double dt = 0.005;
  double err_at_settle = -1.0;
  for (int i = 1; i <= static_cast<int>(3 * settle / dt); ++i) {
    q_true = core::integrate_body_rate(q_true, w, dt);
    obs.propagate(w + drift, dt);
    if (i % 40 == 0) obs.correct(q_true, 0.2);
    if (i == static_cast<int>(1.5 * settle / dt)) err_at_settle = (obs.drift() - drift).norm();
  }
  EXPECT_LT(err_at_settle, 0.05 * drift.norm());
  EXPECT_LT((obs.drift() - drift).norm(), 1e-4 * drift.norm());
  EXPECT_LT(core::quat_log(q_true.conjugate() * obs.attitude()).norm(), 1e-7);
}

// The opposite sign of the drift update (K_U < 0) diverges: the sign convention matters.
TEST(OrbitalObserver, OppositeDriftSignDiverges) {
  ObserverGains g = ObserverGains::from_settling(60.0, 0.8);
  g.K_U = -g.K_U;
  const Vec3 drift(1e-4, 0.0, 0.0);
  DriftObserver obs(g, Quat::Identity());
  for (int i = 1; i <= 40000; ++i) {
    obs.propagate(drift, 0.005);
    if (i % 40 == 0) obs.correct(Quat::Identity(), 0.2);
  }
  EXPECT_GT((obs.drift() - drift).norm(), 10.0 * drift.norm());
}

// With the drift state frozen only the proportional path acts: a constant steady error.
TEST(OrbitalObserver, FrozenDriftLeavesAttitudeTracking) {
  const auto g = ObserverGains::from_settling(60.0, 0.8);
  const Vec3 drift(1e-4, 0.0, 0.0);
  Quat q_true = Quat::Identity();
  DriftObserver obs(g, q_true);
  for (int i = 1; i <= 20000; ++i) {
    obs.propagate(drift, 0.005);
    if (i % 40 == 0) obs.correct(q_true, 0.2, false);
  }
  EXPECT_EQ(obs.drift().norm(), 0.0);
  // Proportional correction only: steady error = drift / (K_B/2).
  const double e = core::quat_log(q_true.conjugate() * obs.attitude()).norm();
  EXPECT_NEAR(e, drift.norm() / (0.5 * g.K_B), 0.05 * drift.norm() / (0.5 * g.K_B));
}

TEST(OrbitalObserver, PredictedNoiseMatchesMonteCarlo) {
  const auto g = ObserverGains::from_settling(120.0, 0.7);
  const double N = 1.3e-6, sig = 2.4e-5, f = 5.0, dt = 0.005;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nd;
  DriftObserver obs(g, Quat::Identity());
  double ss = 0.0;
  int cnt = 0;
  for (int i = 1; i <= 400000; ++i) {
    const Vec3 n(nd(rng), nd(rng), nd(rng));
    obs.propagate(n * (N / std::sqrt(dt)), dt);
    if (i % 40 == 0) {
      const Vec3 v(nd(rng), nd(rng), nd(rng));
      obs.correct(core::quat_exp(v * sig), 1.0 / f);
    }
    if (i > 100000) {
      ss += obs.drift().squaredNorm();
      cnt += 3;
    }
  }
  const double mc = std::sqrt(ss / cnt);
  const double pred = predicted_drift_sigma(g, N, sig, f);
  EXPECT_NEAR(mc, pred, 0.25 * pred) << "monte carlo " << mc << " predicted " << pred;
}

}  // namespace
}  // namespace fogrig::pipelines::orbital
