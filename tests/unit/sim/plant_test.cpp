#include <gtest/gtest.h>

#include <cmath>

#include "exc/sim/arm_plant.hpp"
#include "exc/test/allocation_counter.hpp"

namespace exc::sim {
namespace {

TEST(ArmPlant, StepIsAllocationFree) {
  ArmPlant plant(parameter_set("rated-payload").value(), SoilParameters{});
  plant.set_state(ArmState{Vec3{0.3, -1.6, -0.9}, Vec3{0.1, 0.2, -0.3}});  // digging pose
  const exc::test::AllocationGuard guard;
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(plant.step(Vec3{1.0e5, 2.0e4, 5.0e3}, 1e-3));
  }
  EXPECT_EQ(guard.allocations(), 0U);
  EXPECT_GT(plant.soil_force().magnitude_N, 0.0);  // the soil path ran
}

TEST(ArmPlant, RejectsBadStepsAndKeepsTheState) {
  ArmPlant plant(parameter_set("rated").value(), SoilParameters{});
  const ArmState start{Vec3{0.1, -1.5, -1.0}, Vec3::Zero()};
  plant.set_state(start);
  EXPECT_FALSE(plant.step(Vec3::Zero(), 0.0));
  EXPECT_FALSE(plant.step(Vec3::Zero(), -1e-3));
  EXPECT_FALSE(plant.step(Vec3::Zero(), std::nan("")));
  EXPECT_FALSE(plant.step(Vec3{std::nan(""), 0.0, 0.0}, 1e-3));
  EXPECT_FALSE(plant.step(Vec3::Zero(), 1e6));  // too many substeps
  EXPECT_EQ(plant.state().position_rad, start.position_rad);
  EXPECT_EQ(plant.time_s(), 0.0);
  EXPECT_TRUE(plant.step(Vec3::Zero(), 1e-3));
  EXPECT_NEAR(plant.time_s(), 1e-3, 1e-15);
}

TEST(ArmPlant, SubstepsConvergeAtFourthOrder) {
  const ArmParameters p = parameter_set("rated-payload").value();
  const ArmState start{Vec3{0.4, -1.2, -0.8}, Vec3{0.3, -0.5, 0.8}};
  const auto run = [&](double substep) {
    PlantOptions options;
    options.max_substep_s = substep;
    SoilParameters soil;
    soil.enabled = false;
    ArmPlant plant(p, soil, options);
    plant.set_state(start);
    for (int i = 0; i < 500; ++i) {
      plant.step(Vec3{1.0e5, 1.0e4, 1.0e3}, 1e-3);
    }
    return plant.state().position_rad;
  };
  const Vec3 coarse = run(1e-3);
  const Vec3 medium = run(5e-4);
  const Vec3 fine = run(2.5e-4);
  const double ratio = (coarse - medium).norm() / (medium - fine).norm();
  EXPECT_GT(ratio, 12.0);  // 16 for exact fourth order
  EXPECT_LT(ratio, 20.0);
}

TEST(ArmPlant, EndStopHoldsAJointDrivenIntoItsLimit) {
  const ArmParameters p = parameter_set("rated").value();
  SoilParameters soil;
  soil.enabled = false;
  ArmPlant plant(p, soil);
  const Vec3 q{0.0, -1.5, p.bucket.max_position_rad - 0.05};
  plant.set_state(ArmState{q, Vec3::Zero()});
  // Gravity hold plus 2e4 N m on the bucket: it runs into its upper stop and settles.
  for (int i = 0; i < 3000; ++i) {
    const Vec3 torque = plant.model().gravity(plant.state().position_rad) + Vec3{0.0, 0.0, 2.0e4};
    ASSERT_TRUE(plant.step(torque, 1e-3));
  }
  const double penetration = plant.state().position_rad[2] - p.bucket.max_position_rad;
  EXPECT_GT(penetration, 0.0);
  EXPECT_NEAR(penetration, 2.0e4 / 2.0e7, 2e-4);
  EXPECT_LT(std::abs(plant.state().velocity_rad_s[2]), 1e-3);
  EXPECT_LT(plant.end_stop_torque()[2], -1.0e4);
}

TEST(ArmPlant, DisturbanceTorqueActsLikeAnInput) {
  SoilParameters soil;
  soil.enabled = false;
  const ArmParameters p = parameter_set("rated").value();
  ArmPlant a(p, soil);
  ArmPlant b(p, soil);
  const ArmState start{Vec3{0.1, -1.5, -1.0}, Vec3::Zero()};
  a.set_state(start);
  b.set_state(start);
  b.set_disturbance_torque(Vec3{1e4, 0.0, 0.0});
  for (int i = 0; i < 100; ++i) {
    a.step(Vec3{1e4, 0.0, 0.0}, 1e-3);
    b.step(Vec3::Zero(), 1e-3);
  }
  EXPECT_LT((a.state().position_rad - b.state().position_rad).norm(), 1e-12);
}

}  // namespace
}  // namespace exc::sim
