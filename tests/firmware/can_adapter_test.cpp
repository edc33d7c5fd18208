// CanAdapter end to end over the in-process virtual bus: frames in, setpoints and telemetry
// out, modes and failsafes with their counters.
#include "auv/firmware/can/can_adapter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "loop_harness.hpp"

namespace {

using auv::firmware::FailsafeAction;
using auv::firmware::FirmwareConfig;
using auv::firmware::Mode;
using auv::firmware::SensorId;
using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
namespace proto = auv::proto;

/// Runs healthy periods, arms, starts the trajectory; the bench is then tracking.
void arm_and_track(LoopBench& b) {
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(b.healthy_step());
  ASSERT_TRUE(b.arm());
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.loop().last().mode, Mode::kArmed);
  b.send_command(proto::CommandCode::kStartTrajectory);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_TRUE(b.loop().last().tracking);
}

// Disarmed at start-up: zero, disarmed setpoints every step; armed and tracking: thrust flows.
TEST(CanAdapter, DisarmedSendsZeroThenTracksWhenArmed) {
  LoopBench b(default_config());
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_FALSE(b.setpoints(0).armed);
  EXPECT_FALSE(b.any_thrust());
  arm_and_track(b);
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(b.healthy_step());
  EXPECT_TRUE(b.setpoints(0).armed);
  EXPECT_TRUE(b.any_thrust());
  EXPECT_EQ(b.setpoint_frames(), auv::firmware::kSetpointFrames * b.loop().counters().steps);
}

// Arming before any sensor arrived is refused and counted.
TEST(CanAdapter, ArmWithoutSensorsIsRefused) {
  LoopBench b(default_config());
  b.send_heartbeat();
  b.send_command(proto::CommandCode::kArm);
  ASSERT_TRUE(b.step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_EQ(b.loop().modes().counters().commands_rejected, 1U);
}

// Simulator heartbeat lost: failsafe with that cause; hold-depth action drives only the heave
// thrusters (0 and 1) toward the depth latched at entry, setpoints stay armed.
TEST(CanAdapter, HeartbeatLossEntersFailsafeAndHoldsDepth) {
  LoopBench b(default_config());
  arm_and_track(b);
  // 2.5 s timeout at 50 ms periods: sensors keep coming, heartbeats stop.
  for (int i = 0; i < 60; ++i) {
    b.send_sensors(1.0);
    ASSERT_TRUE(b.step());
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_EQ(b.loop().modes().failsafe_causes(), auv::firmware::kCauseSimulatorHeartbeat);
  EXPECT_EQ(b.loop().modes().counters().simulator_heartbeat_losses, 1U);
  for (int i = 0; i < 5; ++i) {
    b.send_sensors(0.5);  // vehicle rose 0.5 m above the held depth: push down
    ASSERT_TRUE(b.step());
  }
  EXPECT_TRUE(b.setpoints(0).armed);
  EXPECT_GT(b.thrust(0), 0.0);
  EXPECT_GT(b.thrust(1), 0.0);
  for (std::size_t i = 2; i < auv::firmware::kMaxThrusters; ++i) {
    EXPECT_EQ(b.thrust(i), 0.0) << "thruster " << i;
  }
  // A returning heartbeat does not re-arm: failsafe is latched until disarm.
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  b.send_command(proto::CommandCode::kDisarm);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
}

// FailsafeStatus lists the active causes with their ages whatever the mode: disarmed, the lost
// simulator heartbeat is active (not latched) and its age grows 50 ms a step from the step it
// became active; armed, two active causes take turns and the latched ones are listed.
TEST(CanAdapter, FailsafeStatusListsActiveCausesWithTheirAges) {
  using auv::firmware::kCauseSensor;
  using auv::firmware::kCauseSimulatorHeartbeat;
  using Wire = proto::FailsafeCause;
  LoopBench b(default_config());
  b.record_failsafe_status();
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(b.healthy_step());
  for (int i = 0; i < 80; ++i) {
    b.send_sensors(1.0);
    ASSERT_TRUE(b.step());
  }
  const std::vector<proto::FailsafeStatus>& st = b.failsafe_status();
  ASSERT_EQ(st.size(), b.loop().counters().steps);
  std::size_t first = st.size();
  for (std::size_t i = 0; i < st.size() && first == st.size(); ++i) {
    if (st[i].active_causes != 0)
      first = i;
  }
  ASSERT_LT(first, st.size() - 10);
  for (std::size_t i = first; i < st.size(); ++i) {
    EXPECT_EQ(st[i].active_causes, kCauseSimulatorHeartbeat) << i;
    EXPECT_EQ(st[i].latched_causes, 0U) << i;
    EXPECT_EQ(st[i].age_cause, Wire::kSimulatorHeartbeat) << i;
    EXPECT_NEAR(st[i].age_s, 0.05 * static_cast<double>(i - first), 1e-9) << i;
  }
  EXPECT_EQ(st[first - 1].age_cause, Wire::kNone);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);

  LoopBench a(default_config());
  a.record_failsafe_status();
  arm_and_track(a);
  for (int i = 0; i < 70; ++i) {
    a.send_sensors(1.0, /*dvl_lock=*/false);
    ASSERT_TRUE(a.step());
  }
  ASSERT_EQ(a.loop().last().mode, Mode::kFailsafe);
  const proto::FailsafeStatus& x = a.failsafe_status()[a.failsafe_status().size() - 2];
  const proto::FailsafeStatus& y = a.failsafe_status().back();
  EXPECT_EQ(y.active_causes, kCauseSensor | kCauseSimulatorHeartbeat);
  EXPECT_EQ(y.latched_causes & kCauseSensor, kCauseSensor);
  EXPECT_NE(x.age_cause, y.age_cause);
  EXPECT_TRUE(y.age_cause == Wire::kSensor || y.age_cause == Wire::kSimulatorHeartbeat);
  EXPECT_GT(y.age_s, 0.0);
}

// With action zero_thrust, failsafe sends disarmed, all-zero setpoints.
TEST(CanAdapter, ZeroThrustActionStopsEveryThruster) {
  FirmwareConfig cfg = default_config();
  cfg.failsafe.action = FailsafeAction::kZeroThrust;
  LoopBench b(cfg);
  arm_and_track(b);
  for (int i = 0; i < 60; ++i) {
    b.send_sensors(0.5);
    ASSERT_TRUE(b.step());
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_FALSE(b.setpoints(0).armed);
  EXPECT_FALSE(b.any_thrust());
}

// DVL loses bottom lock: degraded (velocity held) until dvl_timeout_ms, then failsafe with the
// sensor cause; invalid samples and the failure are counted.
TEST(CanAdapter, DvlDropoutEntersFailsafeAfterTimeout) {
  LoopBench b(default_config());
  arm_and_track(b);
  int steps_until_failsafe = 0;
  for (int i = 0; i < 40 && b.loop().last().mode == Mode::kArmed; ++i) {
    b.send_sensors(1.0, /*dvl_lock=*/false);
    b.send_heartbeat();
    ASSERT_TRUE(b.step());
    ++steps_until_failsafe;
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_EQ(b.loop().modes().failsafe_causes(), auv::firmware::kCauseSensor);
  // dvl_timeout_ms = 1000 at 50 ms: the 21st step after the last valid sample.
  EXPECT_EQ(steps_until_failsafe, 21);
  EXPECT_EQ(b.loop().front_end().counters(SensorId::kDvl).invalid,
            static_cast<std::uint32_t>(steps_until_failsafe));
  EXPECT_EQ(b.loop().counters().sensor_failures, 1U);
  EXPECT_TRUE(b.setpoints(0).armed);  // hold depth still possible: depth is fresh
}

// A frame with a corrupted CRC is refused, counted, and its value never reaches the estimate.
TEST(CanAdapter, CorruptedCrcIsRejectedAndCounted) {
  LoopBench b(default_config());
  ASSERT_TRUE(b.healthy_step(1.0));
  const auto st = static_cast<std::uint16_t>((b.now_ns() / 1'000'000) % 16384);
  proto::Encoded e = proto::encode(proto::PressureDepth{true, st, 42.0}, 1);
  e.frame.data[0] = static_cast<std::uint8_t>(e.frame.data[0] ^ 0x5AU);
  b.send_raw(e.frame);
  b.send_heartbeat();
  ASSERT_TRUE(b.step());
  EXPECT_EQ(b.loop().receiver().rejected(proto::RejectReason::kBadCrc), 1U);
  EXPECT_DOUBLE_EQ(b.loop().last().estimate.pose(2), 1.0);
}

// The wire cannot carry a NaN (integer signals; the encoder refuses non-finite values), so the
// nearest thing a sender can put in a frame is a raw value outside the signal's range: refused
// with kOutOfRange, counted, not applied.
TEST(CanAdapter, OutOfRangeSignalIsRejected) {
  LoopBench b(default_config());
  ASSERT_TRUE(b.healthy_step(1.0));
  const proto::MessageSpec* spec = proto::find_spec(proto::MessageKind::kPressureDepth, 0);
  ASSERT_NE(spec, nullptr);
  EXPECT_EQ(
      proto::encode(proto::PressureDepth{true, 0, std::numeric_limits<double>::quiet_NaN()}, 0)
          .status,
      proto::EncodeStatus::kNotFinite);
  proto::Encoded e = proto::encode(proto::PressureDepth{true, 0, 1.0}, 1);
  // depth raw is 24 bits from bit 27: set it to the most negative raw value (-8388.608 m).
  std::uint64_t bits = 0;
  for (std::size_t i = 0; i < 8; ++i)
    bits |= std::uint64_t{e.frame.data[i]} << (8U * i);
  bits &= ~(((std::uint64_t{1} << 24) - 1U) << 27);
  bits |= std::uint64_t{1} << (27 + 23);
  for (std::size_t i = 0; i < 8; ++i)
    e.frame.data[i] = static_cast<std::uint8_t>(bits >> (8U * i));
  e.frame.data[0] = proto::detail::frame_crc(proto::data_id(*spec), e.frame);
  b.send_raw(e.frame);
  ASSERT_TRUE(b.step());
  EXPECT_EQ(b.loop().receiver().rejected(proto::RejectReason::kOutOfRange), 1U);
  EXPECT_DOUBLE_EQ(b.loop().last().estimate.pose(2), 1.0);
}

// A flood of unknown IDs is counted; the loop keeps its schedule and keeps tracking.
TEST(CanAdapter, UnknownIdFloodIsCountedAndTrackingContinues) {
  LoopBench b(default_config());
  arm_and_track(b);
  for (int step = 0; step < 5; ++step) {
    for (int i = 0; i < 600; ++i) {
      auv::proto::CanFrame junk;
      junk.id = 0x555;
      junk.len = 8;
      b.send_raw(junk);
    }
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_EQ(b.loop().receiver().rejected(proto::RejectReason::kUnknownId), 3000U);
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_TRUE(b.loop().last().tracking);
}

// A repeated rolling counter (a replayed or stuck frame) is refused.
TEST(CanAdapter, RepeatedCounterIsRejected) {
  LoopBench b(default_config());
  ASSERT_TRUE(b.healthy_step());
  const proto::Encoded e = proto::encode(proto::PressureDepth{true, 0, 3.0}, 7);
  b.send_raw(e.frame);
  b.send_raw(e.frame);
  ASSERT_TRUE(b.step());
  EXPECT_EQ(b.loop().receiver().rejected(proto::RejectReason::kRepeatedCounter), 1U);
}

// Select-controller switches the law while disarmed and is refused while armed; hold stops the
// trajectory and keeps the vehicle armed.
TEST(CanAdapter, SelectControllerAndHoldCommands) {
  LoopBench b(default_config());
  ASSERT_TRUE(b.healthy_step());
  b.send(proto::Command{proto::CommandCode::kSelectController, 3, 0});  // pid
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().controller_kind(), auv::control::ControllerKind::kPid);
  arm_and_track(b);
  b.send(proto::Command{proto::CommandCode::kSelectController, 2, 0});
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().controller_kind(), auv::control::ControllerKind::kPid);
  b.send_command(proto::CommandCode::kHold);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_FALSE(b.loop().last().tracking);
  // A start for an unknown trajectory id is refused and counted.
  b.send(proto::Command{proto::CommandCode::kStartTrajectory, 0, 7});
  ASSERT_TRUE(b.healthy_step());
  EXPECT_FALSE(b.loop().last().tracking);
  EXPECT_EQ(b.loop().counters().bad_trajectory_id, 1U);
}

// Every controller kind can be selected over CAN, by the ids protocol/auv.dbc names (0..5). (An id
// past them cannot reach the loop: the codec refuses it as out of range, tests/hal.)
TEST(CanAdapter, SelectControllerAcceptsEveryControllerKind) {
  LoopBench b(default_config());
  ASSERT_TRUE(b.healthy_step());
  for (const auv::control::ControllerKind kind : auv::control::kAllControllerKinds) {
    b.send(
        proto::Command{proto::CommandCode::kSelectController, static_cast<std::uint8_t>(kind), 0});
    ASSERT_TRUE(b.healthy_step());
    EXPECT_EQ(b.loop().controller_kind(), kind) << auv::control::to_string(kind);
  }
  EXPECT_EQ(b.loop().counters().bad_controller_id, 0U);
}

// Sample times wrap every 16.384 s on the wire; unwrapping picks the latest instant <= now.
TEST(CanAdapter, SampleTimesUnwrapAcrossTheWrap) {
  using auv::firmware::unwrap_sample_time;
  const auv::firmware::TimeNs now = 20'000 * 1'000'000LL;  // 20 s; low bits = 3616 ms
  EXPECT_EQ(unwrap_sample_time(3600, now), 19'984 * 1'000'000LL);
  EXPECT_EQ(unwrap_sample_time(16000, now), 16'000 * 1'000'000LL);
  EXPECT_EQ(unwrap_sample_time(3616, now), now);
}

// The scheduler's statistics reach the wire: one LoopTiming frame with each heartbeat (1 Hz),
// carrying the statistics the loop holds, rounded to us.
TEST(CanAdapter, LoopTimingCarriesTheHeldStatisticsOncePerHeartbeat) {
  FirmwareConfig cfg = default_config();
  LoopBench b(cfg);
  auv::firmware::TimingStats t;
  t.periods = 10;
  t.jitter_mean_ns = 12'400.0;
  t.compute_mean_ns = 1'500.0;
  t.jitter_max_ns = 61'234'567;
  t.compute_max_ns = 4'800'300;
  b.loop().set_timing(t);
  const auto steps_per_heartbeat =
      static_cast<int>(std::lround(cfg.heartbeat.period_ms / cfg.loop.period_ms));
  ASSERT_GT(steps_per_heartbeat, 1);
  for (int i = 0; i < 2 * steps_per_heartbeat; ++i)
    ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop_timing_frames(), 2U);
  EXPECT_EQ(b.loop_timing().jitter_mean_us, 12U);
  EXPECT_EQ(b.loop_timing().compute_mean_us, 2U);
  EXPECT_EQ(b.loop_timing().jitter_max_us, 61235U);
  EXPECT_EQ(b.loop_timing().compute_max_us, 4800U);
  EXPECT_EQ(b.loop().counters().encode_clamped, 0U);
}

// The thruster lag in use reaches the wire once per heartbeat: without ESC telemetry the
// prior (50 ms, source 0) for both groups (docs/firmware.md, "Thruster lag model").
TEST(CanAdapter, ThrusterLagGoesOutOncePerHeartbeat) {
  FirmwareConfig cfg = default_config();
  LoopBench b(cfg);
  const auto steps_per_heartbeat =
      static_cast<int>(std::lround(cfg.heartbeat.period_ms / cfg.loop.period_ms));
  for (int i = 0; i < 2 * steps_per_heartbeat; ++i)
    ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.thruster_lag_frames(), 2U);
  EXPECT_NEAR(b.thruster_lag().heave_tau_ms, cfg.thruster_model.time_constant_s * 1e3, 0.05);
  EXPECT_NEAR(b.thruster_lag().horizontal_tau_ms, cfg.thruster_model.time_constant_s * 1e3, 0.05);
  EXPECT_EQ(b.thruster_lag().heave_source, 0U);
  EXPECT_EQ(b.thruster_lag().horizontal_source, 0U);
  EXPECT_EQ(b.thruster_lag().telemetry_refused, 0U);
}

// Statistics beyond a signal's range go out saturated, and the saturation is counted.
TEST(CanAdapter, LoopTimingSaturatesAndCountsOversizedStatistics) {
  LoopBench b(default_config());
  auv::firmware::TimingStats t;
  t.periods = 10;
  t.jitter_mean_ns = 2'500'000.0;  // 2500 us > 1023 us
  t.jitter_max_ns = 90'000'000;    // 90 ms > 65535 us
  b.loop().set_timing(t);
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.loop_timing_frames(), 1U);
  EXPECT_EQ(b.loop_timing().jitter_mean_us, 1023U);
  EXPECT_EQ(b.loop_timing().jitter_max_us, 65535U);
  EXPECT_EQ(b.loop().counters().encode_clamped, 1U);
}

// --- Time base ---------------------------------------------------------------------------------

constexpr auv::firmware::TimeNs kMs = 1'000'000;

FirmwareConfig dvl_stamped_on_receive(double latency_ms) {
  FirmwareConfig cfg = default_config();
  cfg.time.stamp[static_cast<std::size_t>(SensorId::kDvl)] = {auv::firmware::StampSource::kReceive,
                                                              latency_ms};
  return cfg;
}

/// Every sensor fresh at the bench's time, except the DVL, whose sample_time is a free-running
/// clock 7 s ahead of the firmware's (a sensor that cannot follow TimeSync).
void send_sensors_with_free_running_dvl(LoopBench& b) {
  const auto st = static_cast<std::uint16_t>((b.now_ns() / kMs) % proto::kSampleTimeModulo_ms);
  const auto dvl_st = static_cast<std::uint16_t>((st + 7000U) % proto::kSampleTimeModulo_ms);
  b.send(proto::Ahrs{true, st, 0.1, 0.0});
  b.send(proto::PressureDepth{true, st, 1.0});
  b.send(proto::PositionFix{true, st, 0.0, 0.0});
  b.send(proto::DvlVelocity{true, dvl_st, 0.1, 0.0, 0.0});
  b.send_heartbeat();
}

// Lock-step: a DVL stamped on reception gets the step's time minus its latency whatever its
// frame's sample_time says, and stays usable. Stamped "sensor", the same frames are 9.384 s old
// (16.384 s wrap - 7 s) and the DVL is never usable.
TEST(CanAdapter, ReceiveStampedSensorGetsStepTimeMinusLatencyInLockStep) {
  LoopBench b(dvl_stamped_on_receive(60.0));
  for (int i = 0; i < 5; ++i) {
    send_sensors_with_free_running_dvl(b);
    ASSERT_TRUE(b.step());
  }
  const auto& ages = b.loop().time_base().ages(SensorId::kDvl);
  EXPECT_EQ(ages.samples, 5U);
  EXPECT_EQ(ages.last_age_ns, 60 * kMs);
  EXPECT_EQ(ages.max_age_ns, 60 * kMs);
  EXPECT_EQ(ages.stale_on_arrival, 0U);
  EXPECT_EQ(b.loop().last().health.status[0], auv::firmware::SensorStatus::kOk);
  EXPECT_TRUE(b.loop().last().health.healthy());

  LoopBench s(default_config());
  for (int i = 0; i < 5; ++i) {
    send_sensors_with_free_running_dvl(s);
    ASSERT_TRUE(s.step());
  }
  EXPECT_EQ(s.loop().time_base().ages(SensorId::kDvl).last_age_ns, 9'384 * kMs);
  EXPECT_EQ(s.loop().time_base().ages(SensorId::kDvl).stale_on_arrival, 5U);
  EXPECT_NE(s.loop().last().health.status[0], auv::firmware::SensorStatus::kOk);
  EXPECT_FALSE(s.loop().last().health.healthy());
}

// Real time (poll without stop_at_sync): the reception time is the bus's stamp of the frame
// (SocketCAN: the kernel's), not the step's time. A DVL frame received at 10 s, applied by the
// step at 10.030 s, with a 60 ms latency: sampled at 9.940 s, 90 ms old.
TEST(CanAdapter, ReceiveStampUsesTheFramesReceptionTimeInRealTime) {
  auv::hal::VirtualBus bus;
  auv::hal::VirtualBusNode* vehicle = bus.attach();
  auv::hal::VirtualBusNode* fw_port = bus.attach();
  auv::firmware::CanAdapter loop(dvl_stamped_on_receive(60.0), *fw_port);
  const auv::firmware::TimeNs rx = 10'000 * kMs;
  bus.set_time_ns(rx);
  ASSERT_EQ(vehicle->send(proto::encode(proto::DvlVelocity{true, 1, 0.2, 0.0, 0.0}, 0).frame),
            auv::hal::SendResult::kSent);
  loop.poll(false);
  loop.step(rx + 30 * kMs, 0);
  EXPECT_EQ(loop.time_base().ages(SensorId::kDvl).last_age_ns, 90 * kMs);
  EXPECT_EQ(loop.front_end().counters(SensorId::kDvl).accepted, 1U);
  EXPECT_EQ(loop.last().health.status[0], auv::firmware::SensorStatus::kOk);
}

// The firmware is the time master: TimeSync on the first step, then every sync_period_ms
// (500 ms = 10 steps), each carrying the previous one's step time in us.
TEST(CanAdapter, SendsTimeSyncWithThePreviousTransmissionTime) {
  LoopBench b(default_config());
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.time_sync_frames(), 1U);
  EXPECT_FALSE(b.time_sync().previous_valid);
  for (int i = 0; i < 20; ++i)
    ASSERT_TRUE(b.healthy_step());  // steps at 50 ms .. 1000 ms
  EXPECT_EQ(b.time_sync_frames(), 3U);
  EXPECT_EQ(b.time_sync_step(), 21U);  // the third was sent by the step at 1000 ms
  EXPECT_TRUE(b.time_sync().previous_valid);
  EXPECT_EQ(b.time_sync().sequence, 2U);
  EXPECT_EQ(b.time_sync().previous_time_us, 500'000U);
  EXPECT_EQ(b.loop().time_base().time_syncs_sent(), 3U);
  EXPECT_EQ(b.loop().counters().tx_failures, 0U);
}

// Lock-step time you can trust: one Sync 100 s ahead, or one from the past, starts no step and
// changes nothing but the counter; the run goes on at the next regular Sync.
TEST(CanAdapter, StraySyncStartsNoStep) {
  LoopBench b(default_config());
  arm_and_track(b);
  const auto steps = b.loop().counters().steps;
  const auto now_ms = static_cast<std::uint32_t>(b.now_ns() / 1'000'000);
  for (const std::uint32_t t_ms : {now_ms + 100'000U, now_ms - 2'000U}) {
    b.send(proto::Sync{999, t_ms});
    const auto r = b.loop().poll(true);
    EXPECT_FALSE(r.sync) << t_ms;
  }
  EXPECT_EQ(b.loop().counters().steps, steps);
  EXPECT_EQ(b.loop().counters().sync_rejected, 2U);
  EXPECT_EQ(b.loop().counters().sync_reanchors, 0U);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().counters().steps, steps + 1);
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_TRUE(b.loop().last().tracking);
}

// A few lost Sync frames (here 3 periods) are accepted; a jump beyond kMaxSyncGapPeriods is not,
// until kSyncReanchorCount Syncs a step apart establish the new time base.
TEST(CanAdapter, LostSyncsAreToleratedAndANewTimeBaseNeedsThreeSyncs) {
  LoopBench b(default_config());
  ASSERT_TRUE(b.healthy_step());
  const auto t0_ms = static_cast<std::uint32_t>(b.now_ns() / 1'000'000);
  b.send(proto::Sync{1, t0_ms + 150U});
  EXPECT_TRUE(b.loop().poll(true).sync);
  const std::uint32_t base = t0_ms + 60'000U;
  for (std::uint32_t k = 0; k < auv::firmware::kSyncReanchorCount; ++k) {
    b.send(proto::Sync{2 + k, base + 50U * k});
    const auto r = b.loop().poll(true);
    EXPECT_EQ(r.sync, k + 1 == auv::firmware::kSyncReanchorCount) << k;
  }
  EXPECT_EQ(b.loop().counters().sync_rejected, 2U);  // the third re-anchors instead
  EXPECT_EQ(b.loop().counters().sync_reanchors, 1U);
  b.send(proto::Sync{9, base + 150U});
  EXPECT_TRUE(b.loop().poll(true).sync);
}

}  // namespace
