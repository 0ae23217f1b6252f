#pragma once
// Global operator new calls of the excavator-fw process so far (allocation_probe.cpp).
#include <cstdint>

namespace exc::fw {
[[nodiscard]] std::uint64_t heap_allocation_count() noexcept;
}  // namespace exc::fw
