#include "auv/firmware/core/mode_manager.hpp"

#include <gtest/gtest.h>

namespace {

using auv::control::ControllerKind;
using auv::firmware::CommandKind;
using auv::firmware::CommandResult;
using auv::firmware::Mode;
using auv::firmware::ModeManager;
using auv::firmware::StepVerdict;

constexpr StepVerdict kClean{};

ModeManager armed_manager() {
  ModeManager m;
  m.update(kClean);
  EXPECT_EQ(m.command({CommandKind::kArm, {}}), CommandResult::kAccepted);
  return m;
}

// Start-up state is disarmed; a healthy arm command arms.
TEST(ModeManager, StartsDisarmedAndArmsWhenHealthy) {
  ModeManager m;
  EXPECT_EQ(m.mode(), Mode::kDisarmed);
  m.update(kClean);
  EXPECT_EQ(m.command({CommandKind::kArm, {}}), CommandResult::kAccepted);
  EXPECT_EQ(m.update(kClean), Mode::kArmed);
}

// Arming is refused before any verdict and while any trigger is active.
TEST(ModeManager, ArmRefusedWhileUnhealthy) {
  ModeManager m;
  EXPECT_EQ(m.command({CommandKind::kArm, {}}), CommandResult::kRejectedUnhealthy);
  StepVerdict bad;
  bad.sensors_ok = false;
  m.update(bad);
  EXPECT_EQ(m.command({CommandKind::kArm, {}}), CommandResult::kRejectedUnhealthy);
  EXPECT_EQ(m.mode(), Mode::kDisarmed);
  EXPECT_EQ(m.counters().commands_rejected, 2U);
}

// Each trigger takes an armed vehicle to failsafe and is counted under its own cause.
TEST(ModeManager, EachTriggerEntersFailsafeAndIsCounted) {
  const auto trigger = [](StepVerdict v, std::uint8_t cause) {
    ModeManager m = armed_manager();
    EXPECT_EQ(m.update(v), Mode::kFailsafe);
    EXPECT_EQ(m.failsafe_causes(), cause);
    EXPECT_EQ(m.counters().failsafe_entries, 1U);
    return m.counters();
  };
  StepVerdict v;
  v.topside_heartbeat_ok = false;
  EXPECT_EQ(trigger(v, auv::firmware::kCauseTopsideHeartbeat).topside_heartbeat_losses, 1U);
  v = {};
  v.simulator_heartbeat_ok = false;
  EXPECT_EQ(trigger(v, auv::firmware::kCauseSimulatorHeartbeat).simulator_heartbeat_losses, 1U);
  v = {};
  v.sensors_ok = false;
  EXPECT_EQ(trigger(v, auv::firmware::kCauseSensor).sensor_failures, 1U);
  v = {};
  v.finite_ok = false;
  EXPECT_EQ(trigger(v, auv::firmware::kCauseNonFinite).non_finite, 1U);
}

// Failsafe latches: a cleared trigger does not re-arm, arming is refused, disarm clears it.
TEST(ModeManager, FailsafeLatchesUntilDisarm) {
  ModeManager m = armed_manager();
  StepVerdict bad;
  bad.sensors_ok = false;
  m.update(bad);
  EXPECT_EQ(m.update(kClean), Mode::kFailsafe);
  EXPECT_EQ(m.command({CommandKind::kArm, {}}), CommandResult::kRejectedFailsafe);
  EXPECT_EQ(m.command({CommandKind::kDisarm, {}}), CommandResult::kAccepted);
  EXPECT_EQ(m.mode(), Mode::kDisarmed);
  EXPECT_EQ(m.failsafe_causes(), 0);
  EXPECT_EQ(m.command({CommandKind::kArm, {}}), CommandResult::kAccepted);
  EXPECT_EQ(m.update(kClean), Mode::kArmed);
}

// A trigger while disarmed does not enter failsafe (nothing to stop) but blocks arming.
TEST(ModeManager, TriggerWhileDisarmedStaysDisarmed) {
  ModeManager m;
  StepVerdict bad;
  bad.simulator_heartbeat_ok = false;
  EXPECT_EQ(m.update(bad), Mode::kDisarmed);
  EXPECT_EQ(m.counters().failsafe_entries, 0U);
  EXPECT_EQ(m.active_causes(), auv::firmware::kCauseSimulatorHeartbeat);
}

// Controller selection only while disarmed; trajectory start only while armed.
TEST(ModeManager, CommandsAreAcceptedOnlyInTheirModes) {
  ModeManager m;
  m.update(kClean);
  EXPECT_EQ(m.command({CommandKind::kStartTrajectory, {}}), CommandResult::kRejectedWrongMode);
  EXPECT_EQ(m.command({CommandKind::kSelectController, ControllerKind::kPid}),
            CommandResult::kAccepted);
  ControllerKind k = ControllerKind::kGstaTde;
  EXPECT_TRUE(m.take_controller_select(k));
  EXPECT_EQ(k, ControllerKind::kPid);
  EXPECT_FALSE(m.take_controller_select(k));
  m.command({CommandKind::kArm, {}});
  EXPECT_EQ(m.command({CommandKind::kSelectController, ControllerKind::kNominalGsta}),
            CommandResult::kRejectedWrongMode);
  EXPECT_EQ(m.command({CommandKind::kStartTrajectory, {}}), CommandResult::kAccepted);
  EXPECT_TRUE(m.take_trajectory_start());
  EXPECT_FALSE(m.take_trajectory_start());
}

// A non-finite output of the step (the controller's force) after update() and the commands:
// armed enters the failsafe with cause non-finite, counted like a trigger; disarmed stays
// disarmed, but the cause is active for the rest of the step (an arm is refused).
TEST(ModeManager, OutputFaultLatchesTheFailsafeWhenArmed) {
  ModeManager m = armed_manager();
  EXPECT_EQ(m.output_fault(), Mode::kFailsafe);
  EXPECT_EQ(m.failsafe_causes(), auv::firmware::kCauseNonFinite);
  EXPECT_EQ(m.counters().failsafe_entries, 1U);
  EXPECT_EQ(m.counters().non_finite, 1U);
  EXPECT_EQ(m.update(kClean), Mode::kFailsafe);  // latched

  ModeManager d;
  d.update(kClean);
  EXPECT_EQ(d.output_fault(), Mode::kDisarmed);
  EXPECT_EQ(d.active_causes(), auv::firmware::kCauseNonFinite);
  EXPECT_EQ(d.command({CommandKind::kArm, {}}), CommandResult::kRejectedUnhealthy);
  EXPECT_EQ(d.counters().failsafe_entries, 0U);
}

// CauseAges: an age starts when its cause becomes active, grows while it stays active, restarts
// after a break; next() takes the active causes in turn (value order, cyclic), kNone when none.
TEST(CauseAges, AgesRunFromActivationAndTakeTurns) {
  using auv::firmware::CauseAges;
  using auv::firmware::kCauseSensor;
  using auv::firmware::kCauseTime;
  using Wire = auv::proto::FailsafeCause;
  constexpr std::int64_t kS = 1'000'000'000;
  CauseAges a;
  EXPECT_EQ(a.next(), Wire::kNone);
  a.update(kCauseSensor, 10 * kS);
  a.update(kCauseSensor | kCauseTime, 12 * kS);
  EXPECT_EQ(a.age_ns(Wire::kSensor, 15 * kS), 5 * kS);
  EXPECT_EQ(a.age_ns(Wire::kTime, 15 * kS), 3 * kS);
  EXPECT_EQ(a.age_ns(Wire::kTopsideHeartbeat, 15 * kS), 0);
  EXPECT_EQ(a.next(), Wire::kSensor);
  EXPECT_EQ(a.next(), Wire::kTime);
  EXPECT_EQ(a.next(), Wire::kSensor);
  a.update(kCauseTime, 16 * kS);  // the sensor recovers ...
  EXPECT_EQ(a.age_ns(Wire::kSensor, 16 * kS), 0);
  EXPECT_EQ(a.next(), Wire::kTime);
  EXPECT_EQ(a.next(), Wire::kTime);
  a.update(kCauseTime | kCauseSensor, 17 * kS);  // ... and fails again: a new age
  EXPECT_EQ(a.age_ns(Wire::kSensor, 18 * kS), 1 * kS);
  EXPECT_EQ(a.age_ns(Wire::kTime, 18 * kS), 6 * kS);
  EXPECT_EQ(a.age_ns(Wire::kTime, 11 * kS), 0);  // time before the activation: never negative
  a.update(0, 19 * kS);
  EXPECT_EQ(a.next(), Wire::kNone);
}

// The 4-bit wire fields carry the first four causes, each its own bit, and nothing else.
TEST(ModeManager, WireCausesKeepTheFirstFourCausesUnfolded) {
  using namespace auv::firmware;
  EXPECT_EQ(wire_causes(kCauseSimulatorHeartbeat | kCauseTime | kCauseBusConflict),
            kCauseSimulatorHeartbeat);
  EXPECT_EQ(wire_causes(kCauseTime), 0U);
  EXPECT_EQ(wire_causes(kCauseNavUncertainty), 0U);
  EXPECT_EQ(wire_causes(kCauseTopsideHeartbeat | kCauseSensor | kCauseNonFinite),
            kCauseTopsideHeartbeat | kCauseSensor | kCauseNonFinite);
}

}  // namespace
