// Real-time set-up: each requested step either takes effect or reports its errno.
#include "auv/hal/realtime.hpp"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <fstream>
#include <string>
#include <vector>

namespace {
using namespace auv::hal;

long locked_kib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmLck:", 0) == 0) {
      return std::stol(line.substr(6));
    }
  }
  return -1;
}

TEST(Realtime, NothingRequestedChangesNothing) {
  // The default config is a no-op that reports success.
  const RealtimeReport r = apply_realtime(RealtimeConfig{});
  EXPECT_TRUE(r.all_ok());
  EXPECT_TRUE(r.describe().empty());
  EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
}

TEST(Realtime, OutOfRangeRequestsFailWithEinval) {
  // Priority 150, CPU 100000 and a 1 GiB prefault are refused before any system call.
  RealtimeConfig cfg;
  cfg.fifo_priority = 150;
  cfg.cpu = 100000;
  cfg.prefault_stack_bytes = std::size_t{1} << 30U;
  const RealtimeReport r = apply_realtime(cfg);
  EXPECT_FALSE(r.all_ok());
  for (std::size_t i = 1; i < 4; ++i) {
    EXPECT_TRUE(r.steps[i].requested);
    EXPECT_FALSE(r.steps[i].ok);
    EXPECT_EQ(r.steps[i].error, EINVAL) << r.steps[i].what;
  }
  EXPECT_NE(r.describe().find("Invalid argument"), std::string::npos) << r.describe();
  EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
}

TEST(Realtime, MemoryLockEitherLocksOrSaysWhy) {
  // Success shows in VmLck; failure (no CAP_IPC_LOCK, low RLIMIT_MEMLOCK; ENOTSUP where the call
  // is a no-op, as under AddressSanitizer) carries its errno.
  RealtimeConfig cfg;
  cfg.lock_memory = true;
  cfg.prefault_stack_bytes = std::size_t{256} * 1024U;
  const RealtimeReport r = apply_realtime(cfg);
  EXPECT_TRUE(r.steps[1].ok);
  if (r.steps[0].ok) {
    EXPECT_GT(locked_kib(), 0) << "mlockall reported success but nothing is locked";
    munlockall();
  } else {
    EXPECT_TRUE(r.steps[0].error == EPERM || r.steps[0].error == ENOMEM ||
                r.steps[0].error == EAGAIN || r.steps[0].error == ENOTSUP)
        << r.describe();
  }
}

TEST(Realtime, FifoAndAffinityEitherApplyOrSayWhy) {
  // SCHED_FIFO 10 and CPU 0: in effect afterwards, or refused with EPERM (unprivileged).
  cpu_set_t original;
  ASSERT_EQ(sched_getaffinity(0, sizeof(original), &original), 0);
  RealtimeConfig cfg;
  cfg.fifo_priority = 10;
  cfg.cpu = 0;
  const RealtimeReport r = apply_realtime(cfg);
  if (r.steps[2].ok) {
    EXPECT_EQ(sched_getscheduler(0), SCHED_FIFO);
    sched_param p{};
    sched_setscheduler(0, SCHED_OTHER, &p);
  } else {
    EXPECT_EQ(r.steps[2].error, EPERM) << r.describe();
  }
  if (r.steps[3].ok) {
    cpu_set_t now;
    ASSERT_EQ(sched_getaffinity(0, sizeof(now), &now), 0);
    EXPECT_EQ(CPU_COUNT(&now), 1);
    EXPECT_TRUE(CPU_ISSET(0, &now));
  } else {
    EXPECT_TRUE(r.steps[3].error == EPERM || r.steps[3].error == EINVAL) << r.describe();
  }
  sched_setaffinity(0, sizeof(original), &original);
}

// The peak resident size grows when the process touches more memory, and is never unknown on
// Linux.
TEST(Realtime, PeakRssFollowsTouchedMemory) {
  const long before_kib = peak_rss_kib();
  ASSERT_GT(before_kib, 0);
  constexpr std::size_t kBytes = 32U << 20U;
  std::vector<unsigned char> block(kBytes, 1);  // value-initialised: every page written
  EXPECT_GE(peak_rss_kib(), static_cast<long>(kBytes / 1024U) * 9 / 10) << block[kBytes / 2];
}

}  // namespace
