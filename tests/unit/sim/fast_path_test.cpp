// The fast right-hand-side path (ArmTrig overloads, Christoffel closed form C·θ̇, unrolled LDLᵀ
// solve, shared soil kinematics) against independent references: the Christoffel matrix of
// ArmModel::coriolis, Eigen's LLT, direct trigonometry and the SoilModel's own force().
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Cholesky>

#include "exc/sim/arm_model.hpp"
#include "exc/sim/arm_plant.hpp"
#include "exc/sim/soil_model.hpp"

namespace exc::sim {
namespace {

class FastPath : public ::testing::TestWithParam<std::string_view> {};

Vec3 random_position(std::mt19937& rng, const ArmParameters& p) {
  // Joint ranges plus a margin so end stops and the soil are exercised too.
  const auto draw = [&rng](const LinkParameters& l) {
    std::uniform_real_distribution<double> d(l.min_position_rad - 0.2, l.max_position_rad + 0.2);
    return d(rng);
  };
  return Vec3{draw(p.boom), draw(p.stick), draw(p.bucket)};
}

Vec3 random_vector(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> d(-scale, scale);
  return Vec3{d(rng), d(rng), d(rng)};
}

TEST_P(FastPath, TrigMatchesDirectSinesAndCosines) {
  std::mt19937 rng(7);
  const ArmParameters p = parameter_set(GetParam()).value();
  for (int n = 0; n < 1000; ++n) {
    const Vec3 q = random_position(rng, p);
    const ArmTrig t = ArmModel::trig(q);
    // The relative angles come from differences of the absolute ones (|φ| < 5 rad, ulp 8.9e-16),
    // so agreement is to a few ulp of φ, not of θ.
    constexpr double kTol = 4e-15;
    EXPECT_NEAR(t.sin_stick, std::sin(q[1]), kTol);
    EXPECT_NEAR(t.cos_stick, std::cos(q[1]), kTol);
    EXPECT_NEAR(t.sin_bucket, std::sin(q[2]), kTol);
    EXPECT_NEAR(t.cos_bucket, std::cos(q[2]), kTol);
    EXPECT_NEAR(t.sin_stick_bucket, std::sin(q[1] + q[2]), kTol);
    EXPECT_NEAR(t.cos_stick_bucket, std::cos(q[1] + q[2]), kTol);
    EXPECT_DOUBLE_EQ(t.sin_phi[2], std::sin(q[0] + q[1] + q[2]));
  }
}

TEST_P(FastPath, ShiftedTrigMatchesExactTrigAndFallsBackForLargeShifts) {
  std::mt19937 rng(23);
  const ArmParameters p = parameter_set(GetParam()).value();
  double worst = 0.0;
  for (int n = 0; n < 1000; ++n) {
    const Vec3 base = random_position(rng, p);
    // Shifts up to the Taylor bound (per link angle) and beyond it (fallback path).
    const Vec3 delta = random_vector(rng, n % 2 == 0 ? 0.003 : 0.5);
    const Vec3 q = base + delta;
    const ArmTrig shifted = ArmModel::trig_shifted(ArmModel::trig(base), q, delta);
    const ArmTrig exact = ArmModel::trig(q);
    for (std::size_t i = 0; i < 3; ++i) {
      worst = std::max(worst, std::abs(shifted.sin_phi[i] - exact.sin_phi[i]));
      worst = std::max(worst, std::abs(shifted.cos_phi[i] - exact.cos_phi[i]));
    }
    worst = std::max(worst, std::abs(shifted.sin_stick_bucket - exact.sin_stick_bucket));
    worst = std::max(worst, std::abs(shifted.cos_bucket - exact.cos_bucket));
  }
  // A few ulp of values ≤ 1, plus the rounding of q = base + δ (|q| < 5 rad).
  EXPECT_LT(worst, 4e-15);
}

TEST_P(FastPath, CoriolisTorqueEqualsChristoffelMatrixTimesVelocity) {
  std::mt19937 rng(11);
  const ArmModel model(parameter_set(GetParam()).value());
  double worst = 0.0;
  for (int n = 0; n < 1000; ++n) {
    const Vec3 q = random_position(rng, model.parameters());
    const Vec3 qd = random_vector(rng, 2.0);
    const Vec3 reference = model.coriolis(q, qd) * qd;
    const Vec3 fast = model.coriolis_torque(ArmModel::trig(q), qd);
    const double scale = model.inertia(q).norm() * qd.squaredNorm() + 1e-12;
    worst = std::max(worst, (fast - reference).norm() / scale);
  }
  EXPECT_LT(worst, 1e-13);
}

TEST_P(FastPath, UnrolledSolveMatchesLltAndInverseDynamics) {
  std::mt19937 rng(13);
  const ArmModel model(parameter_set(GetParam()).value());
  for (int n = 0; n < 1000; ++n) {
    const Vec3 q = random_position(rng, model.parameters());
    const Vec3 qd = random_vector(rng, 1.0);
    const Vec3 b = random_vector(rng, 1.0e5);
    const Mat3 d = model.inertia(q);
    const Vec3 reference = Eigen::LLT<Mat3>(d).solve(b);
    const Vec3 fast = ArmModel::solve_spd(d, b);
    ASSERT_LE((fast - reference).norm(), 1e-12 * (reference.norm() + 1.0));
    ASSERT_LE((d * fast - b).norm(), 1e-10 * b.norm());
    // Forward then inverse dynamics return the applied torque.
    const Vec3 tau = random_vector(rng, 1.0e5);
    const Vec3 qdd = model.forward_dynamics(q, qd, tau, Vec3::Zero());
    ASSERT_LE((model.inverse_dynamics(q, qd, qdd) - tau).norm(), 1e-9 * (tau.norm() + 1.0));
  }
}

TEST_P(FastPath, PlantAccelerationMatchesTermByTermReference) {
  std::mt19937 rng(17);
  const ArmParameters p = parameter_set(GetParam()).value();
  const ArmPlant plant(p, SoilParameters{});
  const ArmModel& model = plant.model();
  const SoilModel& soil = plant.soil();
  int in_soil = 0;
  for (int n = 0; n < 2000; ++n) {
    const Vec3 q = random_position(rng, p);
    const Vec3 qd = random_vector(rng, 1.0);
    const Vec3 tau = random_vector(rng, 1.0e5);
    // Reference built from the matrix forms and the soil's own force().
    const Mat23 j = model.tip_jacobian(q);
    const SoilForce f = soil.force(model.tip_position(q), j * qd);
    in_soil += f.magnitude_N > 0.0 ? 1 : 0;
    const Vec3 external = j.transpose() * f.force_N + model.end_stop_torque(q, qd);
    const Vec3 rhs =
        tau + external - model.coriolis(q, qd) * qd - model.gravity(q) - model.friction(qd);
    const Vec3 reference = Eigen::LLT<Mat3>(model.inertia(q)).solve(rhs);
    const Vec3 fast = plant.acceleration(q, qd, tau);
    ASSERT_LE((fast - reference).norm(), 1e-9 * (reference.norm() + 1.0)) << "sample " << n;
  }
  EXPECT_GT(in_soil, 100);  // the soil branch was exercised
}

TEST_P(FastPath, PlantStepMatchesPlainRk4WithExactTrig) {
  // Reference RK4 with plant.acceleration() (exact trig at every stage) over 200 ms of a digging
  // motion; the plant's step() shares and shifts the trigonometry instead.
  const ArmParameters p = parameter_set(GetParam()).value();
  ArmPlant plant(p, SoilParameters{});
  const ArmState start{Vec3{0.3, -1.6, -0.9}, Vec3{0.1, 0.2, -0.3}};
  plant.set_state(start);
  Vec3 q = start.position_rad;
  Vec3 v = start.velocity_rad_s;
  const Vec3 torque = plant.model().gravity(q) + Vec3{2.0e4, -1.0e4, 3.0e3};
  const double h = 0.5e-3;
  for (int n = 0; n < 200; ++n) {
    ASSERT_TRUE(plant.step(torque, 1e-3));
    for (int sub = 0; sub < 10; ++sub) {  // default max_substep_s = 1e-4
      const double hs = h / 5.0;
      const Vec3 k1v = plant.acceleration(q, v, torque);
      const Vec3 k1q = v;
      const Vec3 k2q = v + 0.5 * hs * k1v;
      const Vec3 k2v = plant.acceleration(q + 0.5 * hs * k1q, k2q, torque);
      const Vec3 k3q = v + 0.5 * hs * k2v;
      const Vec3 k3v = plant.acceleration(q + 0.5 * hs * k2q, k3q, torque);
      const Vec3 k4q = v + hs * k3v;
      const Vec3 k4v = plant.acceleration(q + hs * k3q, k4q, torque);
      q += (hs / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
      v += (hs / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
  }
  EXPECT_LE((plant.state().position_rad - q).norm(), 1e-11);
  EXPECT_LE((plant.state().velocity_rad_s - v).norm(), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Sets, FastPath,
                         ::testing::Values("rated", "rated-payload", "changed-payload"),
                         [](const auto& param_info) {
                           std::string name(param_info.param);
                           for (char& c : name) {
                             c = c == '-' ? '_' : c;
                           }
                           return name;
                         });

}  // namespace
}  // namespace exc::sim
