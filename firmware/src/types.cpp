#include "exc/fw/types.hpp"

namespace exc::fw {
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be a fixed-size, unpadded vector");
}  // namespace exc::fw
