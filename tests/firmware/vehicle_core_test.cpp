// VehicleCore without CAN: typed samples and commands in, setpoints, replies and status values
// out (vehicle_core.hpp). No frame, codec or bus is involved; the CAN adapter's behaviour is
// tested through LoopBench (can_adapter_test.cpp, fault_matrix_test.cpp).
#include "auv/firmware/core/vehicle_core.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "auv/control/reference.hpp"
#include "auv/firmware/core/config.hpp"

namespace {

using auv::firmware::AhrsMotionSample;
using auv::firmware::AhrsSample;
using auv::firmware::CoreInputs;
using auv::firmware::CoreOutputs;
using auv::firmware::DepthSample;
using auv::firmware::DvlSample;
using auv::firmware::FailsafeAction;
using auv::firmware::FirmwareConfig;
using auv::firmware::ForceSource;
using auv::firmware::HeartbeatSeen;
using auv::firmware::LoopEvent;
using auv::firmware::LoopEventKind;
using auv::firmware::Mode;
using auv::firmware::PeerNode;
using auv::firmware::PositionFix;
using auv::firmware::RejectCount;
using auv::firmware::StopReason;
using auv::firmware::TimeNs;
using auv::firmware::VehicleCore;
namespace proto = auv::proto;

/// The shipped config with the hold estimator, every sensor required and one sample trusting a
/// sensor (as LoopBench's default_config(): the core's rules, not the estimator, are tested).
FirmwareConfig core_config() {
  FirmwareConfig cfg;
  std::string err;
  if (!auv::firmware::load_config(AUV_FW_DEFAULT_CONFIG, cfg, err)) {
    std::abort();
  }
  cfg.sensors.velocity_policy = auv::firmware::VelocityPolicy::kHold;
  cfg.sensors.required.fill(true);
  cfg.sensors.plausibility.confirm_samples = 1;
  return cfg;
}

/// The core and its inputs; step() runs one step at now and advances one period.
struct CoreBench {
  explicit CoreBench(const FirmwareConfig& cfg)
      : core(cfg), period_ns(auv::hal::ms_to_ns(cfg.loop.period_ms)) {}

  /// Fresh samples of the sensors at now (a vehicle at rest at depth_m), and, unless
  /// `heartbeat` is false, the simulator's heartbeat.
  void sensors(double depth_m = 1.0, bool dvl = true, bool depth = true, bool heartbeat = true) {
    in.push_sample(AhrsSample{now, 0.1, 0.0, true});
    in.push_sample(AhrsMotionSample{now, 0.0, 0.0, 0.0, true});
    if (depth) {
      in.push_sample(DepthSample{now, depth_m, true});
    }
    if (dvl) {
      in.push_sample(DvlSample{now, 0.0, 0.0, 0.0, true, false});
    }
    in.push_sample(PositionFix{now, 0.0, 0.0, true});
    if (heartbeat) {
      in.push_sample(HeartbeatSeen{PeerNode::kSimulator});
    }
  }
  void command(proto::CommandCode code, std::uint32_t nonce = 0) {
    in.push_command(proto::Command{code, 0, 0, nonce, 0});
  }
  const CoreOutputs& step() {
    const CoreOutputs& out = core.step(in, now);
    in.clear();
    now += period_ns;
    return out;
  }
  const CoreOutputs& healthy_step(double depth_m = 1.0) {
    sensors(depth_m);
    return step();
  }
  /// The arm handshake: request, challenge, confirm with its nonce. True when armed.
  bool arm() {
    command(proto::CommandCode::kArm);
    const CoreOutputs& challenge = healthy_step();
    if (challenge.reply_count != 1 ||
        challenge.replies[0].outcome != proto::CommandOutcome::kChallenge) {
      return false;
    }
    command(proto::CommandCode::kArmConfirm, challenge.replies[0].nonce);
    return healthy_step().mode == Mode::kArmed;
  }
  /// Events waiting in the ring, oldest first, of one kind.
  int count_events(LoopEventKind kind, LoopEvent* last = nullptr) {
    int n = 0;
    LoopEvent e;
    while (core.events().try_pop(e)) {
      if (e.kind == kind) {
        ++n;
        if (last != nullptr) {
          *last = e;
        }
      }
    }
    return n;
  }

  VehicleCore core;
  TimeNs period_ns;
  TimeNs now = 0;
  // Value-initialized; the Commands inside take their CommandCode member default (kHold), not 0,
  // which clang-tidy 22's check does not see (a false positive):
  CoreInputs in{};  // NOLINT(bugprone-invalid-enum-default-initialization)
};

bool all_zero(const CoreOutputs& out) {
  return out.thrust_n.size() > 0 && out.thrust_n.isZero(0.0);
}

TEST(VehicleCore, DisarmedPublishesZeroDisarmedSetpoints) {
  CoreBench b(core_config());
  for (int i = 0; i < 3; ++i) {
    const CoreOutputs& out = b.healthy_step();
    EXPECT_EQ(out.mode, Mode::kDisarmed);
    EXPECT_EQ(out.force, ForceSource::kZero);
    EXPECT_FALSE(out.armed);
    EXPECT_TRUE(all_zero(out));
    EXPECT_EQ(out.saturated_mask, 0U);
    EXPECT_TRUE(out.healthy);
    EXPECT_EQ(out.reply_count, 0U);
  }
  EXPECT_EQ(b.core.counters().steps, 3U);
  EXPECT_EQ(static_cast<std::size_t>(b.core.outputs().thrust_n.size()), b.core.allocator().count());
}

TEST(VehicleCore, ArmHandshakeChallengesThenArmsOnlyWithTheNonce) {
  CoreBench b(core_config());
  (void)b.healthy_step();
  b.command(proto::CommandCode::kArm);
  const CoreOutputs& challenge = b.healthy_step();
  ASSERT_EQ(challenge.reply_count, 1U);
  EXPECT_EQ(challenge.replies[0].outcome, proto::CommandOutcome::kChallenge);
  EXPECT_EQ(challenge.mode, Mode::kDisarmed);  // a request arms nothing
  const std::uint32_t nonce = challenge.replies[0].nonce;

  b.command(proto::CommandCode::kArmConfirm, (nonce + 1U) & 0xFFFFFFU);  // wrong nonce
  const CoreOutputs& wrong = b.healthy_step();
  ASSERT_EQ(wrong.reply_count, 1U);
  EXPECT_NE(wrong.replies[0].outcome, proto::CommandOutcome::kAccepted);
  EXPECT_EQ(wrong.mode, Mode::kDisarmed);

  b.command(proto::CommandCode::kArmConfirm, nonce);  // the challenge was cancelled
  EXPECT_EQ(b.healthy_step().mode, Mode::kDisarmed);

  ASSERT_TRUE(b.arm());
  const CoreOutputs& armed = b.core.outputs();
  EXPECT_EQ(armed.replies[0].outcome, proto::CommandOutcome::kAccepted);
  EXPECT_TRUE(armed.armed);
  EXPECT_EQ(armed.force, ForceSource::kHoldPose);
  EXPECT_FALSE(armed.tracking);
  LoopEvent e;
  EXPECT_EQ(b.count_events(LoopEventKind::kModeChange, &e), 1);
  EXPECT_EQ(e.from, Mode::kDisarmed);
  EXPECT_EQ(e.to, Mode::kArmed);
}

TEST(VehicleCore, ArmRequestWithoutSensorsIsRefusedUnhealthy) {
  CoreBench b(core_config());
  (void)b.step();  // no samples: every required sensor missing
  b.command(proto::CommandCode::kArm);
  const CoreOutputs& out = b.step();
  ASSERT_EQ(out.reply_count, 1U);
  EXPECT_EQ(out.replies[0].outcome, proto::CommandOutcome::kRefusedUnhealthy);
  EXPECT_NE(out.replies[0].causes & auv::firmware::kCauseSensor, 0U);
  EXPECT_EQ(out.mode, Mode::kDisarmed);
  EXPECT_FALSE(out.healthy);
}

TEST(VehicleCore, StartTrajectoryTracksAndDisarmZeroes) {
  CoreBench b(core_config());
  (void)b.healthy_step();
  ASSERT_TRUE(b.arm());
  b.command(proto::CommandCode::kStartTrajectory);
  const CoreOutputs& track = b.healthy_step();
  EXPECT_EQ(track.mode, Mode::kArmed);
  EXPECT_TRUE(track.tracking);
  EXPECT_EQ(track.force, ForceSource::kTrack);
  EXPECT_TRUE(track.armed);
  b.command(proto::CommandCode::kHold);
  EXPECT_EQ(b.healthy_step().force, ForceSource::kHoldPose);
  b.command(proto::CommandCode::kDisarm);
  const CoreOutputs& off = b.healthy_step();
  EXPECT_EQ(off.mode, Mode::kDisarmed);
  EXPECT_EQ(off.force, ForceSource::kZero);
  EXPECT_FALSE(off.armed);
  EXPECT_TRUE(all_zero(off));
}

// The trajectory is relative to the pose at start (as missions are relative to home): its first
// reference is the estimated position at the start plus the trajectory's own start, not the
// absolute origin (a vehicle at 1 m depth starting the spiral gets no 1 m jump).
TEST(VehicleCore, StartAnchorsTheTrajectoryAtTheEstimatedPosition) {
  CoreBench b(core_config());
  for (int i = 0; i < 5; ++i)
    (void)b.healthy_step(1.0);
  ASSERT_TRUE(b.arm());
  b.command(proto::CommandCode::kStartTrajectory);
  const CoreOutputs& out = b.healthy_step(1.0);
  ASSERT_TRUE(out.tracking);
  ASSERT_EQ(out.reply_count, 1U);
  EXPECT_EQ(out.replies[0].outcome, proto::CommandOutcome::kAccepted);
  const auto& r = b.core.last();
  EXPECT_NEAR(r.estimate.pose(2), 1.0, 0.05);
  EXPECT_NEAR(r.reference.pos(2), r.estimate.pose(2), 0.05);  // spiral: starts at its origin
  EXPECT_NEAR(r.reference.pos(0), r.estimate.pose(0), 0.05);
  EXPECT_NEAR(r.reference.pos(1), r.estimate.pose(1), 0.05);
}

// A trajectory whose first reference lies farther from the estimate than
// failsafe.start_max_distance_m is refused with its own reason and not started; within the
// limit it starts, offset from the estimate by the trajectory's own start.
TEST(VehicleCore, StartFartherThanTheLimitIsRefusedTooFar) {
  FirmwareConfig cfg = core_config();
  cfg.trajectory.kind = auv::control::TrajectoryKind::kDepthYaw;
  cfg.trajectory.depth_yaw.depth_start_m = 3.0;  // 3 m below the pose at start
  cfg.failsafe.start_max_distance_m = 1.0;
  {
    CoreBench b(cfg);
    for (int i = 0; i < 5; ++i)
      (void)b.healthy_step(1.0);
    ASSERT_TRUE(b.arm());
    b.command(proto::CommandCode::kStartTrajectory);
    const CoreOutputs& out = b.healthy_step(1.0);
    ASSERT_EQ(out.reply_count, 1U);
    EXPECT_EQ(out.replies[0].outcome, proto::CommandOutcome::kRefusedTooFar);
    EXPECT_FALSE(out.tracking);
    EXPECT_EQ(out.force, ForceSource::kHoldPose);
    EXPECT_EQ(b.core.counters().start_too_far, 1U);
  }
  cfg.failsafe.start_max_distance_m = 5.0;
  CoreBench b(cfg);
  for (int i = 0; i < 5; ++i)
    (void)b.healthy_step(1.0);
  ASSERT_TRUE(b.arm());
  b.command(proto::CommandCode::kStartTrajectory);
  const CoreOutputs& out = b.healthy_step(1.0);
  ASSERT_EQ(out.reply_count, 1U);
  EXPECT_EQ(out.replies[0].outcome, proto::CommandOutcome::kAccepted);
  EXPECT_TRUE(out.tracking);
  EXPECT_NEAR(b.core.last().reference.pos(2), b.core.last().estimate.pose(2) + 3.0, 0.05);
}

// The allocation runs once, on the chosen force: the report's achieved force is exactly the
// allocation of the requested one, and the saturation mask names the axes it fell short on.
TEST(VehicleCore, ChosenForceIsAllocatedOnceAndItsSaturationReported) {
  FirmwareConfig cfg = core_config();
  for (std::size_t i = 0; i < cfg.allocation.count; ++i) {
    cfg.allocation.thrusters[i].max_thrust_n = 0.5;  // any real correction saturates
  }
  CoreBench b(cfg);
  (void)b.healthy_step(1.0);
  ASSERT_TRUE(b.arm());                          // holds the pose at 1.0 m
  const CoreOutputs& out = b.healthy_step(1.3);  // 0.3 m too deep: heave correction
  const auto& r = b.core.last();
  ASSERT_EQ(out.force, ForceSource::kHoldPose);
  EXPECT_EQ(r.requested, r.control.force);
  const auv::firmware::AllocationResult again = b.core.allocator().allocate(r.requested);
  EXPECT_EQ(r.allocation.achieved, again.achieved);
  EXPECT_EQ(r.allocation.saturated_mask, again.saturated_mask);
  EXPECT_NE(again.saturated_mask, 0U);
  const std::uint8_t mask = auv::firmware::axis_saturation_mask(r.requested, r.allocation.achieved,
                                                                cfg.controller.windup_tolerance_n);
  EXPECT_EQ(out.saturated_mask, mask);
  EXPECT_NE(out.saturated_mask & (1U << auv::control::kDofZ), 0U);
  EXPECT_TRUE(out.armed);

  b.command(proto::CommandCode::kDisarm);
  EXPECT_EQ(b.healthy_step(1.3).saturated_mask, 0U);  // nothing is driven, nothing saturates
}

// The time-delay estimate of TDC and GSTA+TDE pairs each period's acceleration with the force the
// thrusters delivered over it (ThrusterModel's mean of the saturated, lagged thrust), per axis,
// never with the controller's request: with saturated heave thrusters the two differ, and the
// estimate Hhat_k = Delta (F_{k-d-1} - Mbar dxi2_{k-d}) must match the delivered force.
TEST(VehicleCore, TimeDelayEstimateLearnsTheDeliveredNotTheRequestedForce) {
  for (const auv::control::ControllerKind kind :
       {auv::control::ControllerKind::kTdc, auv::control::ControllerKind::kGstaTde}) {
    FirmwareConfig cfg = core_config();
    cfg.controller.kind = kind;
    cfg.allocation.thrusters[0].max_thrust_n = 20.0;  // heave saturates on any real correction
    cfg.allocation.thrusters[1].max_thrust_n = 20.0;
    CoreBench b(cfg);
    (void)b.healthy_step(1.0);
    ASSERT_TRUE(b.arm());  // the arming step resets the controller: history slot 0
    std::vector<auv::firmware::StepReport> steps{b.core.last()};
    for (int i = 0; i < 12; ++i) {
      (void)b.healthy_step(1.3);  // 0.3 m too deep: a heave request far above 40 N
      steps.push_back(b.core.last());
    }
    const auto d = static_cast<std::size_t>(
        std::lround(cfg.controller.tde_delay_s / (cfg.loop.period_ms * 1e-3)));
    const auv::control::Vec4 delta = kind == auv::control::ControllerKind::kTdc
                                         ? auv::control::Vec4::Ones()
                                         : cfg.controller.delta;
    const double dt_s = cfg.loop.period_ms * 1e-3;
    int saturated = 0;
    for (std::size_t k = d + 2; k < steps.size(); ++k) {
      const auv::firmware::StepReport& acc_step = steps[k - d];
      const auv::control::Vec4 dxi2 =
          acc_step.estimate.has_body_acc
              ? acc_step.estimate.body_acc
              : auv::control::Vec4(
                    (acc_step.estimate.body_vel - steps[k - d - 1].estimate.body_vel) / dt_s);
      const auv::control::Vec4 mbar_a = cfg.controller.mbar.cwiseProduct(dxi2);
      const auv::firmware::StepReport& f_step = steps[k - d - 1];
      const auv::control::Vec4 from_delivered = delta.cwiseProduct(f_step.delivered - mbar_a);
      const auv::control::Vec4 from_requested = delta.cwiseProduct(f_step.requested - mbar_a);
      EXPECT_TRUE(steps[k].control.tde_estimate.isApprox(from_delivered, 1e-9))
          << "kind " << static_cast<int>(kind) << " step " << k;
      if (std::abs(f_step.requested(auv::control::kDofZ) - f_step.delivered(auv::control::kDofZ)) >
          1.0) {
        ++saturated;
        EXPECT_FALSE(steps[k].control.tde_estimate.isApprox(from_requested, 1e-3));
      }
    }
    EXPECT_GT(saturated, 3) << "the test needs saturated periods";
  }
}

TEST(VehicleCore, StaleRequiredSensorEntersFailsafeWithZeroThrust) {
  FirmwareConfig cfg = core_config();
  cfg.failsafe.action = FailsafeAction::kZeroThrust;
  CoreBench b(cfg);
  (void)b.healthy_step();
  ASSERT_TRUE(b.arm());
  (void)b.count_events(LoopEventKind::kModeChange);
  // Depth stops (timeout 250 ms): armed until the timeout, then the failsafe.
  int steps = 0;
  while (b.core.outputs().mode == Mode::kArmed && steps < 20) {
    b.sensors(1.0, true, /*depth=*/false);
    (void)b.step();
    ++steps;
  }
  const CoreOutputs& out = b.core.outputs();
  EXPECT_EQ(out.mode, Mode::kFailsafe);
  EXPECT_GE(steps, 5);
  EXPECT_LE(steps, 7);
  EXPECT_NE(out.failsafe_causes & auv::firmware::kCauseSensor, 0U);
  EXPECT_EQ(out.force, ForceSource::kZero);
  EXPECT_FALSE(out.armed);
  EXPECT_TRUE(all_zero(out));
  EXPECT_EQ(out.sensor_failures, 1U);
  LoopEvent e;
  ASSERT_EQ(b.count_events(LoopEventKind::kModeChange, &e), 1);
  EXPECT_EQ(e.to, Mode::kFailsafe);
  EXPECT_NE(e.failed_sensors, 0U);

  // Latched: fresh samples do not re-arm; a disarm clears it.
  EXPECT_EQ(b.healthy_step().mode, Mode::kFailsafe);
  b.command(proto::CommandCode::kDisarm);
  EXPECT_EQ(b.healthy_step().mode, Mode::kDisarmed);
}

TEST(VehicleCore, FailsafeWithDepthHoldsTheEntryDepthWithHeaveOnly) {
  FirmwareConfig cfg = core_config();
  cfg.failsafe.action = FailsafeAction::kHoldDepth;
  CoreBench b(cfg);
  (void)b.healthy_step();
  ASSERT_TRUE(b.arm());
  // The DVL stops (timeout 1000 ms); depth stays fresh.
  int steps = 0;
  while (b.core.outputs().mode == Mode::kArmed && steps < 40) {
    b.sensors(1.0, /*dvl=*/false);
    (void)b.step();
    ++steps;
  }
  ASSERT_EQ(b.core.outputs().mode, Mode::kFailsafe);
  b.sensors(1.4, false);  // sinking 0.4 m below the entry depth
  const CoreOutputs& out = b.step();
  const auto& r = b.core.last();
  EXPECT_EQ(out.force, ForceSource::kHoldDepth);
  EXPECT_TRUE(out.armed);
  EXPECT_EQ(r.requested(auv::control::kDofX), 0.0);
  EXPECT_EQ(r.requested(auv::control::kDofY), 0.0);
  EXPECT_EQ(r.requested(auv::control::kDofYaw), 0.0);
  EXPECT_LT(r.requested(auv::control::kDofZ), 0.0);  // z down: push up
  EXPECT_FALSE(all_zero(out));
}

TEST(VehicleCore, SimulatorHeartbeatLossEntersFailsafe) {
  const FirmwareConfig cfg = core_config();
  ASSERT_TRUE(cfg.heartbeat.require_simulator);
  CoreBench b(cfg);
  (void)b.healthy_step();
  ASSERT_TRUE(b.arm());
  const TimeNs timeout_ns = auv::hal::ms_to_ns(cfg.heartbeat.simulator_timeout_ms);
  const TimeNs last_heartbeat_ns = b.now - b.period_ns;
  while (b.now - last_heartbeat_ns <= timeout_ns) {
    b.sensors(1.0, true, true, /*heartbeat=*/false);
    ASSERT_EQ(b.step().mode, Mode::kArmed);
  }
  b.sensors(1.0, true, true, false);
  const CoreOutputs& out = b.step();
  EXPECT_EQ(out.mode, Mode::kFailsafe);
  EXPECT_EQ(out.failsafe_causes, auv::firmware::kCauseSimulatorHeartbeat);
}

TEST(VehicleCore, NewTimeBaseForgetsTheSamplesAndFailsSafe) {
  CoreBench b(core_config());
  (void)b.healthy_step();
  ASSERT_TRUE(b.arm());
  (void)b.count_events(LoopEventKind::kTimeBaseRestart);
  b.in.time_base_restart = true;
  const CoreOutputs& out = b.step();  // no samples of the new time base yet
  EXPECT_EQ(out.mode, Mode::kFailsafe);
  EXPECT_FALSE(out.healthy);
  EXPECT_EQ(out.uptime_ns, 0);
  EXPECT_EQ(b.count_events(LoopEventKind::kTimeBaseRestart), 1);
}

TEST(VehicleCore, RejectSummaryAddsTheAdaptersCountsToTheCores) {
  CoreBench b(core_config());
  b.in.link_rejects[static_cast<std::size_t>(RejectCount::kBadCrc)] = 3;
  b.command(proto::CommandCode::kStartTrajectory);  // disarmed: refused by the mode rules
  b.sensors();
  (void)b.step();
  LoopEvent e;
  ASSERT_EQ(b.count_events(LoopEventKind::kRejectSummary, &e), 1);
  EXPECT_EQ(e.counts[static_cast<std::size_t>(RejectCount::kBadCrc)], 3U);
  EXPECT_EQ(e.counts[static_cast<std::size_t>(RejectCount::kCommand)], 1U);
}

TEST(VehicleCore, ShutdownDisarmsWithZeroSetpointsAndAStopEvent) {
  CoreBench b(core_config());
  (void)b.healthy_step();
  ASSERT_TRUE(b.arm());
  (void)b.count_events(LoopEventKind::kStop);
  const CoreOutputs& out = b.core.shutdown(StopReason::kSignal);
  EXPECT_FALSE(out.armed);
  EXPECT_TRUE(all_zero(out));
  EXPECT_EQ(b.core.modes().mode(), Mode::kDisarmed);
  LoopEvent e;
  ASSERT_EQ(b.count_events(LoopEventKind::kStop, &e), 1);
  EXPECT_EQ(e.stop, StopReason::kSignal);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Navigation without a position fix, and the uncertainty policy ([failsafe] uncertainty_*)
// ---------------------------------------------------------------------------------------------

/// The shipped config with the navigation filter (its default estimator) and the shipped
/// required sensors (depth, AHRS): a vehicle at rest that has no position system.
FirmwareConfig filter_config() {
  FirmwareConfig cfg;
  std::string err;
  if (!auv::firmware::load_config(AUV_FW_DEFAULT_CONFIG, cfg, err)) {
    std::abort();
  }
  return cfg;
}

/// One period of a vehicle at rest at 1 m depth: AHRS and AhrsMotion every 10 ms, depth, and
/// the DVL unless `dvl` is false; never a position fix.
void rest_samples(CoreBench& b, bool dvl) {
  for (TimeNs t = b.now - TimeNs{40'000'000}; t <= b.now; t += 10'000'000) {
    b.in.push_sample(AhrsSample{t, 0.1, 0.0, true});
    b.in.push_sample(AhrsMotionSample{t, 0.0, 0.0, 0.0, true});
  }
  b.in.push_sample(DepthSample{b.now, 1.0, true});
  if (dvl) {
    b.in.push_sample(DvlSample{b.now, 0.0, 0.0, 0.0, true, false});
  }
  b.in.push_sample(HeartbeatSeen{PeerNode::kSimulator});
}

/// Steps at rest for `steps` periods; then arms (the handshake) and starts the trajectory.
bool arm_and_start_without_fix(CoreBench& b, int steps) {
  b.now = 1'000'000'000;
  for (int i = 0; i < steps; ++i) {
    rest_samples(b, true);
    b.step();
  }
  b.command(proto::CommandCode::kArm);
  rest_samples(b, true);
  const CoreOutputs& challenge = b.step();
  if (challenge.reply_count != 1 ||
      challenge.replies[0].outcome != proto::CommandOutcome::kChallenge) {
    return false;
  }
  b.command(proto::CommandCode::kArmConfirm, challenge.replies[0].nonce);
  rest_samples(b, true);
  if (b.step().mode != Mode::kArmed) {
    return false;
  }
  b.command(proto::CommandCode::kStartTrajectory);
  rest_samples(b, true);
  return b.step().tracking;
}

// DVL, AHRS and depth alone arm: the filter starts at x, y = 0 (the nav frame's origin) and its
// health is dead_reckoning, which is usable (no failsafe, no refusal).
TEST(VehicleCoreNavigation, ArmsAndTracksWithoutAPositionFix) {
  CoreBench b(filter_config());
  ASSERT_TRUE(arm_and_start_without_fix(b, 20));
  const auto& nav = b.core.front_end().nav_output();
  EXPECT_EQ(nav.health, auv::firmware::NavHealth::kDeadReckoning);
  EXPECT_FALSE(nav.absolute_position);
  EXPECT_EQ(b.core.front_end().nav_filter().counters().started_without_fix, 1U);
  EXPECT_NEAR(b.core.last().estimate.pose(0), 0.0, 1e-3);
  EXPECT_NEAR(b.core.last().estimate.pose(1), 0.0, 1e-3);
  EXPECT_TRUE(b.core.last().health.healthy());
}

/// Runs the DVL-less dead reckoning after the start until the policy has acted (or 60 s).
void lose_the_dvl(CoreBench& b) {
  for (int i = 0; i < 1200 && b.core.counters().uncertainty_triggers == 0; ++i) {
    rest_samples(b, false);
    b.step();
  }
  rest_samples(b, false);
  b.step();
}

// Policy "hold": once the horizontal 1-sigma passes the bound the vehicle stops following the
// trajectory and holds a pose, still armed; the crossing is counted and logged once.
TEST(VehicleCoreNavigation, UncertaintyPolicyHoldStopsTheTrajectory) {
  FirmwareConfig cfg = filter_config();
  cfg.failsafe.uncertainty_policy = auv::firmware::UncertaintyPolicy::kHold;
  cfg.failsafe.uncertainty_bound_m = 0.03;
  CoreBench b(cfg);
  ASSERT_TRUE(arm_and_start_without_fix(b, 20));
  (void)b.count_events(LoopEventKind::kUncertainty);
  lose_the_dvl(b);
  EXPECT_EQ(b.core.counters().uncertainty_triggers, 1U);
  EXPECT_GT(b.core.front_end().nav_output().position_sigma_m, 0.027);
  EXPECT_EQ(b.core.outputs().mode, Mode::kArmed);
  EXPECT_FALSE(b.core.outputs().tracking);
  EXPECT_EQ(b.core.outputs().force, ForceSource::kHoldPose);
  LoopEvent e;
  EXPECT_EQ(b.count_events(LoopEventKind::kUncertainty, &e), 1);
  EXPECT_EQ(e.policy, auv::firmware::UncertaintyPolicy::kHold);
  EXPECT_GT(e.value, 0.03);
}

// The policy acts only once the sigma has stayed above the bound for uncertainty_persist_ms
// (a transient, e.g. the start on a 1 Hz DVL, is not a navigation loss): with 1000 ms the
// vehicle keeps tracking for a second after the crossing; with 0 it holds at the crossing.
TEST(VehicleCoreNavigation, UncertaintyPolicyWaitsForThePersistence) {
  for (const double persist_ms : {0.0, 1000.0}) {
    FirmwareConfig cfg = filter_config();
    cfg.failsafe.uncertainty_policy = auv::firmware::UncertaintyPolicy::kHold;
    cfg.failsafe.uncertainty_bound_m = 0.03;
    cfg.failsafe.uncertainty_persist_ms = persist_ms;
    CoreBench b(cfg);
    ASSERT_TRUE(arm_and_start_without_fix(b, 20));
    TimeNs above_ns = -1;
    TimeNs acted_ns = -1;
    for (int i = 0; i < 1500 && acted_ns < 0; ++i) {
      rest_samples(b, false);
      b.step();
      if (above_ns < 0 && b.core.front_end().nav_output().position_sigma_m > 0.03) {
        above_ns = b.now;
      }
      if (b.core.counters().uncertainty_triggers > 0) {
        acted_ns = b.now;
      } else {
        EXPECT_TRUE(b.core.outputs().tracking) << "persist " << persist_ms << " step " << i;
      }
    }
    ASSERT_GE(above_ns, 0) << persist_ms;
    ASSERT_GE(acted_ns, 0) << persist_ms;
    EXPECT_GE(acted_ns - above_ns, static_cast<TimeNs>(persist_ms * 1e6)) << persist_ms;
    EXPECT_LE(acted_ns - above_ns, static_cast<TimeNs>(persist_ms * 1e6) + 50'000'000)
        << persist_ms;
    EXPECT_FALSE(b.core.outputs().tracking);
  }
}

// Policy "surface": the failsafe with cause nav_uncertainty, ascending with the heave-only PD
// (an upward force at 1 m depth), whatever failsafe.action says.
TEST(VehicleCoreNavigation, UncertaintyPolicySurfaceEntersFailsafeAndAscends) {
  FirmwareConfig cfg = filter_config();
  cfg.failsafe.uncertainty_policy = auv::firmware::UncertaintyPolicy::kSurface;
  cfg.failsafe.uncertainty_bound_m = 0.03;
  cfg.failsafe.action = FailsafeAction::kZeroThrust;
  CoreBench b(cfg);
  ASSERT_TRUE(arm_and_start_without_fix(b, 20));
  lose_the_dvl(b);
  EXPECT_EQ(b.core.outputs().mode, Mode::kFailsafe);
  EXPECT_NE(b.core.modes().failsafe_causes() & auv::firmware::kCauseNavUncertainty, 0U);
  EXPECT_EQ(b.core.outputs().force, ForceSource::kHoldDepth);
  EXPECT_LT(b.core.last().requested(2), 0.0);  // z down: negative F_w ascends
}

// Policy "none" only reports: the crossing is counted, the trajectory goes on.
TEST(VehicleCoreNavigation, UncertaintyPolicyNoneOnlyReports) {
  FirmwareConfig cfg = filter_config();
  cfg.failsafe.uncertainty_policy = auv::firmware::UncertaintyPolicy::kNone;
  cfg.failsafe.uncertainty_bound_m = 0.03;
  CoreBench b(cfg);
  ASSERT_TRUE(arm_and_start_without_fix(b, 20));
  lose_the_dvl(b);
  EXPECT_EQ(b.core.counters().uncertainty_triggers, 1U);
  EXPECT_TRUE(b.core.outputs().tracking);
}

// Policy "slow": above the bound the trajectory's time runs at slow_factor, so the reference
// falls behind the full-rate one while the vehicle keeps tracking.
TEST(VehicleCoreNavigation, UncertaintyPolicySlowDelaysTheReference) {
  FirmwareConfig cfg = filter_config();
  cfg.failsafe.uncertainty_policy = auv::firmware::UncertaintyPolicy::kSlow;
  cfg.failsafe.uncertainty_bound_m = 0.03;
  cfg.failsafe.slow_factor = 0.5;
  CoreBench b(cfg);
  ASSERT_TRUE(arm_and_start_without_fix(b, 20));
  const TimeNs start_ns = b.now - b.period_ns;  // the start-trajectory step
  lose_the_dvl(b);
  for (int i = 0; i < 20; ++i) {
    rest_samples(b, false);
    b.step();
  }
  EXPECT_TRUE(b.core.outputs().tracking);
  const double elapsed_s = auv::hal::ns_to_s(b.now - b.period_ns - start_ns);
  const auto full = auv::control::sample_trajectory(cfg.trajectory, elapsed_s);
  const auto& ref = b.core.last().reference;
  EXPECT_GT((ref.pos - full.pos).norm(), 0.01);
  // 20 slowed periods at half rate: the reference is 0.5 s behind, within one period.
  const auto behind = auv::control::sample_trajectory(cfg.trajectory, elapsed_s - 0.5);
  EXPECT_LT((ref.pos - behind.pos).norm(), (full.pos - behind.pos).norm());
}
