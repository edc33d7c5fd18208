#include "auv/firmware/core/mode_manager.hpp"

#include <algorithm>
#include <array>

namespace auv::firmware {

std::string_view to_string(Mode mode) {
  switch (mode) {
    case Mode::kDisarmed:
      return "disarmed";
    case Mode::kArmed:
      return "armed";
    case Mode::kFailsafe:
      return "failsafe";
  }
  return "unknown";
}

std::string_view to_string(FailsafeAction action) {
  switch (action) {
    case FailsafeAction::kZeroThrust:
      return "zero_thrust";
    case FailsafeAction::kHoldDepth:
      return "hold_depth";
  }
  return "unknown";
}

bool parse_failsafe_action(std::string_view name, FailsafeAction& out) {
  if (name == "zero_thrust") {
    out = FailsafeAction::kZeroThrust;
    return true;
  }
  if (name == "hold_depth") {
    out = FailsafeAction::kHoldDepth;
    return true;
  }
  return false;
}

std::string_view to_string(UncertaintyPolicy policy) {
  switch (policy) {
    case UncertaintyPolicy::kNone:
      return "none";
    case UncertaintyPolicy::kHold:
      return "hold";
    case UncertaintyPolicy::kSlow:
      return "slow";
    case UncertaintyPolicy::kSurface:
      return "surface";
  }
  return "unknown";
}

bool parse_uncertainty_policy(std::string_view name, UncertaintyPolicy& out) {
  constexpr std::array<UncertaintyPolicy, 4> kAll{
      UncertaintyPolicy::kNone, UncertaintyPolicy::kHold, UncertaintyPolicy::kSlow,
      UncertaintyPolicy::kSurface};
  for (const UncertaintyPolicy p : kAll) {
    if (name == to_string(p)) {
      out = p;
      return true;
    }
  }
  return false;
}

CommandResult ModeManager::command(const Command& cmd) {
  CommandResult result = CommandResult::kAccepted;
  switch (cmd.kind) {
    case CommandKind::kArm:
      if (mode_ == Mode::kFailsafe) {
        result = CommandResult::kRejectedFailsafe;
      } else if (!verdict_seen_ || active_ != 0) {
        result = CommandResult::kRejectedUnhealthy;
      } else {
        mode_ = Mode::kArmed;
      }
      break;
    case CommandKind::kDisarm:
      mode_ = Mode::kDisarmed;
      causes_ = 0;
      trajectory_start_ = false;
      break;
    case CommandKind::kSelectController:
      if (mode_ != Mode::kDisarmed) {
        result = CommandResult::kRejectedWrongMode;
      } else {
        selected_ = cmd.controller;
        controller_select_ = true;
      }
      break;
    case CommandKind::kStartTrajectory:
      if (mode_ != Mode::kArmed) {
        result = CommandResult::kRejectedWrongMode;
      } else {
        trajectory_start_ = true;
      }
      break;
    case CommandKind::kHold:
      if (mode_ != Mode::kArmed) {
        result = CommandResult::kRejectedWrongMode;
      }
      break;
  }
  if (result == CommandResult::kAccepted) {
    ++counters_.commands_accepted;
  } else {
    ++counters_.commands_rejected;
  }
  return result;
}

CommandResult ModeManager::request_arm() {
  CommandResult result = CommandResult::kAccepted;
  if (mode_ == Mode::kFailsafe) {
    result = CommandResult::kRejectedFailsafe;
  } else if (!verdict_seen_ || active_ != 0) {
    result = CommandResult::kRejectedUnhealthy;
  }
  if (result != CommandResult::kAccepted) {
    ++counters_.commands_rejected;
  }
  return result;
}

std::uint8_t wire_causes(std::uint8_t causes) {
  constexpr unsigned kFirstFour =
      kCauseTopsideHeartbeat | kCauseSimulatorHeartbeat | kCauseSensor | kCauseNonFinite;
  return static_cast<std::uint8_t>(causes & kFirstFour);
}

void CauseAges::update(std::uint8_t active, std::int64_t now_ns) {
  for (std::size_t i = 0; i < kCauses; ++i) {
    const unsigned bit = kFailsafeCauseNames[i].first;
    if ((active & bit) != 0 && (active_ & bit) == 0) {
      since_ns_[i] = now_ns;
    }
  }
  active_ = active;
}

static_assert(kFailsafeCauseNames[static_cast<std::size_t>(wire::FailsafeCause::kBusConflict)]
                      .first == kCauseBusConflict,
              "kFailsafeCauseNames is indexed by the DBC's FailsafeCause value");

std::int64_t CauseAges::age_ns(wire::FailsafeCause cause, std::int64_t now_ns) const {
  const auto i = static_cast<std::size_t>(cause);
  if (i >= kCauses || (active_ & kFailsafeCauseNames[i].first) == 0) {
    return 0;
  }
  return std::max<std::int64_t>(0, now_ns - since_ns_[i]);
}

wire::FailsafeCause CauseAges::next() {
  for (std::size_t k = 1; k <= kCauses; ++k) {
    const std::size_t i = (last_ + k) % kCauses;
    if ((active_ & kFailsafeCauseNames[i].first) != 0) {
      last_ = i;
      return static_cast<wire::FailsafeCause>(i);
    }
  }
  return wire::FailsafeCause::kNone;
}

Mode ModeManager::update(const StepVerdict& verdict) {
  verdict_seen_ = true;
  std::uint8_t active = 0;
  if (!verdict.topside_heartbeat_ok)
    active |= kCauseTopsideHeartbeat;
  if (!verdict.simulator_heartbeat_ok)
    active |= kCauseSimulatorHeartbeat;
  if (!verdict.sensors_ok)
    active |= kCauseSensor;
  if (!verdict.finite_ok)
    active |= kCauseNonFinite;
  if (!verdict.nav_uncertainty_ok)
    active |= kCauseNavUncertainty;
  if (!verdict.time_ok)
    active |= kCauseTime;
  if (!verdict.bus_ok)
    active |= kCauseBusConflict;
  return latch(active);
}

Mode ModeManager::output_fault() {
  return latch(static_cast<std::uint8_t>(active_ | kCauseNonFinite));
}

Mode ModeManager::latch(std::uint8_t active) {
  active_ = active;
  if (mode_ == Mode::kArmed && active != 0) {
    mode_ = Mode::kFailsafe;
    causes_ = active;
    ++counters_.failsafe_entries;
    if ((active & kCauseTopsideHeartbeat) != 0)
      ++counters_.topside_heartbeat_losses;
    if ((active & kCauseSimulatorHeartbeat) != 0)
      ++counters_.simulator_heartbeat_losses;
    if ((active & kCauseSensor) != 0)
      ++counters_.sensor_failures;
    if ((active & kCauseNonFinite) != 0)
      ++counters_.non_finite;
    if ((active & kCauseNavUncertainty) != 0)
      ++counters_.nav_uncertainty;
    if ((active & kCauseTime) != 0)
      ++counters_.time_faults;
    if ((active & kCauseBusConflict) != 0)
      ++counters_.bus_conflicts;
  } else if (mode_ == Mode::kFailsafe) {
    causes_ = static_cast<std::uint8_t>(causes_ | active);
  }
  return mode_;
}

bool ModeManager::take_trajectory_start() {
  const bool pending = trajectory_start_;
  trajectory_start_ = false;
  return pending;
}

bool ModeManager::take_controller_select(control::ControllerKind& out) {
  if (!controller_select_) {
    return false;
  }
  out = selected_;
  controller_select_ = false;
  return true;
}

}  // namespace auv::firmware
