// Heap-allocation counter for tests that prove a real-time path allocates nothing.
//
// Linking auv_test_support replaces, for the whole test executable, every form of the global
// operator new / new[] (plain, nothrow, aligned) and operator delete, and (on glibc, when not
// built with AddressSanitizer, whose own interceptors must own malloc) the malloc family:
// malloc, calloc, realloc, aligned_alloc, posix_memalign, memalign, valloc, pvalloc. Each
// allocating call increments one process-wide atomic counter; the memory itself still comes from
// glibc (__libc_malloc and friends). Deallocation is not counted.
//
// Usage: AllocationScope scope; ...code under test...; EXPECT_EQ(scope.allocations(), 0U);
// The counter counts every thread: keep other threads quiet inside the scope.
#pragma once

#include <cstdint>

namespace auv::test {

/// Allocations (operator new forms + malloc family) since process start.
std::uint64_t allocation_count();

/// True when the malloc family is hooked too (false under AddressSanitizer or off glibc, where
/// only operator new is counted).
bool malloc_family_hooked();

/// Counts allocations made between construction and allocations().
class AllocationScope {
 public:
  AllocationScope() : start_(allocation_count()) {}
  std::uint64_t allocations() const { return allocation_count() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace auv::test
