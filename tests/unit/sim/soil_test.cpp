#include <gtest/gtest.h>

#include <cmath>

#include "exc/sim/arm_plant.hpp"
#include "exc/sim/soil_model.hpp"

namespace exc::sim {
namespace {

const ArmModel& rated_model() {
  static const ArmModel model(parameter_set("rated").value());
  return model;
}

TEST(SoilModel, ZeroAboveGroundAndGrowingWithDepth) {
  const SoilModel soil(SoilParameters{}, rated_model());
  const Vec2 velocity{0.5, -0.2};
  EXPECT_EQ(soil.force(Vec2{7.0, -1.0}, velocity).force_N, Vec2::Zero());
  EXPECT_EQ(soil.force(Vec2{7.0, -1.8}, velocity).force_N, Vec2::Zero());
  double previous = 0.0;
  for (int i = 1; i <= 60; ++i) {
    const double depth = 0.01 * i;
    const SoilForce f = soil.force(Vec2{7.0, -1.8 - depth}, velocity);
    EXPECT_NEAR(f.depth_m, depth, 1e-12);
    EXPECT_GT(f.magnitude_N, previous);
    previous = f.magnitude_N;
  }
  // Reece at 0.3 m: 1.2 (1800·9.81·0.09·4 + 1e4·0.3·4.5 + 2e3·0.3·4) = 27.8 kN ("tens of kN").
  EXPECT_NEAR(soil.resisting_force(0.3),
              1.2 * (1800 * 9.81 * 0.09 * 4 + 1e4 * 0.3 * 4.5 + 2e3 * 0.3 * 4), 1e-6);
  EXPECT_GT(soil.resisting_force(0.3), 1e4);
  EXPECT_LT(soil.resisting_force(0.3), 1e5);
}

TEST(SoilModel, OpposesTheTipVelocityAndPushesUp) {
  const SoilModel soil(SoilParameters{}, rated_model());
  const Vec2 velocity{0.8, 0.0};
  const SoilForce f = soil.force(Vec2{7.0, -2.1}, velocity);
  EXPECT_LT(f.force_N.x(), 0.0);
  EXPECT_NEAR(f.force_N.y(), 0.3 * f.magnitude_N, 1e-9);
  // Fast motion: the tangential part reaches the full resisting force.
  EXPECT_NEAR(-f.force_N.x(), f.magnitude_N, 0.01 * f.magnitude_N);
}

TEST(SoilModel, IsLipschitzAtZeroVelocityAndAtTheSurface) {
  const SoilModel soil(SoilParameters{}, rated_model());
  const Vec2 position{7.0, -2.0};
  const SoilForce still = soil.force(position, Vec2::Zero());
  EXPECT_NEAR(still.force_N.x(), 0.0, 1e-12);
  // Slope bound: |ΔF| / |Δv| ≤ F/ε.
  const SoilForce slow = soil.force(position, Vec2{1e-4, 0.0});
  EXPECT_LE((slow.force_N - still.force_N).norm() / 1e-4, still.magnitude_N / 0.05 * 1.0001);
  // The depth ramp starts at zero slope: tiny penetration, tiny force.
  EXPECT_LT(soil.resisting_force(1e-4), 1e-3 * soil.resisting_force(0.02));
}

TEST(SoilModel, JointTorqueIsJacobianTransposeForceAndSwitchesOff) {
  const Vec3 q{0.3, -1.6, -0.9};
  const Vec3 qd{-0.1, 0.3, 0.5};
  ASSERT_LT(rated_model().tip_position(q).y(), -1.8) << "pose must dig";
  const SoilModel soil(SoilParameters{}, rated_model());
  const SoilForce f = soil.force(q, qd);
  const Vec3 expected = rated_model().tip_jacobian(q).transpose() * f.force_N;
  EXPECT_GT(expected.norm(), 1e3);
  EXPECT_LT((soil.joint_torque(q, qd) - expected).norm(), 1e-9 * expected.norm());
  SoilParameters off;
  off.enabled = false;
  EXPECT_EQ(SoilModel(off, rated_model()).joint_torque(q, qd), Vec3::Zero());
  SoilParameters doubled;
  doubled.scale = 2.0;
  EXPECT_NEAR(SoilModel(doubled, rated_model()).force(q, qd).magnitude_N, 2.0 * f.magnitude_N,
              1e-9 * f.magnitude_N);
}

TEST(SoilModel, PlantStaysBoundedWhileDigging) {
  // Push the bucket into the soil with a constant torque: RK4 with 0.1 ms substeps stays stable and
  // the soil slows the tip.
  const ArmParameters p = parameter_set("rated-payload").value();
  ArmPlant plant(p, SoilParameters{});
  const Vec3 q{0.3, -1.6, -0.9};
  plant.set_state(ArmState{q, Vec3::Zero()});
  const Vec3 torque = plant.model().gravity(q) + Vec3{-2.0e4, 3.0e4, 1.0e4};
  double max_speed = 0.0;
  for (int i = 0; i < 3000; ++i) {
    ASSERT_TRUE(plant.step(torque, 1e-3));
    ASSERT_TRUE(plant.state().velocity_rad_s.allFinite());
    max_speed = std::max(max_speed, plant.state().velocity_rad_s.norm());
  }
  EXPECT_LT(max_speed, 5.0);
  EXPECT_GT(plant.soil_force().magnitude_N, 0.0);
}

}  // namespace
}  // namespace exc::sim
