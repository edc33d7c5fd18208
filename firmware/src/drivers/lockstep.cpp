#include "auv/firmware/drivers/lockstep.hpp"

#include "auv/hal/clock.hpp"

namespace auv::firmware {

LockstepResult LockstepDriver::poll_and_step() {
  LockstepResult result;
  PollResult r = loop_.poll(true);
  result.frames = r.frames;
  for (std::size_t i = 1; i < kMaxPollsPerAttempt && !r.sync && r.frames > 0; ++i) {
    r = loop_.poll(true);
    result.frames += r.frames;
  }
  if (!r.sync) {
    return result;
  }
  const TimeNs t0 = timing_ != nullptr ? hal::monotonic_ns() : 0;
  loop_.step(r.sync_time_ns, r.sync_step_index);
  if (timing_ != nullptr) {
    timing_->add_period(0, hal::monotonic_ns() - t0);
    loop_.set_timing(timing_->stats());
  }
  ++steps_;
  result.stepped = true;
  result.step_time_ns = r.sync_time_ns;
  result.step_index = r.sync_step_index;
  return result;
}

}  // namespace auv::firmware
