#pragma once
// Physical parameters of the excavator arm, the named parameter sets, the parameter files and the
// paper's three simulation cases. See docs/model.md for the values and why they were chosen.
#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "exc/sim/types.hpp"

namespace exc::sim {

/// One rigid link of the planar chain. Angles follow docs/model.md: the link line runs from the
/// link's own joint pin to the next pin (for the bucket: to the tip).
struct LinkParameters {
  double mass_kg = 0.0;            ///< M (paper: Mbo, Mst, Mbu)
  double inertia_kg_m2 = 0.0;      ///< moment of inertia about the link's centre of mass (Ibo...)
  double length_m = 0.0;           ///< pin to next pin (a2, a3) or bucket pin to tip (a4)
  double com_distance_m = 0.0;     ///< pin to centre of mass (r2, r3, r4)
  double com_angle_rad = 0.0;      ///< α: angle from the link line to the COM line (α2, α3, α4)
  double friction_Nm_s_rad = 0.0;  ///< viscous friction B at the joint (Bbo, Bst, Bbu)
  double min_position_rad = 0.0;   ///< lower joint limit (relative angle)
  double max_position_rad = 0.0;   ///< upper joint limit (relative angle)
};

/// Payload in the bucket: a point mass rigidly attached to the bucket link.
struct PayloadParameters {
  double mass_kg = 0.0;     ///< Mload; 0 = empty bucket
  double distance_m = 0.0;  ///< from the bucket pin
  double angle_rad = 0.0;   ///< from the bucket pin-to-tip line (positive counter-clockwise)
};

/// Stiff spring-damper end stops acting beyond each joint limit.
struct EndStopParameters {
  Vec3 stiffness_Nm_rad = Vec3::Zero();
  Vec3 damping_Nm_s_rad = Vec3::Zero();
  /// Penetration over which the damping ramps in (keeps the torque Lipschitz), rad.
  double damping_ramp_rad = 0.0;
};

/// Every physical parameter of the arm.
struct ArmParameters {
  std::string_view name;  ///< set name ("rated", ...); empty for a loaded file
  LinkParameters boom;
  LinkParameters stick;
  LinkParameters bucket;
  PayloadParameters payload;
  EndStopParameters end_stop;
  double gravity_m_s2 = 9.81;

  [[nodiscard]] const LinkParameters& link(std::size_t index) const noexcept {
    return index == 0 ? boom : (index == 1 ? stick : bucket);
  }
};

/// The built-in sets: "rated" (paper's values, empty bucket), "rated-payload" (rated plus the
/// 500 kg payload), "changed-payload" (case 3: changed model parameters plus the payload).
std::optional<ArmParameters> parameter_set(std::string_view name) noexcept;
std::span<const std::string_view> parameter_set_names() noexcept;

/// Checks every field against its allowed range. Returns an empty string when valid, otherwise a
/// message naming the first bad field and the allowed range.
std::string validate(const ArmParameters& parameters);

/// Result of loading a parameter file: either parameters or an error message.
struct ArmParametersResult {
  std::optional<ArmParameters> parameters;
  std::string error;  ///< names the file, the field and the allowed range; empty on success

  [[nodiscard]] bool has_value() const noexcept { return parameters.has_value(); }
  explicit operator bool() const noexcept { return has_value(); }
  [[nodiscard]] const ArmParameters& value() const { return parameters.value(); }
};

/// Loads a TOML parameter file (layout: sim/params/rated.toml). Every field is required; unknown
/// keys are rejected. Not real-time (allocates, reads a file).
ArmParametersResult load_arm_parameters(const std::string& path);
/// Same, from TOML text (`source_name` is used in messages).
ArmParametersResult parse_arm_parameters(std::string_view toml_text,
                                         std::string_view source_name = "<string>");

/// One of the paper's simulation cases (section 3).
struct CaseDefinition {
  int number = 0;
  std::string_view name;
  std::string_view parameter_set;  ///< name for parameter_set()
  bool payload = false;            ///< true when the bucket carries Mload
  std::string_view description;
};

std::span<const CaseDefinition> case_definitions() noexcept;
std::optional<CaseDefinition> case_definition(int number) noexcept;

}  // namespace exc::sim
