#pragma once
// The arm's actuated joints, shared by every layer.
#include <array>
#include <cstddef>
#include <string_view>

namespace exc::hal {

/// Number of actuated joints: boom, stick, bucket.
inline constexpr std::size_t kJointCount = 3;

/// Joint index, in the order used by every vector in the project (boom = θ2, stick = θ3,
/// bucket = θ4 in the paper's numbering).
enum class Joint : std::size_t { Boom = 0, Stick = 1, Bucket = 2 };

inline constexpr std::array<std::string_view, kJointCount> kJointNames{"boom", "stick", "bucket"};

constexpr std::size_t index(Joint joint) noexcept {
  return static_cast<std::size_t>(joint);
}
constexpr std::string_view name(Joint joint) noexcept {
  return kJointNames[index(joint)];
}

}  // namespace exc::hal
