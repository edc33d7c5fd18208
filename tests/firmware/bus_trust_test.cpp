// Trust nothing the bus says without a reason (docs/protocol.md, "Threat model and limits"), on the
// firmware loop over the virtual bus: time that cannot be stolen (a Sync that jumps ahead runs no
// tracking step; two Sync time lines are a time fault, failsafed), one node of each kind (another
// firmware is a failsafe with zero thrust; interleaved counters on one ID are reported), and ESC
// telemetry checked before use (a thruster reporting nonsense is marked failed, not obeyed).
// Each test replays one of the attacks; a clean run raises none of these faults.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "loop_harness.hpp"

namespace {

using auv::firmware::FirmwareConfig;
using auv::firmware::ForceSource;
using auv::firmware::kCauseBusConflict;
using auv::firmware::kCauseTime;
using auv::firmware::kMaxThrusters;
using auv::firmware::kNsPerMs;
using auv::firmware::LinkFaultKind;
using auv::firmware::LockstepDriver;
using auv::firmware::LoopCounters;
using auv::firmware::LoopEvent;
using auv::firmware::LoopEventKind;
using auv::firmware::Mode;
using auv::firmware::TimeNs;
using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
namespace proto = auv::proto;

constexpr TimeNs kPeriodNs = 50 * kNsPerMs;

/// The shipped trust rule (two consistent samples) over the loop tests' config.
FirmwareConfig trust_config() {
  FirmwareConfig cfg = default_config();
  cfg.sensors.plausibility.confirm_samples = 2;
  return cfg;
}

void arm_and_track(LoopBench& b) {
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
  ASSERT_TRUE(b.arm());
  ASSERT_TRUE(b.healthy_step());
  ASSERT_EQ(b.loop().last().mode, Mode::kArmed);
  b.send_command(proto::CommandCode::kStartTrajectory);
  ASSERT_TRUE(b.healthy_step());
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
  ASSERT_TRUE(b.loop().last().tracking);
}

std::vector<LoopEvent> events(LoopBench& b) {
  std::vector<LoopEvent> out;
  LoopEvent e;
  while (b.loop().events().try_pop(e)) {
    out.push_back(e);
  }
  return out;
}

std::size_t link_faults(const std::vector<LoopEvent>& ev, LinkFaultKind kind) {
  std::size_t n = 0;
  for (const LoopEvent& e : ev) {
    n += e.kind == LoopEventKind::kLinkFault && e.link.kind == kind ? 1U : 0U;
  }
  return n;
}

std::vector<double> wire_thrust(const LoopBench& b) {
  std::vector<double> t;
  t.reserve(kMaxThrusters);
  for (std::size_t i = 0; i < kMaxThrusters; ++i) {
    t.push_back(b.thrust(i));
  }
  return t;
}

/// The new faults' counters of a clean run are all zero.
void expect_no_new_fault(const LoopCounters& c) {
  EXPECT_EQ(c.sync_irregular, 0U);
  EXPECT_EQ(c.sync_conflicts, 0U);
  EXPECT_EQ(c.sync_unexpected, 0U);
  EXPECT_EQ(c.time_faults, 0U);
  EXPECT_EQ(c.own_id_frames, 0U);
  EXPECT_EQ(c.foreign_firmware, 0U);
  EXPECT_EQ(c.counter_breaks, 0U);
  EXPECT_EQ(c.duplicate_senders, 0U);
}

/// A forger on the bench's vehicle side: its own rolling counters (a second sender).
struct Forger {
  proto::TxCounters tx;
  template <typename M>
  void send(LoopBench& b, const M& msg) {
    b.send_raw(tx.encode(msg).frame);
  }
  /// Two consistent samples of every sensor, 10 ms apart, the second at t_ns (pose frozen).
  void sensors(LoopBench& b, TimeNs t_ns) {
    for (const TimeNs t : {t_ns - 10 * kNsPerMs, t_ns}) {
      const auto st = static_cast<std::uint16_t>((t / kNsPerMs) % proto::kSampleTimeModulo_ms);
      send(b, proto::Ahrs{true, st, 0.1, 0.0});
      send(b, proto::AhrsMotion{true, st, {0.0, 0.0, 0.0}});
      send(b, proto::PressureDepth{true, st, 1.0});
      send(b, proto::DvlVelocity{true, st, 0.0, 0.0, 0.0});
      send(b, proto::PositionFix{true, st, 0.0, 0.0});
    }
  }
};

/// One Sync at t_ns through the bench's encoder (the real master's counters), the loop's
/// lock-step driver, the firmware's frames drained. True when the loop stepped.
bool sync_step(LoopBench& b, TimeNs t_ns) {
  b.send(proto::Sync{7, static_cast<std::uint32_t>(t_ns / kNsPerMs)});
  LockstepDriver driver(b.loop());
  const bool stepped = driver.poll_and_step().stepped;
  b.drain_vehicle();
  return stepped;
}

// A clean lock-step run (sensors, heartbeats, arming, tracking, 30 s) raises none of the new
// faults: every Sync one period after the previous one, one sender per ID.
TEST(TimeTrust, CleanLockStepRaisesNoTimeOrBusFault) {
  LoopBench b(trust_config());
  arm_and_track(b);
  for (int i = 0; i < 600; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_TRUE(b.loop().last().tracking);
  expect_no_new_fault(b.loop().counters());
  EXPECT_EQ(b.loop().core().counters().held_steps, 0U);
}

// A lost Sync (one period skipped) is tolerated: the step after the gap holds the previous
// force (no tracking on its time), counted, and tracking goes on; no time fault.
TEST(TimeTrust, LostSyncHoldsOneStepAndTrackingGoesOn) {
  LoopBench b(trust_config());
  arm_and_track(b);
  b.send_sensors();
  b.send_heartbeat();
  b.set_now_ns(b.now_ns() + kPeriodNs);  // that period's Sync was lost
  const std::vector<double> before = wire_thrust(b);
  ASSERT_TRUE(b.healthy_step());
  EXPECT_EQ(b.loop().last().force, ForceSource::kHeld);
  EXPECT_FALSE(b.loop().last().tracking);
  EXPECT_EQ(wire_thrust(b), before);
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_TRUE(b.loop().last().tracking);
  EXPECT_EQ(b.loop().counters().sync_irregular, 1U);
  EXPECT_EQ(b.loop().counters().time_faults, 0U);
  EXPECT_EQ(b.loop().core().counters().held_steps, 1U);
}

// The first reproducer: a Sync 500 ms ahead (inside the 10-period lost-Sync tolerance)
// with two consistent samples per sensor at its time. It runs no tracking step (the previous
// force held), and the real master's next Syncs, behind it on the line it left, are a second
// time line: time fault, failsafe with cause time, logged.
TEST(TimeTrust, SyncJumpAheadWithConsistentSamplesRunsNoTrackingStep) {
  LoopBench b(trust_config());
  arm_and_track(b);
  Forger f;
  const TimeNs t_real = b.now_ns();  // the real master's next Sync
  const TimeNs t_forged = t_real - kPeriodNs + 500 * kNsPerMs;
  (void)events(b);
  const std::vector<double> before = wire_thrust(b);
  f.sensors(b, t_forged);
  ASSERT_TRUE(sync_step(b, t_forged));
  EXPECT_FALSE(b.loop().last().tracking);
  EXPECT_EQ(b.loop().last().force, ForceSource::kHeld);
  EXPECT_EQ(wire_thrust(b), before);
  EXPECT_EQ(b.loop().counters().sync_irregular, 1U);
  // The real master goes on.
  bool failsafe = false;
  for (int i = 0; i < 20; ++i) {
    b.send_sensors();
    b.send_heartbeat();
    if (b.step()) {
      EXPECT_FALSE(b.loop().last().tracking) << i;
      failsafe = failsafe || b.loop().last().mode == Mode::kFailsafe;
    }
  }
  EXPECT_TRUE(failsafe);
  EXPECT_NE(b.loop().modes().failsafe_causes() & kCauseTime, 0U);
  EXPECT_GE(b.loop().counters().sync_conflicts, 1U);
  EXPECT_EQ(b.loop().counters().time_faults, 1U);
  EXPECT_EQ(b.loop().counters().sync_reanchors, 0U);
  EXPECT_EQ(link_faults(events(b), LinkFaultKind::kTimeLines), 1U);
}

// The second reproducer: a Sync 100 ms ahead every 4th step (it once gave 16 forged steps, up to
// 3979 N off, failsafe only after 3 s). No forged Sync runs a tracking step, and the first one
// already ends in the failsafe (cause time) at the next accepted Sync.
TEST(TimeTrust, SyncAheadEveryFourthStepIsFailsafedAtOnce) {
  LoopBench b(trust_config());
  arm_and_track(b);
  int forged_steps = 0;
  int forged_tracking = 0;
  int steps_to_failsafe = -1;
  for (int i = 0; i < 60; ++i) {
    b.send_sensors();
    b.send_heartbeat();
    (void)b.step();
    if (steps_to_failsafe < 0 && b.loop().last().mode == Mode::kFailsafe) {
      steps_to_failsafe = i;
    }
    if (i % 4 == 3) {
      const TimeNs t_forged = b.now_ns() - kPeriodNs + 100 * kNsPerMs;
      if (sync_step(b, t_forged)) {
        ++forged_steps;
        forged_tracking += b.loop().last().tracking ? 1 : 0;
      }
    }
  }
  EXPECT_GE(forged_steps, 1);
  EXPECT_EQ(forged_tracking, 0);
  ASSERT_GE(steps_to_failsafe, 0);
  EXPECT_LE(steps_to_failsafe, 6);  // the first forged Sync is at i = 3
  EXPECT_NE(b.loop().modes().failsafe_causes() & kCauseTime, 0U);
  EXPECT_GE(b.loop().counters().time_faults, 1U);
}

// The third reproducer: a node takes over as Sync master 450 ms ahead with a frozen pose while
// the real master's Syncs and sensors keep coming (it once gave 80 tracking steps, no failsafe,
// the vehicle 8.8 m off its path, while repeated, skipped and too-old frames were only counted).
// Not one of the forger's Syncs runs a tracking step; failsafe with cause time; the interleaved
// counters on the Sync ID are reported as a duplicate sender.
TEST(TimeTrust, ForgedMasterAheadWithFrozenPoseIsFailsafed) {
  LoopBench b(trust_config());
  arm_and_track(b);
  (void)events(b);
  Forger f;
  const TimeNs offset_ns = 450 * kNsPerMs;
  int forged_tracking = 0;
  int forged_steps = 0;
  LockstepDriver driver(b.loop());
  for (int i = 0; i < 80; ++i) {
    const TimeNs t_real = b.now_ns();
    const TimeNs t_forged = t_real + offset_ns;
    f.sensors(b, t_forged);
    f.send(b, proto::Sync{9, static_cast<std::uint32_t>(t_forged / kNsPerMs)});
    b.send_sensors();
    b.send_heartbeat();
    b.send(proto::Sync{7, static_cast<std::uint32_t>(t_real / kNsPerMs)});
    for (int attempt = 0; attempt < 4; ++attempt) {
      const auto r = driver.poll_and_step();
      if (r.stepped && r.step_time_ns == t_forged) {
        ++forged_steps;
        forged_tracking += b.loop().last().tracking ? 1 : 0;
      }
      if (!r.stepped && r.frames == 0) {
        break;
      }
    }
    b.drain_vehicle();
    b.set_now_ns(t_real + kPeriodNs);
  }
  // Whichever line wins the counter race on the Sync ID, none of the forger's steps tracks.
  EXPECT_EQ(forged_tracking, 0) << forged_steps << " forged steps";
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_NE(b.loop().modes().failsafe_causes() & kCauseTime, 0U);
  EXPECT_GE(b.loop().counters().sync_conflicts, 10U);
  EXPECT_GE(b.loop().counters().duplicate_senders, 1U);
  const std::vector<LoopEvent> ev = events(b);
  EXPECT_GE(link_faults(ev, LinkFaultKind::kTimeLines), 1U);
  EXPECT_GE(link_faults(ev, LinkFaultKind::kDuplicateSender), 1U);
}

// A second master far ahead (beyond the lost-Sync tolerance: all its Syncs refused) interleaved
// with the real one is a second time line too: a time fault, not a silent sync_rejected count.
TEST(TimeTrust, RefusedSecondLineInterleavedWithTheRealOneIsATimeFault) {
  LoopBench b(trust_config());
  arm_and_track(b);
  Forger f;
  for (int i = 0; i < 10; ++i) {
    f.send(b,
           proto::Sync{9, static_cast<std::uint32_t>((b.now_ns() + 20'000 * kNsPerMs) / kNsPerMs)});
    b.send_sensors();
    b.send_heartbeat();
    (void)b.step();  // the real master's Sync may lose the counter race to the forger's
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_NE(b.loop().modes().failsafe_causes() & kCauseTime, 0U);
  EXPECT_EQ(b.loop().counters().sync_reanchors, 0U);
}

// A restarted simulator (one line that stops, then a new one far behind) is still a new time
// base, not a time fault.
TEST(TimeTrust, RestartedSimulatorIsANewTimeBaseNotATimeFault) {
  LoopBench b(trust_config());
  b.set_now_ns(100'000 * kNsPerMs);
  arm_and_track(b);
  b.set_now_ns(1'000 * kNsPerMs);
  for (int i = 0; i < 5; ++i) {
    b.send_heartbeat();
    (void)b.step();
  }
  EXPECT_EQ(b.loop().counters().sync_reanchors, 1U);
  EXPECT_EQ(b.loop().counters().time_faults, 0U);
  EXPECT_EQ(b.loop().modes().failsafe_causes() & kCauseTime, 0U);
}

// Real time: a Sync on the bus (a lock-step simulator or a forger) never moves the firmware's
// time base; counted as unexpected.
TEST(TimeTrust, SyncsInRealTimeNeverReanchor) {
  LoopBench b(trust_config());
  for (int i = 0; i < 5; ++i) {
    b.send_sensors();
    b.send_heartbeat();
    b.send(proto::Sync{1, static_cast<std::uint32_t>(1000 + 50 * i)});
    b.rt_step();
  }
  EXPECT_EQ(b.loop().counters().sync_unexpected, 5U);
  EXPECT_EQ(b.loop().counters().sync_reanchors, 0U);
}

// Two firmwares on one bus: setpoint frames on this firmware's own IDs that it did not send.
// Detected within a few steps, failsafe with cause bus_conflict and zero, disarmed setpoints even
// with the hold-depth action (the ESCs would see two firmwares' setpoints), logged.
TEST(BusConflict, AnotherFirmwareOnTheBusIsAFailsafeWithZeroThrust) {
  FirmwareConfig cfg = trust_config();
  cfg.failsafe.action = auv::firmware::FailsafeAction::kHoldDepth;
  LoopBench b(cfg);
  arm_and_track(b);
  (void)events(b);
  Forger other;
  for (int i = 0; i < 10; ++i) {
    for (std::uint8_t g = 0; g < 3; ++g) {
      proto::ThrusterSetpoints sp;
      sp.group = g;
      sp.armed = (i % 2) == 0;
      other.send(b, sp);
    }
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_NE(b.loop().modes().failsafe_causes() & kCauseBusConflict, 0U);
  EXPECT_FALSE(b.any_thrust());
  EXPECT_FALSE(b.setpoints(0).armed);
  EXPECT_EQ(b.loop().counters().foreign_firmware, 1U);
  EXPECT_EQ(b.loop().counters().own_id_frames, 30U);
  EXPECT_EQ(link_faults(events(b), LinkFaultKind::kForeignFirmware), 1U);
  // Wire: the cause is its own bit of FailsafeStatus, not folded into the 4-bit fields.
  ASSERT_GT(b.failsafe_status_frames(), 0U);
  EXPECT_EQ(b.last_failsafe_status().latched_causes & kCauseBusConflict, kCauseBusConflict);
  EXPECT_EQ(auv::firmware::wire_causes(kCauseBusConflict), 0U);
}

// A disarmed firmware that sees another one refuses to arm while it is there.
TEST(BusConflict, AnotherFirmwareBlocksArming) {
  LoopBench b(trust_config());
  Forger other;
  for (int i = 0; i < 12; ++i) {
    proto::Heartbeat hb;
    hb.node_id = 0;
    hb.state = proto::NodeState::kOperational;
    other.send(b, hb);
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_FALSE(b.arm());  // the request is refused: no challenge
  EXPECT_EQ(b.last_reply().outcome, proto::CommandOutcome::kRefusedUnhealthy);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
}

// Two plants (two senders of one sensor's frames, here depth): the interleaved counters on that
// ID are reported once as a duplicate sender, with its ID; not a failsafe by themselves.
TEST(BusConflict, TwoSendersOnOneIdAreReported) {
  LoopBench b(trust_config());
  arm_and_track(b);
  (void)events(b);
  Forger second_plant;
  for (int i = 0; i < 3; ++i) {
    (void)second_plant.tx.encode(proto::PressureDepth{});  // its counter 3 ahead of the bench's
  }
  for (int i = 0; i < 40; ++i) {
    const auto st = static_cast<std::uint16_t>((b.now_ns() / kNsPerMs) % 16384);
    second_plant.send(b, proto::PressureDepth{true, st, 1.0});
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_EQ(b.loop().counters().duplicate_senders, 1U);
  EXPECT_GE(b.loop().counters().counter_breaks, auv::firmware::kDuplicateSenderBreaks);
  bool reported = false;
  for (const LoopEvent& e : events(b)) {
    reported =
        reported || (e.kind == LoopEventKind::kLinkFault &&
                     e.link.kind == LinkFaultKind::kDuplicateSender && e.link.can_id == 0x210U);
  }
  EXPECT_TRUE(reported);
  EXPECT_EQ(b.loop().counters().foreign_firmware, 0U);
}

// Two strays on a slow sensor's ID between two of its frames, the first with the sender's next
// counter, the second jumping from it (the random flood's last cause of a lost DVL or fix): their
// sample times are refused by the time rules at any next step time (too old, or behind the last
// sample seen), so the link withdraws their counters and the sender's next frame is accepted,
// as in a twin that never saw them; the strays are counted as refused samples.
TEST(SampleTrust, StraysWithRefusedSampleTimesNeverCostTheSendersNextFrame) {
  using auv::firmware::SensorId;
  LoopBench clean(trust_config());
  LoopBench flooded(trust_config());
  arm_and_track(clean);
  arm_and_track(flooded);
  const auto stamp = [](TimeNs t_ns) {
    return static_cast<std::uint16_t>((t_ns / kNsPerMs) % proto::kSampleTimeModulo_ms);
  };
  constexpr std::uint32_t kDvlId = 0x220;
  constexpr std::uint32_t kFixId = 0x230;
  for (int i = 0; i < 6; ++i) {
    if (i == 2 || i == 4) {
      const TimeNs now_ns = flooded.now_ns();
      // i == 2: 6 s old (too old); i == 4: 60 ms old, behind the last sample seen.
      const std::uint16_t st = stamp(now_ns - (i == 2 ? 6000 : 60) * kNsPerMs);
      const std::uint8_t dvl = flooded.next_counter(kDvlId);
      const std::uint8_t fix = flooded.next_counter(kFixId);
      const auto jump = [](std::uint8_t c) { return static_cast<std::uint8_t>((c + 3U) % 16U); };
      flooded.send_raw(proto::encode(proto::DvlVelocity{true, st, 1.5, 0.0, 0.0}, dvl).frame);
      flooded.send_raw(proto::encode(proto::DvlVelocity{true, st, 2.5, 0.0, 0.0}, jump(dvl)).frame);
      flooded.send_raw(proto::encode(proto::PositionFix{true, st, 5.0, 5.0}, fix).frame);
      flooded.send_raw(proto::encode(proto::PositionFix{true, st, 6.0, 6.0}, jump(fix)).frame);
    }
    ASSERT_TRUE(clean.healthy_step());
    ASSERT_TRUE(flooded.healthy_step());
    EXPECT_EQ(wire_thrust(clean), wire_thrust(flooded)) << i;
  }
  for (const SensorId id : {SensorId::kDvl, SensorId::kPosition}) {
    const auto& c = clean.loop().front_end().counters(id);
    const auto& f = flooded.loop().front_end().counters(id);
    EXPECT_EQ(f.accepted, c.accepted);  // every genuine frame
    EXPECT_EQ(f.rejected_too_old, c.rejected_too_old + 2U);
    EXPECT_EQ(f.rejected_out_of_order, c.rejected_out_of_order + 2U);
  }
  const auto& rx = flooded.loop().receiver();
  EXPECT_EQ(rx.retracted(), 8U);
  EXPECT_EQ(rx.rejected(proto::RejectReason::kRepeatedCounter) +
                rx.rejected(proto::RejectReason::kSkippedCounter),
            0U);
  EXPECT_EQ(rx.lost_frames(), 0U);
  EXPECT_EQ(clean.loop().receiver().retracted(), 0U);
}

// A stray that passes every check (a believable time and value) and jumps ahead of the sender's
// counter: the sender's next frame continues the one before it, so the link knows the stray for
// what it is, and its DVL sample and fix are withdrawn (front end and filter) before the sender's
// are taken. The setpoints are a twin's that never saw it.
TEST(SampleTrust, AStrayThatJumpedAheadIsWithdrawnWhenTheSendersNextFrameComes) {
  using auv::firmware::SensorId;
  using auv::firmware::VelocityPolicy;
  for (const VelocityPolicy policy : {VelocityPolicy::kHold, VelocityPolicy::kFilter}) {
    SCOPED_TRACE(static_cast<int>(policy));
    FirmwareConfig cfg = trust_config();
    cfg.sensors.velocity_policy = policy;
    LoopBench clean(cfg);
    LoopBench flooded(cfg);
    arm_and_track(clean);
    arm_and_track(flooded);
    constexpr std::uint32_t kDvlId = 0x220;
    constexpr std::uint32_t kFixId = 0x230;
    for (int i = 0; i < 8; ++i) {
      if (i == 2) {
        const auto st = static_cast<std::uint16_t>(((flooded.now_ns() / kNsPerMs) - 20) %
                                                   proto::kSampleTimeModulo_ms);
        const auto jump = [](std::uint8_t c) { return static_cast<std::uint8_t>((c + 3U) % 16U); };
        flooded.send_raw(proto::encode(proto::DvlVelocity{true, st, 0.25, 0.0, 0.0},
                                       jump(flooded.next_counter(kDvlId)))
                             .frame);
        flooded.send_raw(proto::encode(proto::PositionFix{true, st, 0.3, 0.0},
                                       jump(flooded.next_counter(kFixId)))
                             .frame);
      }
      ASSERT_TRUE(clean.healthy_step());
      ASSERT_TRUE(flooded.healthy_step());
      EXPECT_EQ(wire_thrust(clean), wire_thrust(flooded)) << i;
    }
    for (const SensorId id : {SensorId::kDvl, SensorId::kPosition}) {
      const auto& c = clean.loop().front_end().counters(id);
      const auto& f = flooded.loop().front_end().counters(id);
      EXPECT_EQ(f.withdrawn, 1U);
      EXPECT_EQ(f.accepted, c.accepted + 1U);  // the stray was admitted, then withdrawn
      EXPECT_EQ(f.rejected_out_of_order, 0U);
    }
    const auto& nav = flooded.loop().front_end().nav_filter().counters();
    // The filter policy: the DVL sample and the fix taken back before their fusion.
    EXPECT_EQ(nav.withdrawn[0] + nav.withdrawn[1], policy == VelocityPolicy::kFilter ? 2U : 0U);
    EXPECT_EQ(flooded.loop().receiver().jumps_bypassed(), 2U);
    EXPECT_EQ(clean.loop().front_end().counters(SensorId::kDvl).withdrawn, 0U);
  }
}

// Two consoles: two topside heartbeats (0x702) with their own sequences, 1 Hz each: reported.
TEST(BusConflict, TwoTopsideHeartbeatsAreReported) {
  LoopBench b(trust_config());
  Forger console_a;
  Forger console_b;
  for (int i = 0; i < 5; ++i) {
    (void)console_b.tx.encode(proto::Heartbeat{2});
  }
  for (int i = 0; i < 400; ++i) {
    proto::Heartbeat hb;
    hb.node_id = 2;
    hb.state = proto::NodeState::kOperational;
    if (i % 20 == 0) {
      console_a.send(b, hb);
    }
    if (i % 20 == 10) {
      console_b.send(b, hb);
    }
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_EQ(b.loop().counters().duplicate_senders, 1U);
}

// The telemetry reproducer: ThrusterTelemetry reporting 2999 N on every thruster (400 N
// and 3000 N ones) while tracking once sent every setpoint to its negative limit. Refused,
// counted, every thruster's telemetry marked failed after kLagTelemetryFailCount refusals, never
// obeyed: the setpoints equal those of a twin bench that got no telemetry at all.
TEST(TelemetryTrust, AbsurdThrusterTelemetryIsNeverObeyed) {
  LoopBench clean(trust_config());
  LoopBench faulty(trust_config());
  arm_and_track(clean);
  arm_and_track(faulty);
  (void)events(faulty);
  const std::size_t n = faulty.loop().allocator().count();
  for (int i = 0; i < 80; ++i) {  // 4 s
    for (LoopBench* b : {&clean, &faulty}) {
      b->send_sensors();
      b->send_heartbeat();
    }
    if (i % 2 == 0) {
      for (std::size_t k = 0; k < n; ++k) {
        faulty.send(proto::ThrusterTelemetry{static_cast<std::uint8_t>(k), true, 2999.0, 0.0, 0});
      }
    }
    ASSERT_TRUE(clean.step());
    ASSERT_TRUE(faulty.step());
    for (std::size_t k = 0; k < kMaxThrusters; ++k) {
      ASSERT_EQ(clean.thrust(k), faulty.thrust(k)) << "step " << i << " thruster " << k;
    }
  }
  const auto& tc = faulty.loop().thruster_model().counters();
  EXPECT_EQ(tc.telemetry_used, 0U);
  EXPECT_EQ(tc.telemetry_failed, n);
  for (std::size_t k = 0; k < n; ++k) {
    EXPECT_TRUE(faulty.loop().thruster_model().telemetry_failed(k)) << k;
  }
  std::size_t failed_events = 0;
  for (const LoopEvent& e : events(faulty)) {
    failed_events += e.kind == LoopEventKind::kThrusterFailed ? 1U : 0U;
  }
  EXPECT_EQ(failed_events, n);
  EXPECT_EQ(faulty.loop().last().mode, Mode::kArmed);
  EXPECT_TRUE(faulty.loop().last().tracking);
}

// Each new event is one log line naming what was detected and what the firmware does.
TEST(BusTrustEvents, LinkFaultsAndFailedTelemetryAreOneLineEach) {
  const auto line = [](const LoopEvent& e) {
    std::array<char, 512> buf{};
    auv::firmware::format_event(e, buf.data(), buf.size());
    return std::string(buf.data());
  };
  LoopEvent e;
  e.kind = LoopEventKind::kLinkFault;
  e.time_ns = 3'550 * kNsPerMs;
  e.link = auv::firmware::LinkFault{LinkFaultKind::kTimeLines, 0x010, 1};
  EXPECT_EQ(line(e),
            "auv-fw: t=3.550 s time fault: two Sync time lines on the bus (1 Syncs of a second "
            "line refused): failsafe cause time");
  e.link = auv::firmware::LinkFault{LinkFaultKind::kForeignFirmware, 0x100, 5};
  EXPECT_NE(line(e).find("another firmware on the bus (5 frames on this firmware's own IDs, last "
                         "0x100): failsafe cause bus_conflict, zero thrust"),
            std::string::npos);
  e.link = auv::firmware::LinkFault{LinkFaultKind::kDuplicateSender, 0x210, 6};
  EXPECT_NE(line(e).find("two senders on 0x210 (6 counter breaks in a row)"), std::string::npos);
  e.link = auv::firmware::LinkFault{LinkFaultKind::kIrregularSyncs, 0x010, 3};
  EXPECT_NE(line(e).find("3 Syncs off the period within 20 steps"), std::string::npos);
  LoopEvent t;
  t.kind = LoopEventKind::kThrusterFailed;
  t.thruster = 3;
  EXPECT_NE(line(t).find("thruster 3 telemetry failed (refused 5 times in a row): ignored"),
            std::string::npos);
}

}  // namespace
