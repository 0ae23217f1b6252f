#pragma once
// Rigid-body model of the three-link planar arm (boom, stick, bucket) in RELATIVE joint angles
// θ = [θ2 θ3 θ4] with input matrix I (docs/model.md):
//
//   D(θ) θ̈ + C(θ, θ̇) θ̇ + G(θ) + B θ̇ = τ + τ_external
//
// D from the Lagrangian, C from the Christoffel symbols of D (so Ḋ − 2C is skew-symmetric), G =
// ∂V/∂θ. The payload is folded into the bucket link at construction. All methods are real-time:
// noexcept, allocation-free, fixed-size.
#include <array>

#include "exc/sim/arm_parameters.hpp"
#include "exc/sim/types.hpp"

namespace exc::sim {

/// Mass properties of one link as the dynamics see it (the bucket includes the payload).
struct LinkInertia {
  double mass_kg = 0.0;
  double com_distance_m = 0.0;
  double com_angle_rad = 0.0;
  double inertia_kg_m2 = 0.0;  ///< about the (composite) centre of mass
};

/// Combines the bucket link with a point-mass payload into one rigid body.
LinkInertia bucket_with_payload(const LinkParameters& bucket,
                                const PayloadParameters& payload) noexcept;

/// Points of the arm in the plane (origin at the boom foot pin, x forward, y up), m.
struct ArmPoints {
  Vec2 boom_foot = Vec2::Zero();
  Vec2 stick_pin = Vec2::Zero();
  Vec2 bucket_pin = Vec2::Zero();
  Vec2 tip = Vec2::Zero();
};

/// Constant model: parameters in, dynamics terms out. Cheap to copy.
class ArmModel {
 public:
  explicit ArmModel(const ArmParameters& parameters) noexcept;

  [[nodiscard]] const ArmParameters& parameters() const noexcept { return parameters_; }
  /// Effective link inertia used by the dynamics (index 0 boom, 1 stick, 2 bucket + payload).
  [[nodiscard]] const LinkInertia& link_inertia(std::size_t index) const noexcept {
    return links_[index < 3 ? index : 2];
  }

  /// D(θ), kg·m², symmetric positive definite.
  [[nodiscard]] Mat3 inertia(const Vec3& q) const noexcept;
  /// ∂D/∂θ_k for k = 0, 1, 2 (∂D/∂θ2 is zero).
  [[nodiscard]] std::array<Mat3, 3> inertia_derivatives(const Vec3& q) const noexcept;
  /// C(θ, θ̇) (Christoffel form), kg·m²/s; the Coriolis and centrifugal torque is C·θ̇.
  [[nodiscard]] Mat3 coriolis(const Vec3& q, const Vec3& qd) const noexcept;
  /// G(θ) = ∂V/∂θ, N·m.
  [[nodiscard]] Vec3 gravity(const Vec3& q) const noexcept;
  /// Viscous friction torque B θ̇, N·m.
  [[nodiscard]] Vec3 friction(const Vec3& qd) const noexcept;
  /// End-stop torque beyond the joint limits (zero inside them), N·m.
  [[nodiscard]] Vec3 end_stop_torque(const Vec3& q, const Vec3& qd) const noexcept;

  /// θ̈ = D⁻¹(τ + τ_external − Cθ̇ − G − Bθ̇), rad/s². τ_external: generalised torque acting on the
  /// arm (soil: Jᵀ F, end stops).
  [[nodiscard]] Vec3 forward_dynamics(const Vec3& q, const Vec3& qd, const Vec3& torque_Nm,
                                      const Vec3& external_torque_Nm) const noexcept;
  /// τ = D θ̈ + C θ̇ + G + B θ̇, N·m (no external torque).
  [[nodiscard]] Vec3 inverse_dynamics(const Vec3& q, const Vec3& qd,
                                      const Vec3& qdd) const noexcept;

  /// ½ θ̇ᵀ D θ̇, J.
  [[nodiscard]] double kinetic_energy(const Vec3& q, const Vec3& qd) const noexcept;
  /// Σ m g y_com, J (zero level at the boom foot pin).
  [[nodiscard]] double potential_energy(const Vec3& q) const noexcept;

  /// Bucket tip, m.
  [[nodiscard]] Vec2 tip_position(const Vec3& q) const noexcept;
  /// ∂(tip)/∂θ, m/rad.
  [[nodiscard]] Mat23 tip_jacobian(const Vec3& q) const noexcept;
  /// Pins and tip for plotting, m.
  [[nodiscard]] ArmPoints joint_positions(const Vec3& q) const noexcept;

 private:
  ArmParameters parameters_;
  std::array<LinkInertia, 3> links_{};
  double d00_ = 0.0;  // constant parts of the absolute-angle inertia matrix
  double d11_ = 0.0;
  double d22_ = 0.0;
};

}  // namespace exc::sim
