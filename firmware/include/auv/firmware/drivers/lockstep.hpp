// The lock-step driver: one CanAdapter step per Sync frame, at the Sync's bus time (the
// real-time driver beside it is run_realtime(), realtime.hpp). Every lock-step user goes through
// it: auv-fw --lockstep (firmware/app/main.cpp), the tests' LoopBench and replay test, and the
// one-process `auv-sim can` run (sitl/src/one_process_run.cpp).
//
// poll_and_step() is one attempt:
//   1. poll(stop_at_sync = true) until a Sync was read, the bus is empty, or kMaxPollsPerAttempt
//      polls of kMaxFramesPerPoll frames each were read (a flood ahead of the Sync takes several
//      bounded polls; the rest waits in the bus for the next attempt);
//   2. on a Sync: step(sync_time_ns, sync_step_index) once. With a TimingAccumulator the step's
//      compute time (CLOCK_MONOTONIC around step()) is added as a period with zero jitter and
//      handed to the loop's telemetry (set_timing); without one (the default) the loop's timing
//      stays untouched, so the frames of a run are deterministic.
// Frames read before the Sync belong to its step (docs/firmware.md, "Lock-step time").
//
// Use from a one-process run (sitl/src/one_process_run.cpp), per simulation step k at time t:
//   firmware::LockstepDriver driver(loop);           // once, after the loop
//   sim.emit(t, true, k);                            // sensors, then Sync(t)
//   if (!driver.poll_and_step().stepped) ++missed;   // the firmware's step for t
//   sim.receive(t, k);                               // its setpoints and status
// From a process waiting on a socket (auv-fw): call poll_and_step() in a loop; when it returns
// !stepped and frames == 0 the bus is empty: wait for it to become readable (or time out).
//
// Real-time safety: poll_and_step() allocates nothing, never throws and blocks nowhere (the
// waiting is the caller's).
#pragma once

#include <cstddef>
#include <cstdint>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/drivers/realtime.hpp"
#include "auv/hal/nonblocking.hpp"

namespace auv::firmware {

/// Polls per attempt at most: 1000 * kMaxFramesPerPoll frames.
inline constexpr std::size_t kMaxPollsPerAttempt = 1000;

struct LockstepResult {
  bool stepped = false;     ///< a Sync was read and the loop stepped at its time
  TimeNs step_time_ns = 0;  ///< the Sync's bus time (stepped only)
  std::uint32_t step_index = 0;
  std::size_t frames = 0;  ///< frames read by this attempt
};

class LockstepDriver {
 public:
  /// `loop` (and `timing`, when given) must outlive the driver.
  explicit LockstepDriver(CanAdapter& loop, TimingAccumulator* timing = nullptr)
      : loop_(loop), timing_(timing) {}

  /// One attempt (above).
  LockstepResult poll_and_step() AUV_NONBLOCKING;

  /// Steps run by this driver.
  std::uint64_t steps() const { return steps_; }

 private:
  CanAdapter& loop_;
  TimingAccumulator* timing_;
  std::uint64_t steps_ = 0;
};

}  // namespace auv::firmware
