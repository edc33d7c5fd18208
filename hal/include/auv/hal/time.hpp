// Time on the project's clocks: one integer type and the unit constants and conversions every
// library uses (firmware, hal, sim_host, tools), so no file defines its own.
//
// TimeNs is a signed count of nanoseconds on whatever clock the caller names (CLOCK_MONOTONIC,
// the bus's lock-step time, simulated time); signed so differences and "before the epoch" are
// plain arithmetic. int64 ns spans +/-292 years. The conversions from floating point round to
// the nearest ns (llround), so a configured 50.0 ms is exactly 50'000'000 ns.
#pragma once

#include <cmath>
#include <cstdint>

namespace auv::hal {

using TimeNs = std::int64_t;

inline constexpr TimeNs kNsPerUs = 1'000;
inline constexpr TimeNs kNsPerMs = 1'000'000;
inline constexpr TimeNs kNsPerS = 1'000'000'000;

/// Milliseconds (any finite value in range) to ns, rounded to the nearest ns.
inline TimeNs ms_to_ns(double ms) {
  return static_cast<TimeNs>(std::llround(ms * 1e6));
}
/// Seconds to ns, rounded to the nearest ns.
inline TimeNs s_to_ns(double s) {
  return static_cast<TimeNs>(std::llround(s * 1e9));
}
/// ns to seconds (exact below 2^53 ns, about 104 days).
constexpr double ns_to_s(TimeNs ns) {
  return static_cast<double>(ns) * 1e-9;
}

}  // namespace auv::hal
