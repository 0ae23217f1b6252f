#pragma once
// Heap allocation counter for tests of the real-time path.
//
// Linking exc_test_support replaces the global operator new/delete (all forms) of the test
// executable with versions that count calls and then use malloc/free. Use it like this:
//
//   #include "exc/test/allocation_counter.hpp"
//   // build everything first (construction may allocate) ...
//   exc::test::AllocationGuard guard;          // starts counting at zero
//   for (int i = 0; i < 10000; ++i) law.update(state, reference, 1e-3);
//   EXPECT_EQ(guard.allocations(), 0U);        // operator new calls since the guard was made
//
// Counting is per thread (thread_local), so GoogleTest or other threads do not disturb it, and the
// guard nests. Eigen's own allocations go through malloc, not operator new; to catch them as well,
// compile the test with EIGEN_RUNTIME_NO_MALLOC defined before any Eigen include and wrap the loop
// in exc::test::EigenNoMallocGuard, which calls Eigen::internal::set_is_malloc_allowed(false) so a
// heap allocation by Eigen asserts.
#include <cstddef>

namespace exc::test {

/// operator new calls (all forms) on this thread since program start.
std::size_t allocation_count() noexcept;
/// operator delete calls (all forms, non-null pointers) on this thread since program start.
std::size_t deallocation_count() noexcept;

/// Counts the allocations made on this thread during its lifetime.
class AllocationGuard {
 public:
  AllocationGuard() noexcept
      : allocations_at_start_(allocation_count()), deallocations_at_start_(deallocation_count()) {}
  AllocationGuard(const AllocationGuard&) = delete;
  AllocationGuard& operator=(const AllocationGuard&) = delete;
  ~AllocationGuard() = default;

  [[nodiscard]] std::size_t allocations() const noexcept {
    return allocation_count() - allocations_at_start_;
  }
  [[nodiscard]] std::size_t deallocations() const noexcept {
    return deallocation_count() - deallocations_at_start_;
  }

 private:
  std::size_t allocations_at_start_;
  std::size_t deallocations_at_start_;
};

}  // namespace exc::test

#ifdef EIGEN_RUNTIME_NO_MALLOC
#include <Eigen/Core>

namespace exc::test {

/// Forbids Eigen heap allocation for its lifetime (needs EIGEN_RUNTIME_NO_MALLOC, see above).
class EigenNoMallocGuard {
 public:
  EigenNoMallocGuard() noexcept { Eigen::internal::set_is_malloc_allowed(false); }
  EigenNoMallocGuard(const EigenNoMallocGuard&) = delete;
  EigenNoMallocGuard& operator=(const EigenNoMallocGuard&) = delete;
  ~EigenNoMallocGuard() { Eigen::internal::set_is_malloc_allowed(true); }
};

}  // namespace exc::test
#endif
