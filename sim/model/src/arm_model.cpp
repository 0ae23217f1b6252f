#include "exc/sim/arm_model.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace exc::sim {
namespace {

// C¹ ramp 0 → 1 over x ∈ [0, 1].
double smoothstep(double x) noexcept {
  const double t = std::clamp(x, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

}  // namespace

LinkInertia bucket_with_payload(const LinkParameters& bucket,
                                const PayloadParameters& payload) noexcept {
  const double m_bucket = bucket.mass_kg;
  const double m_load = payload.mass_kg;
  const double m_total = m_bucket + m_load;
  const Vec2 p_bucket{bucket.com_distance_m * std::cos(bucket.com_angle_rad),
                      bucket.com_distance_m * std::sin(bucket.com_angle_rad)};
  const Vec2 p_load{payload.distance_m * std::cos(payload.angle_rad),
                    payload.distance_m * std::sin(payload.angle_rad)};
  LinkInertia out;
  out.mass_kg = m_total;
  if (m_load <= 0.0 || m_total <= 0.0) {
    out.com_distance_m = bucket.com_distance_m;
    out.com_angle_rad = bucket.com_angle_rad;
    out.inertia_kg_m2 = bucket.inertia_kg_m2;
    out.mass_kg = m_bucket;
    return out;
  }
  const Vec2 com = (m_bucket * p_bucket + m_load * p_load) / m_total;
  out.com_distance_m = com.norm();
  out.com_angle_rad = std::atan2(com.y(), com.x());
  // Parallel-axis theorem about the composite centre of mass; the payload is a point mass.
  out.inertia_kg_m2 = bucket.inertia_kg_m2 + m_bucket * (p_bucket - com).squaredNorm() +
                      m_load * (p_load - com).squaredNorm();
  return out;
}

ArmModel::ArmModel(const ArmParameters& parameters) noexcept : parameters_(parameters) {
  const auto to_inertia = [](const LinkParameters& link) {
    return LinkInertia{link.mass_kg, link.com_distance_m, link.com_angle_rad, link.inertia_kg_m2};
  };
  links_[0] = to_inertia(parameters.boom);
  links_[1] = to_inertia(parameters.stick);
  links_[2] = bucket_with_payload(parameters.bucket, parameters.payload);
  const double a2 = parameters.boom.length_m;
  const double a3 = parameters.stick.length_m;
  const auto& [m0, r0, al0, i0] = links_[0];
  const auto& [m1, r1, al1, i1] = links_[1];
  const auto& [m2, r2, al2, i2] = links_[2];
  static_cast<void>(al0);
  static_cast<void>(al1);
  static_cast<void>(al2);
  // Diagonal of the inertia matrix in absolute angles φ = Jθ (constant for a planar chain).
  d00_ = i0 + m0 * r0 * r0 + (m1 + m2) * a2 * a2;
  d11_ = i1 + m1 * r1 * r1 + m2 * a3 * a3;
  d22_ = i2 + m2 * r2 * r2;
}

// The absolute-angle inertia matrix has constant diagonal and off-diagonals
//   u = Dφ01(θ3), v = Dφ02(θ3 + θ4), w = Dφ12(θ4);
// D(θ) = Jᵀ Dφ J with J the lower-triangular matrix of ones.
Mat3 ArmModel::inertia(const Vec3& q) const noexcept {
  const double a2 = parameters_.boom.length_m;
  const double a3 = parameters_.stick.length_m;
  const LinkInertia& st = links_[1];
  const LinkInertia& bu = links_[2];
  const double u = a2 * (st.mass_kg * st.com_distance_m * std::cos(q[1] + st.com_angle_rad) +
                         bu.mass_kg * a3 * std::cos(q[1]));
  const double v = a2 * bu.mass_kg * bu.com_distance_m * std::cos(q[1] + q[2] + bu.com_angle_rad);
  const double w = a3 * bu.mass_kg * bu.com_distance_m * std::cos(q[2] + bu.com_angle_rad);
  Mat3 d;
  d(2, 2) = d22_;
  d(1, 2) = d22_ + w;
  d(0, 2) = d22_ + w + v;
  d(1, 1) = d11_ + d22_ + 2.0 * w;
  d(0, 1) = d11_ + d22_ + 2.0 * w + u + v;
  d(0, 0) = d00_ + d11_ + d22_ + 2.0 * (u + v + w);
  d(1, 0) = d(0, 1);
  d(2, 0) = d(0, 2);
  d(2, 1) = d(1, 2);
  return d;
}

std::array<Mat3, 3> ArmModel::inertia_derivatives(const Vec3& q) const noexcept {
  const double a2 = parameters_.boom.length_m;
  const double a3 = parameters_.stick.length_m;
  const LinkInertia& st = links_[1];
  const LinkInertia& bu = links_[2];
  // u' = du/dθ3, v' = dv/dθ3 = dv/dθ4, w' = dw/dθ4.
  const double du = -a2 * (st.mass_kg * st.com_distance_m * std::sin(q[1] + st.com_angle_rad) +
                           bu.mass_kg * a3 * std::sin(q[1]));
  const double dv = -a2 * bu.mass_kg * bu.com_distance_m * std::sin(q[1] + q[2] + bu.com_angle_rad);
  const double dw = -a3 * bu.mass_kg * bu.com_distance_m * std::sin(q[2] + bu.com_angle_rad);
  std::array<Mat3, 3> p;
  p[0].setZero();
  p[1] << 2.0 * (du + dv), du + dv, dv,  //
      du + dv, 0.0, 0.0,                 //
      dv, 0.0, 0.0;
  p[2] << 2.0 * (dv + dw), 2.0 * dw + dv, dw + dv,  //
      2.0 * dw + dv, 2.0 * dw, dw,                  //
      dw + dv, dw, 0.0;
  return p;
}

// Christoffel symbols of the first kind: C_ij = ½ Σ_k (∂_k D_ij + ∂_j D_ik − ∂_i D_jk) θ̇_k.
// With Ḋ = Σ_k P_k θ̇_k and W = [P_0 θ̇, P_1 θ̇, P_2 θ̇]: C = ½ (Ḋ + W − Wᵀ).
Mat3 ArmModel::coriolis(const Vec3& q, const Vec3& qd) const noexcept {
  const std::array<Mat3, 3> p = inertia_derivatives(q);
  const Mat3 d_dot = p[1] * qd[1] + p[2] * qd[2];
  Mat3 w;
  w.col(0).setZero();
  w.col(1) = p[1] * qd;
  w.col(2) = p[2] * qd;
  return 0.5 * (d_dot + w - w.transpose());
}

Vec3 ArmModel::gravity(const Vec3& q) const noexcept {
  const double g = parameters_.gravity_m_s2;
  const double a2 = parameters_.boom.length_m;
  const double a3 = parameters_.stick.length_m;
  const LinkInertia& bo = links_[0];
  const LinkInertia& st = links_[1];
  const LinkInertia& bu = links_[2];
  const double phi0 = q[0];
  const double phi1 = q[0] + q[1];
  const double phi2 = q[0] + q[1] + q[2];
  // ∂V/∂φ (the paper's printed G), then Gθ = Jᵀ Gφ.
  const double g_phi0 = g * (bo.mass_kg * bo.com_distance_m * std::cos(phi0 + bo.com_angle_rad) +
                             (st.mass_kg + bu.mass_kg) * a2 * std::cos(phi0));
  const double g_phi1 = g * (st.mass_kg * st.com_distance_m * std::cos(phi1 + st.com_angle_rad) +
                             bu.mass_kg * a3 * std::cos(phi1));
  const double g_phi2 = g * bu.mass_kg * bu.com_distance_m * std::cos(phi2 + bu.com_angle_rad);
  return Vec3{g_phi0 + g_phi1 + g_phi2, g_phi1 + g_phi2, g_phi2};
}

Vec3 ArmModel::friction(const Vec3& qd) const noexcept {
  return Vec3{parameters_.boom.friction_Nm_s_rad * qd[0],
              parameters_.stick.friction_Nm_s_rad * qd[1],
              parameters_.bucket.friction_Nm_s_rad * qd[2]};
}

Vec3 ArmModel::end_stop_torque(const Vec3& q, const Vec3& qd) const noexcept {
  const EndStopParameters& stop = parameters_.end_stop;
  const double ramp = stop.damping_ramp_rad > 0.0 ? stop.damping_ramp_rad : 1.0e-9;
  Vec3 torque = Vec3::Zero();
  for (std::size_t i = 0; i < 3; ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    const LinkParameters& link = parameters_.link(i);
    const double k = stop.stiffness_Nm_rad[row];
    const double c = stop.damping_Nm_s_rad[row];
    if (q[row] < link.min_position_rad) {
      const double penetration = link.min_position_rad - q[row];
      // Pushes up only (never pulls the joint into the stop).
      const double push = k * penetration - c * smoothstep(penetration / ramp) * qd[row];
      torque[row] = std::max(0.0, push);
    } else if (q[row] > link.max_position_rad) {
      const double penetration = q[row] - link.max_position_rad;
      const double push = k * penetration + c * smoothstep(penetration / ramp) * qd[row];
      torque[row] = -std::max(0.0, push);
    }
  }
  return torque;
}

Vec3 ArmModel::forward_dynamics(const Vec3& q, const Vec3& qd, const Vec3& torque_Nm,
                                const Vec3& external_torque_Nm) const noexcept {
  const Mat3 d = inertia(q);
  const Vec3 rhs =
      torque_Nm + external_torque_Nm - coriolis(q, qd) * qd - gravity(q) - friction(qd);
  return Eigen::LLT<Mat3>(d).solve(rhs);
}

Vec3 ArmModel::inverse_dynamics(const Vec3& q, const Vec3& qd, const Vec3& qdd) const noexcept {
  return inertia(q) * qdd + coriolis(q, qd) * qd + gravity(q) + friction(qd);
}

double ArmModel::kinetic_energy(const Vec3& q, const Vec3& qd) const noexcept {
  return 0.5 * qd.dot(inertia(q) * qd);
}

double ArmModel::potential_energy(const Vec3& q) const noexcept {
  const double g = parameters_.gravity_m_s2;
  const double a2 = parameters_.boom.length_m;
  const double a3 = parameters_.stick.length_m;
  const LinkInertia& bo = links_[0];
  const LinkInertia& st = links_[1];
  const LinkInertia& bu = links_[2];
  const double phi0 = q[0];
  const double phi1 = q[0] + q[1];
  const double phi2 = q[0] + q[1] + q[2];
  const double y_boom = bo.com_distance_m * std::sin(phi0 + bo.com_angle_rad);
  const double y_stick =
      a2 * std::sin(phi0) + st.com_distance_m * std::sin(phi1 + st.com_angle_rad);
  const double y_bucket = a2 * std::sin(phi0) + a3 * std::sin(phi1) +
                          bu.com_distance_m * std::sin(phi2 + bu.com_angle_rad);
  return g * (bo.mass_kg * y_boom + st.mass_kg * y_stick + bu.mass_kg * y_bucket);
}

ArmPoints ArmModel::joint_positions(const Vec3& q) const noexcept {
  const double phi0 = q[0];
  const double phi1 = q[0] + q[1];
  const double phi2 = q[0] + q[1] + q[2];
  ArmPoints points;
  points.stick_pin = parameters_.boom.length_m * Vec2{std::cos(phi0), std::sin(phi0)};
  points.bucket_pin =
      points.stick_pin + parameters_.stick.length_m * Vec2{std::cos(phi1), std::sin(phi1)};
  points.tip =
      points.bucket_pin + parameters_.bucket.length_m * Vec2{std::cos(phi2), std::sin(phi2)};
  return points;
}

Vec2 ArmModel::tip_position(const Vec3& q) const noexcept {
  return joint_positions(q).tip;
}

Mat23 ArmModel::tip_jacobian(const Vec3& q) const noexcept {
  const double phi0 = q[0];
  const double phi1 = q[0] + q[1];
  const double phi2 = q[0] + q[1] + q[2];
  const double a2 = parameters_.boom.length_m;
  const double a3 = parameters_.stick.length_m;
  const double a4 = parameters_.bucket.length_m;
  const Vec2 e0 = a2 * Vec2{-std::sin(phi0), std::cos(phi0)};
  const Vec2 e1 = a3 * Vec2{-std::sin(phi1), std::cos(phi1)};
  const Vec2 e2 = a4 * Vec2{-std::sin(phi2), std::cos(phi2)};
  Mat23 j;
  j.col(2) = e2;
  j.col(1) = e1 + e2;
  j.col(0) = e0 + e1 + e2;
  return j;
}

}  // namespace exc::sim
