// Independent check of D, C·θ̇ and G against Orocos KDL (recursive rigid-body algorithms) at
// random states. The KDL chain is built from the raw link parameters; the payload is added with
// KDL's own RigidBodyInertia arithmetic, not with our bucket_with_payload().
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>

#include "exc/sim/arm_model.hpp"
#include "test_support.hpp"

namespace exc::sim {
namespace {

KDL::RigidBodyInertia planar_body(double mass, double distance, double angle, double izz) {
  return KDL::RigidBodyInertia(
      mass, KDL::Vector(distance * std::cos(angle), distance * std::sin(angle), 0.0),
      KDL::RotationalInertia(izz, izz, izz, 0.0, 0.0, 0.0));
}

// Each link: a revolute z joint whose segment carries the link inertia in the joint frame
// (identity tip), then a fixed segment to the next pin. This sidesteps any ambiguity about the
// frame KDL expresses a segment's inertia in.
KDL::Chain make_chain(const ArmParameters& p) {
  KDL::Chain chain;
  for (std::size_t i = 0; i < 3; ++i) {
    const LinkParameters& link = p.link(i);
    KDL::RigidBodyInertia body =
        planar_body(link.mass_kg, link.com_distance_m, link.com_angle_rad, link.inertia_kg_m2);
    if (i == 2 && p.payload.mass_kg > 0.0) {
      body = body + planar_body(p.payload.mass_kg, p.payload.distance_m, p.payload.angle_rad, 0.0);
    }
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), KDL::Frame::Identity(), body));
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None),
                                  KDL::Frame(KDL::Vector(link.length_m, 0.0, 0.0))));
  }
  return chain;
}

struct Worst {
  double inertia = 0.0;
  double coriolis = 0.0;
  double gravity = 0.0;
};

Worst compare(const ArmParameters& p, int samples, unsigned seed) {
  const ArmModel model(p);
  const KDL::Chain chain = make_chain(p);
  KDL::ChainDynParam dyn(chain, KDL::Vector(0.0, -p.gravity_m_s2, 0.0));
  std::mt19937_64 rng(seed);
  KDL::JntArray q(3);
  KDL::JntArray qd(3);
  KDL::JntArray coriolis(3);
  KDL::JntArray gravity(3);
  KDL::JntSpaceInertiaMatrix mass(3);
  Worst worst;
  for (int n = 0; n < samples; ++n) {
    const Vec3 qv = test::random_position(rng, p);
    const Vec3 qdv = test::random_velocity(rng, 2.0);
    for (unsigned i = 0; i < 3; ++i) {
      q(i) = qv[i];
      qd(i) = qdv[i];
    }
    EXPECT_EQ(dyn.JntToMass(q, mass), 0);
    EXPECT_EQ(dyn.JntToCoriolis(q, qd, coriolis), 0);
    EXPECT_EQ(dyn.JntToGravity(q, gravity), 0);
    const Mat3 d_kdl = mass.data;
    const Vec3 c_kdl = coriolis.data;
    const Vec3 g_kdl = gravity.data;
    const Mat3 d = model.inertia(qv);
    const Vec3 c = model.coriolis(qv, qdv) * qdv;
    const Vec3 g = model.gravity(qv);
    worst.inertia = std::max(worst.inertia, (d - d_kdl).norm() / d_kdl.norm());
    // C·θ̇ can pass near zero: scale by the size of its terms, |Ḋ| |θ̇|.
    const auto p_der = model.inertia_derivatives(qv);
    const double c_scale = (p_der[1].norm() + p_der[2].norm()) * qdv.squaredNorm();
    worst.coriolis = std::max(worst.coriolis, (c - c_kdl).norm() / c_scale);
    worst.gravity = std::max(worst.gravity, (g - g_kdl).norm() / g_kdl.norm());
  }
  return worst;
}

class AgainstKdl : public ::testing::TestWithParam<std::string_view> {};

TEST_P(AgainstKdl, InertiaCoriolisAndGravityAgreeAt1000RandomStates) {
  ArmParameters p = parameter_set(GetParam()).value();
  const Worst worst = compare(p, 1000, 42);
  EXPECT_LT(worst.inertia, 1e-9);
  EXPECT_LT(worst.coriolis, 1e-9);
  EXPECT_LT(worst.gravity, 1e-9);
  std::printf("[evidence] %s vs KDL: D %.2g, C*qd %.2g, G %.2g (worst relative, 1000 states)\n",
              std::string(GetParam()).c_str(), worst.inertia, worst.coriolis, worst.gravity);
}

INSTANTIATE_TEST_SUITE_P(Sets, AgainstKdl,
                         ::testing::ValuesIn(parameter_set_names().begin(),
                                             parameter_set_names().end()),
                         [](const auto& param_info) {
                           std::string name(param_info.param);
                           for (char& c : name) {
                             c = c == '-' ? '_' : c;
                           }
                           return name;
                         });

TEST(AgainstKdlNonZeroAlphas, AgreesWithCentreOfMassOffsetsAndAnOffsetPayload) {
  ArmParameters p = parameter_set("rated-payload").value();
  p.boom.com_angle_rad = 0.15;
  p.stick.com_angle_rad = -0.3;
  p.bucket.com_angle_rad = 0.4;
  p.payload.angle_rad = 0.25;
  const Worst worst = compare(p, 1000, 43);
  EXPECT_LT(worst.inertia, 1e-9);
  EXPECT_LT(worst.coriolis, 1e-9);
  EXPECT_LT(worst.gravity, 1e-9);
}

TEST(AgainstKdlNonZeroAlphas, DetectsAWrongParameter) {
  // The comparison can fail: a 1 % heavier stick in the model only.
  ArmParameters p = parameter_set("rated").value();
  const KDL::Chain chain = make_chain(p);
  KDL::ChainDynParam dyn(chain, KDL::Vector(0.0, -p.gravity_m_s2, 0.0));
  p.stick.mass_kg *= 1.01;
  const ArmModel model(p);
  KDL::JntArray q(3);
  q(0) = 0.2;
  q(1) = -1.2;
  q(2) = -0.5;
  KDL::JntArray gravity(3);
  ASSERT_EQ(dyn.JntToGravity(q, gravity), 0);
  const Vec3 g_kdl = gravity.data;
  EXPECT_GT((model.gravity(Vec3{0.2, -1.2, -0.5}) - g_kdl).norm() / g_kdl.norm(), 1e-4);
}

}  // namespace
}  // namespace exc::sim
