#include "auv/hal/realtime.hpp"

#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace auv::hal {

namespace {
constexpr std::size_t kMaxPrefault = 8U << 20U;  // 8 MiB: the default main-thread stack limit

// Writes every page of a stack buffer so the kernel maps it now, not inside the loop.
__attribute__((noinline)) void prefault(std::size_t bytes) {
  constexpr std::size_t kChunk = std::size_t{64} * 1024U;
  unsigned char buffer[kChunk];
  std::memset(buffer, 0, sizeof(buffer));
  // Keep the writes: the compiler must assume the buffer is read here.
  __asm__ __volatile__("" : : "r"(buffer) : "memory");
  if (bytes > kChunk) {
    prefault(bytes - kChunk);
  }
}
// Locked memory of this process in KiB from /proc/self/status, or -1 if unknown.
long locked_kib() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) {
    return -1;
  }
  char line[256];
  long kib = -1;
  constexpr char kKey[] = "VmLck:";
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    if (std::strncmp(line, kKey, sizeof(kKey) - 1U) != 0) {
      continue;
    }
    // "VmLck:   <n> kB": a number that parses whole and fits, else unknown.
    const char* digits = line + sizeof(kKey) - 1U;
    char* end = nullptr;
    errno = 0;
    const long value = std::strtol(digits, &end, 10);
    if (end != digits && errno == 0 && value >= 0) {
      kib = value;
    }
    break;
  }
  std::fclose(f);
  return kib;
}
}  // namespace

bool RealtimeReport::all_ok() const {
  for (const RealtimeStep& s : steps) {
    if (s.requested && !s.ok) {
      return false;
    }
  }
  return true;
}

std::string RealtimeReport::describe() const {
  std::string out;
  for (const RealtimeStep& s : steps) {
    if (!s.requested) {
      continue;
    }
    out += s.what;
    out += s.ok ? ": ok" : std::string(": ") + std::strerror(s.error);
    out += "\n";
  }
  return out;
}

RealtimeReport apply_realtime(const RealtimeConfig& config) {
  RealtimeReport r;
  RealtimeStep& lock = r.steps[kStepMemoryLock];
  RealtimeStep& stack = r.steps[kStepPrefaultStack];
  RealtimeStep& sched = r.steps[kStepScheduler];
  RealtimeStep& affinity = r.steps[kStepAffinity];
  lock.what = "mlockall(MCL_CURRENT | MCL_FUTURE)";
  stack.what = "prefault_stack";
  sched.what = "sched_setscheduler(SCHED_FIFO)";
  affinity.what = "sched_setaffinity";

  if (config.lock_memory) {
    lock.requested = true;
    lock.ok = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    lock.error = lock.ok ? 0 : errno;
    // Some environments accept the call and lock nothing (AddressSanitizer intercepts mlockall
    // as a no-op): believe the kernel's count, not the return value.
    if (lock.ok && locked_kib() == 0) {
      lock.ok = false;
      lock.error = ENOTSUP;
    }
  }
  if (config.prefault_stack_bytes > 0) {
    stack.requested = true;
    if (config.prefault_stack_bytes > kMaxPrefault) {
      stack.error = EINVAL;
    } else {
      prefault(config.prefault_stack_bytes);
      stack.ok = true;
    }
  }
  if (config.fifo_priority != 0) {
    sched.requested = true;
    if (config.fifo_priority < sched_get_priority_min(SCHED_FIFO) ||
        config.fifo_priority > sched_get_priority_max(SCHED_FIFO)) {
      sched.error = EINVAL;
    } else {
      sched_param p{};
      p.sched_priority = config.fifo_priority;
      sched.ok = sched_setscheduler(0, SCHED_FIFO, &p) == 0;
      sched.error = sched.ok ? 0 : errno;
    }
  }
  if (config.cpu >= 0) {
    affinity.requested = true;
    if (config.cpu >= CPU_SETSIZE) {
      affinity.error = EINVAL;
    } else {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<std::size_t>(config.cpu), &set);
      affinity.ok = sched_setaffinity(0, sizeof(set), &set) == 0;
      affinity.error = affinity.ok ? 0 : errno;
    }
  }
  return r;
}

long peak_rss_kib() {
  rusage ru{};
  return getrusage(RUSAGE_SELF, &ru) == 0 ? ru.ru_maxrss : -1;
}

}  // namespace auv::hal
