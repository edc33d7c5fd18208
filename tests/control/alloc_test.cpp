// Real-time safety: 10,000 steps of each controller allocate nothing (operator new, malloc
// family and Eigen's own allocator, which is compiled with EIGEN_RUNTIME_NO_MALLOC here).
#include <gtest/gtest.h>

#include <cstdlib>
#include <limits>
#include <type_traits>

#include "alloc_counter.hpp"
#include "auv/control/reference.hpp"
#include "auv/control/tracking_controller.hpp"

namespace auv::control {
namespace {

// The facade holds the laws by value: a fixed size that covers the TDE history, no vtable.
static_assert(sizeof(TrackingController) >= kTdeHistoryCapacity * 8 * sizeof(double));
static_assert(!std::is_polymorphic_v<TrackingController>);

// The counter is live: a deliberate new, new[], aligned new and malloc are each seen.
TEST(AllocationFree, CounterSeesDeliberateAllocations) {
  {
    test::AllocationScope scope;
    int* volatile p = new int(7);
    delete p;
    EXPECT_EQ(scope.allocations(), 1U);
  }
  {
    test::AllocationScope scope;
    double* volatile a = new double[16]();
    delete[] a;
    struct alignas(64) Wide {
      double v[8];
    };
    Wide* volatile w = new Wide{};
    delete w;
    EXPECT_EQ(scope.allocations(), 2U);
  }
  if (test::malloc_family_hooked()) {
    test::AllocationScope scope;
    void* volatile m = std::malloc(32);
    std::free(m);
    void* volatile c = std::calloc(4, 8);
    std::free(c);
    EXPECT_EQ(scope.allocations(), 2U);
  }
}

// Eigen's guard is live too: a dynamic-size Eigen allocation asserts while forbidden.
TEST(AllocationFreeDeathTest, EigenGuardFiresOnDynamicAllocation) {
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::VectorXd v(64);
        v.setZero();
      },
      "");
}

/// Runs 10,000 closed-loop-like steps of one controller kind inside the no-allocation scope,
/// including reference sampling, report_applied() and a refused non-finite input.
std::uint64_t allocations_for(ControllerKind kind) {
  ControllerConfig cfg;
  cfg.kind = kind;
  cfg.force_limit = (Vec4() << 400.0, 400.0, 400.0, 100.0).finished();
  TrackingController c(cfg);
  TrajectoryConfig traj;
  StateEstimate x;
  test::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 10000; ++k) {
    const ReferenceSample ref = sample_trajectory(traj, k * cfg.dt_s);
    if (k % 1000 == 500) {
      StateEstimate bad = x;
      bad.body_vel(kDofYaw) = std::numeric_limits<double>::quiet_NaN();
      (void)c.update(ref, bad);
    }
    const ControlOutput out = c.update(ref, x);
    c.report_applied(0.9 * out.force);
    // A crude plant (unit mass, explicit Euler) keeps the states moving.
    x.body_vel += 1e-3 * out.force * cfg.dt_s;
    x.pose += x.body_vel * cfg.dt_s;
  }
  c.reset();
  Eigen::internal::set_is_malloc_allowed(true);
  return scope.allocations();
}

// Each of the four controllers, 10,000 steps: zero allocations.
TEST(AllocationFree, FullModelStepsAllocateNothing) {
  EXPECT_EQ(allocations_for(ControllerKind::kFullModelGsta), 0U);
}
TEST(AllocationFree, NominalGstaStepsAllocateNothing) {
  EXPECT_EQ(allocations_for(ControllerKind::kNominalGsta), 0U);
}
TEST(AllocationFree, GstaTdeStepsAllocateNothing) {
  EXPECT_EQ(allocations_for(ControllerKind::kGstaTde), 0U);
}
TEST(AllocationFree, PidStepsAllocateNothing) {
  EXPECT_EQ(allocations_for(ControllerKind::kPid), 0U);
}
TEST(AllocationFree, KnownInertiaGstaStepsAllocateNothing) {
  EXPECT_EQ(allocations_for(ControllerKind::kGstaKnownInertia), 0U);
}
TEST(AllocationFree, TdcStepsAllocateNothing) {
  EXPECT_EQ(allocations_for(ControllerKind::kTdc), 0U);
}

}  // namespace
}  // namespace auv::control
