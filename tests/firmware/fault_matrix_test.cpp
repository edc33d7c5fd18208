// The fault matrix (docs/firmware.md, "Fault matrix"): one test per fault, each asserting the
// documented action, the counters, and after every step that thrust is never non-zero without a
// healthy estimate (armed and healthy, or the failsafe's depth hold on a usable depth). Faults
// that must change nothing but counters are run against a twin bench fed the same script
// without the fault, and the setpoints are compared exactly.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "loop_harness.hpp"

namespace {

using auv::firmware::FirmwareConfig;
using auv::firmware::kCauseSensor;
using auv::firmware::kCauseSimulatorHeartbeat;
using auv::firmware::kNsPerMs;
using auv::firmware::kSensorCount;
using auv::firmware::LoopEvent;
using auv::firmware::LoopEventKind;
using auv::firmware::Mode;
using auv::firmware::RejectCount;
using auv::firmware::SensorId;
using auv::firmware::SensorStatus;
using auv::firmware::StopReason;
using auv::firmware::TimeNs;
using auv::firmware::usable;
using auv::firmware::test::default_config;
using auv::firmware::test::LoopBench;
using auv::firmware::test::shipped_config;
namespace proto = auv::proto;

constexpr std::size_t idx(SensorId id) {
  return static_cast<std::size_t>(id);
}

/// The invariant of every row: non-zero thrust only when armed on a healthy estimate, or in the
/// failsafe's depth hold with a usable depth.
void expect_thrust_justified(const LoopBench& b, LoopBench& mutable_b) {
  const auto& last = mutable_b.loop().last();
  if (!b.any_thrust()) {
    return;
  }
  const bool healthy_armed = last.mode == Mode::kArmed && last.health.healthy();
  const bool depth_hold =
      last.mode == Mode::kFailsafe && usable(last.health.status[idx(SensorId::kDepth)]);
  EXPECT_TRUE(healthy_armed || depth_hold)
      << "thrust without a healthy estimate, mode " << to_string(last.mode);
}

/// Every sensor of the bench except `skip` (kSensorCount = none skipped), at the bench's time.
void send_sensors_except(LoopBench& b, std::size_t skip, double depth_m = 1.0) {
  const auto st =
      static_cast<std::uint16_t>((b.now_ns() / 1'000'000) % proto::kSampleTimeModulo_ms);
  if (skip != idx(SensorId::kAhrs)) {
    b.send(proto::Ahrs{true, st, 0.1, 0.0});
    b.send(proto::AhrsMotion{true, st, {0.0, 0.0, 0.0}});
  }
  if (skip != idx(SensorId::kDepth)) {
    b.send(proto::PressureDepth{true, st, depth_m});
  }
  if (skip != idx(SensorId::kDvl)) {
    b.send(proto::DvlVelocity{true, st, 0.0, 0.0, 0.0});
  }
  if (skip != idx(SensorId::kPosition)) {
    b.send(proto::PositionFix{true, st, 0.0, 0.0});
  }
}

/// A healthy lock-step period with the invariant checked.
void checked_step(LoopBench& b) {
  ASSERT_TRUE(b.healthy_step());
  expect_thrust_justified(b, b);
}

void arm_and_track(LoopBench& b) {
  for (int i = 0; i < 10; ++i) {  // the shipped trust rule and the filter need a few samples
    checked_step(b);
  }
  b.arm();
  checked_step(b);
  ASSERT_EQ(b.loop().last().mode, Mode::kArmed);
  b.send_command(proto::CommandCode::kStartTrajectory);
  checked_step(b);
  ASSERT_TRUE(b.loop().last().tracking);
}

/// Every thruster's setpoint of two benches, compared exactly.
void expect_same_thrust(const LoopBench& a, const LoopBench& b) {
  for (std::size_t i = 0; i < auv::firmware::kMaxThrusters; ++i) {
    EXPECT_EQ(a.thrust(i), b.thrust(i)) << "thruster " << i;
  }
  EXPECT_EQ(a.setpoints(0).armed, b.setpoints(0).armed);
}

/// Pops every queued loop event.
std::vector<LoopEvent> events(LoopBench& b) {
  std::vector<LoopEvent> out;
  LoopEvent e;
  while (b.loop().events().try_pop(e)) {
    out.push_back(e);
  }
  return out;
}

bool has_failsafe_event(const std::vector<LoopEvent>& ev, std::uint8_t cause) {
  for (const LoopEvent& e : ev) {
    if (e.kind == LoopEventKind::kModeChange && e.to == Mode::kFailsafe && (e.causes & cause)) {
      return true;
    }
  }
  return false;
}

/// Runs a twin of `script` on two benches, calling `inject(b)` on the second only before step
/// `at`; both must end with identical setpoints at every step. Returns the faulty bench's loop
/// counters through `check`.
template <typename Inject, typename Check>
void twin_run(const FirmwareConfig& cfg, int steps, int at, Inject inject, Check check) {
  LoopBench clean(cfg);
  LoopBench faulty(cfg);
  arm_and_track(clean);
  arm_and_track(faulty);
  for (int i = 0; i < steps; ++i) {
    clean.send_sensors();
    clean.send_heartbeat();
    faulty.send_sensors();
    faulty.send_heartbeat();
    if (i == at) {
      inject(faulty);
    }
    ASSERT_TRUE(clean.step());
    ASSERT_TRUE(faulty.step());
    expect_same_thrust(clean, faulty);
    expect_thrust_justified(faulty, faulty);
  }
  EXPECT_EQ(faulty.loop().last().mode, Mode::kArmed);
  EXPECT_EQ(clean.loop().counters().steps, faulty.loop().counters().steps);
  check(faulty);
}

// The operator's mode changes are log lines: armed, tracking started, back to hold, disarmed,
// in that order (tracking and hold are not Mode changes, so they have their own events).
TEST(FaultMatrix, ArmStartHoldDisarmAreEachOneEvent) {
  LoopBench b(default_config());
  arm_and_track(b);
  b.send_command(proto::CommandCode::kHold);
  checked_step(b);
  b.send_command(proto::CommandCode::kDisarm);
  checked_step(b);
  std::vector<std::string> seen;
  for (const LoopEvent& e : events(b)) {
    if (e.kind == LoopEventKind::kModeChange) {
      seen.push_back(std::string(auv::firmware::to_string(e.to)));
    } else if (e.kind == LoopEventKind::kTracking) {
      seen.push_back(e.tracking ? "tracking" : "hold");
    }
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"armed", "tracking", "hold", "disarmed"}));
}

// Heartbeat loss: the simulator's heartbeat stops -> failsafe (cause simulator_heartbeat) after
// heartbeat.simulator_timeout_ms, depth held, one mode-change event naming the cause.
TEST(FaultMatrix, HeartbeatLossEntersFailsafeWithItsCause) {
  LoopBench b(default_config());
  arm_and_track(b);
  (void)events(b);
  for (int i = 0; i < 80 && b.loop().last().mode == Mode::kArmed; ++i) {  // 2.5 s timeout
    b.send_sensors();
    ASSERT_TRUE(b.step());
    expect_thrust_justified(b, b);
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_NE(b.loop().modes().failsafe_causes() & kCauseSimulatorHeartbeat, 0U);
  EXPECT_TRUE(has_failsafe_event(events(b), kCauseSimulatorHeartbeat));
}

// Each sensor stale: every sensor required (default_config); the one that stops reporting
// fails after its own timeout -> failsafe (cause sensor, its bit in the failed mask). Without
// depth the failsafe cannot hold depth: zero, disarmed setpoints.
class SensorStale : public ::testing::TestWithParam<SensorId> {};

TEST_P(SensorStale, EntersFailsafeNamingTheSensor) {
  const SensorId lost = GetParam();
  LoopBench b(default_config());
  arm_and_track(b);
  (void)events(b);
  for (int i = 0; i < 200 && b.loop().last().mode == Mode::kArmed; ++i) {
    send_sensors_except(b, idx(lost));
    b.send_heartbeat();
    ASSERT_TRUE(b.step());
    expect_thrust_justified(b, b);
  }
  const auto& last = b.loop().last();
  ASSERT_EQ(last.mode, Mode::kFailsafe);
  EXPECT_EQ(b.loop().modes().failsafe_causes(), kCauseSensor);
  EXPECT_EQ(last.health.status[idx(lost)], SensorStatus::kStale);
  EXPECT_NE(last.health.failed_required_mask & (1U << idx(lost)), 0U);
  EXPECT_EQ(b.loop().counters().sensor_failures, 1U);
  EXPECT_TRUE(has_failsafe_event(events(b), kCauseSensor));
  if (lost == SensorId::kDepth) {
    EXPECT_FALSE(b.setpoints(0).armed);
    EXPECT_FALSE(b.any_thrust());
  }
}

INSTANTIATE_TEST_SUITE_P(EverySensor, SensorStale,
                         ::testing::Values(SensorId::kDvl, SensorId::kPosition, SensorId::kDepth,
                                           SensorId::kAhrs),
                         [](const auto& p) { return std::string(to_string(p.param)); });

// DVL dropout with the navigation filter (shipped config): 2 s without bottom lock is bridged
// by the filter (no failsafe); the filter's health degrades and recovers with the DVL.
TEST(FaultMatrix, DvlDropoutIsBridgedByTheFilter) {
  LoopBench b(shipped_config());
  arm_and_track(b);
  bool degraded = false;
  for (int i = 0; i < 40; ++i) {  // 2 s at 50 ms
    b.send_sensors(1.0, /*dvl_lock=*/false);
    b.send_heartbeat();
    ASSERT_TRUE(b.step());
    expect_thrust_justified(b, b);
    degraded = degraded || b.loop().last().health.nav != auv::firmware::NavHealth::kOk;
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_TRUE(degraded);
  for (int i = 0; i < 40; ++i) {
    checked_step(b);
  }
  EXPECT_EQ(b.loop().last().health.nav, auv::firmware::NavHealth::kOk);
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
}

// NaN / inf: the wire cannot carry one (integer signals, the encoder refuses non-finite values);
// the nearest a sender can do, a raw value outside the signal's range, is refused and counted
// and changes nothing else.
TEST(FaultMatrix, NonFiniteCannotBeSentAndOutOfRangeIsRefused) {
  EXPECT_EQ(proto::encode(proto::PressureDepth{true, 0, std::numeric_limits<double>::infinity()}, 0)
                .status,
            proto::EncodeStatus::kNotFinite);
  twin_run(
      default_config(), 6, 2,
      [](LoopBench& b) {
        proto::Encoded e = proto::encode(proto::PressureDepth{true, 0, 1.0}, 0);
        // depth's top bits (48..50 of 27..50; 51..63 are reserved): raw about -2100 m, below range
        e.frame.data[6] = static_cast<std::uint8_t>(e.frame.data[6] | 0x07U);
        const proto::MessageSpec* spec = proto::find_spec(proto::MessageKind::kPressureDepth, 0);
        e.frame.data[0] = proto::detail::frame_crc(proto::data_id(*spec), e.frame);
        ASSERT_EQ(proto::decode_values(e.frame).reason, proto::RejectReason::kOutOfRange);
        b.send_raw(e.frame);
      },
      [](LoopBench& b) {
        EXPECT_EQ(b.loop().receiver().rejected(proto::RejectReason::kOutOfRange), 1U);
      });
}

// Bad CRC: refused, counted, nothing else changes; the refused-input summary names it.
TEST(FaultMatrix, BadCrcChangesNothingButCounters) {
  twin_run(
      default_config(), 30, 3,
      [](LoopBench& b) {
        proto::Encoded e = proto::encode(proto::PressureDepth{true, 0, 42.0}, 3);
        e.frame.data[0] ^= 0x5A;
        b.send_raw(e.frame);
      },
      [](LoopBench& b) {
        EXPECT_EQ(b.loop().receiver().rejected(proto::RejectReason::kBadCrc), 1U);
        bool reported = false;
        for (const LoopEvent& e : events(b)) {
          reported = reported || (e.kind == LoopEventKind::kRejectSummary &&
                                  e.counts[static_cast<std::size_t>(RejectCount::kBadCrc)] == 1U);
        }
        EXPECT_TRUE(reported);
      });
}

// Counter repeat (a replayed frame: a byte-identical copy of the last) and counter jump: refused
// and counted; the legitimate stream is not disturbed (a stray never moves the sequence).
TEST(FaultMatrix, ReplayedFrameIsRefusedAsARepeat) {
  twin_run(
      default_config(), 6, 2,
      [](LoopBench& b) {
        const auto st = static_cast<std::uint16_t>((b.now_ns() / 1'000'000) % 16384);
        // A depth frame and its byte-identical copy right after it: the copy is a replay.
        const auv::proto::CanFrame f = proto::encode(proto::PressureDepth{true, st, 1.0}, 0).frame;
        b.send_raw(f);
        b.send_raw(f);
      },
      [](LoopBench& b) {
        EXPECT_GE(b.loop().receiver().rejected(proto::RejectReason::kRepeatedCounter) +
                      b.loop().receiver().rejected(proto::RejectReason::kSkippedCounter),
                  1U);
      });
}

// Future and past Sync: a Sync 100 s ahead and one 10 s back start no step and change nothing
// but sync_rejected.
TEST(FaultMatrix, FutureAndPastSyncStartNoStep) {
  twin_run(
      default_config(), 6, 2,
      [](LoopBench& b) {
        const auto now_ms = static_cast<std::uint32_t>(b.now_ns() / 1'000'000);
        b.send(proto::Sync{7, now_ms + 100'000});
        b.send(proto::Sync{8, now_ms - 10'000});
        // Drain them now, as a stray frame between steps would be.
        for (int i = 0; i < 4; ++i) {
          EXPECT_FALSE(b.loop().poll(true).sync);
        }
      },
      [](LoopBench& b) { EXPECT_EQ(b.loop().counters().sync_rejected, 2U); });
}

// Future and past sample times: a depth sample stamped 5 s ahead (its 14-bit stamp unwraps to
// 11.4 s ago) and one stamped 2 s ago are refused as too old, counted, and change nothing else.
TEST(FaultMatrix, FutureAndPastSampleTimesChangeNothingButCounters) {
  twin_run(
      default_config(), 6, 2,
      [](LoopBench& b) {
        const TimeNs now_ms = b.now_ns() / kNsPerMs;
        b.send(
            proto::PressureDepth{true, static_cast<std::uint16_t>((now_ms + 5000) % 16384), 7.0});
        b.send(
            proto::PressureDepth{true, static_cast<std::uint16_t>((now_ms - 2000) % 16384), 7.0});
      },
      [](LoopBench& b) {
        EXPECT_EQ(b.loop().front_end().counters(SensorId::kDepth).rejected_too_old, 2U);
      });
}

// Implausible values in range of the signal: a depth of 5999 m and a DVL u of -4.096 m/s are
// refused (rejected_implausible) and change no setpoint.
TEST(FaultMatrix, ImplausibleValuesChangeNoSetpoint) {
  twin_run(
      default_config(), 6, 2,
      [](LoopBench& b) {
        const auto st = static_cast<std::uint16_t>((b.now_ns() / 1'000'000) % 16384);
        b.send(proto::PressureDepth{true, st, 5999.0});
        b.send(proto::DvlVelocity{true, st, -4.096, 0.0, 0.0});
      },
      [](LoopBench& b) {
        EXPECT_EQ(b.loop().front_end().counters(SensorId::kDepth).rejected_implausible, 1U);
        EXPECT_EQ(b.loop().front_end().counters(SensorId::kDvl).rejected_implausible, 1U);
      });
}

// Unknown-ID flood: 4000 frames of an unknown ID per period for 10 periods are counted and the
// loop keeps its schedule and its setpoints.
TEST(FaultMatrix, UnknownIdFloodKeepsTheSchedule) {
  twin_run(
      default_config(), 12, 1,
      [](LoopBench& b) {
        for (int i = 0; i < 4000; ++i) {
          auv::proto::CanFrame junk;
          junk.id = 0x555;
          junk.len = 8;
          b.send_raw(junk);
        }
      },
      [](LoopBench& b) {
        EXPECT_EQ(b.loop().receiver().rejected(proto::RejectReason::kUnknownId), 4000U);
      });
}

/// 10^6 random classic frames (any 11-bit ID, DLC 8, random payload), delivered in bursts with
/// a legitimate Sync after each; returns whether any burst frame started a step.
bool random_flood(LoopBench& b, bool with_sensors, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  bool flood_sync = false;
  int lost_syncs = 0;
  constexpr int kBursts = 250;
  constexpr int kPerBurst = 4000;
  for (int burst = 0; burst < kBursts; ++burst) {
    for (int i = 0; i < kPerBurst; ++i) {
      auv::proto::CanFrame f;
      f.id = static_cast<std::uint32_t>(rng() & 0x7FFU);
      f.len = 8;
      const std::uint64_t bits = rng();
      for (std::size_t k = 0; k < 8; ++k) {
        f.data[k] = static_cast<std::uint8_t>(bits >> (8U * k));
      }
      b.send_raw(f);
    }
    for (int polls = 0; polls < 100; ++polls) {
      const auv::firmware::PollResult r = b.loop().poll(true);
      flood_sync = flood_sync || r.sync;
      if (r.frames == 0) {
        break;
      }
    }
    if (with_sensors) {
      b.send_sensors();
      b.send_heartbeat();
    }
    // A flood frame that passes the CRC on the Sync ID can make the next legitimate Sync look
    // like a counter jump: that Sync is lost (a denial, tolerated by the Sync rules), never a
    // step of the flood's.
    lost_syncs += b.step() ? 0 : 1;
    expect_thrust_justified(b, b);
    if (!with_sensors) {
      for (std::size_t s = 0; s < kSensorCount; ++s) {
        EXPECT_FALSE(usable(b.loop().last().health.status[s]))
            << "burst " << burst << " made sensor " << s << " look fresh";
      }
    }
    EXPECT_NE(b.loop().last().mode, Mode::kArmed) << "burst " << burst << " armed the vehicle";
    EXPECT_FALSE(b.any_thrust());
  }
  EXPECT_LE(lost_syncs, 10) << "legitimate Syncs lost to the flood";
  return flood_sync;
}

// Random-frame flood, 10^6 frames, no sensors on the bus: no flood frame starts a step, no
// sensor ever looks fresh, the vehicle never arms, thrust stays zero.
TEST(FaultMatrix, RandomFloodWithoutSensorsChangesNothing) {
  LoopBench b(shipped_config());
  for (int i = 0; i < 3; ++i) {
    b.send_heartbeat();
    ASSERT_TRUE(b.step());
  }
  const std::uint64_t steps_before = b.loop().counters().steps;
  EXPECT_FALSE(random_flood(b, false, 12));
  EXPECT_GE(b.loop().counters().steps, steps_before + 240U);
  EXPECT_LE(b.loop().counters().steps, steps_before + 250U);
  EXPECT_GT(b.loop().rx_rejected(), 900'000U);
}

// The same flood over a healthy, disarmed vehicle: it never arms and thrust stays zero.
TEST(FaultMatrix, RandomFloodNeverArmsAHealthyVehicle) {
  LoopBench b(shipped_config());
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
  EXPECT_FALSE(random_flood(b, true, 34));
}

// ENOBUFS: the transmit queue is full for 10 periods. Sends are counted as tx_failures, the
// loop keeps its schedule and mode, and setpoints flow again when space returns.
TEST(FaultMatrix, FullTransmitQueueIsCountedAndRecovers) {
  LoopBench b(default_config());
  arm_and_track(b);
  b.faults().no_space = true;
  const std::uint64_t frames_before = b.setpoint_frames();
  for (int i = 0; i < 10; ++i) {
    checked_step(b);
  }
  EXPECT_EQ(b.setpoint_frames(), frames_before);
  EXPECT_GE(b.loop().counters().tx_failures, 10U * auv::firmware::kSetpointFrames);
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  b.faults().no_space = false;
  checked_step(b);
  EXPECT_EQ(b.setpoint_frames(), frames_before + auv::firmware::kSetpointFrames);
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
}

// Bus-off / interface down, then up (real-time scheduling: no Sync needed). Down: every send
// fails (counted), nothing is received, the sensors go stale -> failsafe; without depth the
// firmware's output is zero and disarmed. Up: frames flow again; the failsafe stays latched and
// holds depth once depth is fresh.
TEST(FaultMatrix, InterfaceDownAndUp) {
  LoopBench b(default_config());
  for (int i = 0; i < 3; ++i) {
    b.send_sensors();
    b.send_heartbeat();
    b.rt_step();
  }
  b.arm();
  b.send_sensors();
  b.send_heartbeat();
  b.rt_step();
  ASSERT_EQ(b.loop().last().mode, Mode::kArmed);
  b.faults().down = true;
  for (int i = 0; i < 30; ++i) {
    b.send_sensors();
    b.send_heartbeat();
    b.rt_step();
  }
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_FALSE(b.loop().last().setpoints_armed);
  EXPECT_FALSE(b.loop().last().allocation.thrust_n.any());
  EXPECT_GT(b.loop().counters().tx_failures, 30U);
  const std::uint64_t frames_down = b.setpoint_frames();
  b.faults().down = false;
  for (int i = 0; i < 3; ++i) {
    b.send_sensors();
    b.send_heartbeat();
    b.rt_step();
    expect_thrust_justified(b, b);
  }
  EXPECT_GT(b.setpoint_frames(), frames_down);
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_TRUE(b.loop().last().setpoints_armed);  // depth fresh again: the depth hold resumes
}

// Bus time going backwards (a restarted lock-step simulator): after three consistent Syncs the
// firmware takes the new time base and forgets every sample, heartbeat and telemetry of the old
// one: an armed vehicle enters the failsafe (sensors missing), and arming is refused until
// fresh samples of the new time base are trusted. The heartbeat never stops.
TEST(FaultMatrix, BusTimeGoingBackwardsForgetsTheOldTimeBase) {
  FirmwareConfig cfg = default_config();
  cfg.sensors.plausibility.confirm_samples = 2;  // the shipped trust rule
  LoopBench b(cfg);
  b.set_now_ns(100'000 * kNsPerMs);
  arm_and_track(b);
  (void)events(b);
  const std::uint64_t heartbeats = b.firmware_heartbeats();
  b.set_now_ns(1'000 * kNsPerMs);  // the simulator restarted
  for (int i = 0; i < 3; ++i) {
    b.send_heartbeat();
    b.step();
  }
  EXPECT_EQ(b.loop().counters().sync_reanchors, 1U);
  EXPECT_EQ(b.loop().last().mode, Mode::kFailsafe);
  EXPECT_FALSE(b.any_thrust());
  for (std::size_t s = 0; s < kSensorCount; ++s) {
    EXPECT_FALSE(usable(b.loop().last().health.status[s]));
  }
  EXPECT_GT(b.firmware_heartbeats(), heartbeats);
  bool restart_logged = false;
  for (const LoopEvent& e : events(b)) {
    restart_logged = restart_logged || e.kind == LoopEventKind::kTimeBaseRestart;
  }
  EXPECT_TRUE(restart_logged);
  // Disarm, then arm with one sample of each sensor only: refused (not yet trusted).
  b.send_command(proto::CommandCode::kDisarm);
  b.send_heartbeat();
  b.step();
  b.send_sensors(5.0);
  b.send_heartbeat();
  b.arm();
  b.step();
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  b.send_sensors(5.0);
  b.send_heartbeat();
  b.arm();
  b.step();
  EXPECT_EQ(b.loop().last().mode, Mode::kArmed);
  EXPECT_DOUBLE_EQ(b.loop().last().estimate.pose(2), 5.0);
}

// The run's totals survive a new time base (a restarted simulator): the navigation filter is
// built anew, its counters (fused, gated, late, ...) and the sensors' run on, 64-bit.
TEST(FaultMatrix, CountersRunOnAcrossANewTimeBase) {
  static_assert(sizeof(auv::firmware::NavCounters{}.fused[0]) == 8);
  static_assert(sizeof(auv::firmware::SensorCounters{}.accepted) == 8);
  LoopBench b(shipped_config());
  b.set_now_ns(100'000 * kNsPerMs);
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(b.healthy_step());
  }
  const auto nav_fused = [&b]() {
    std::uint64_t n = 0;
    for (const std::uint64_t f : b.loop().front_end().nav_filter().counters().fused) {
      n += f;
    }
    return n;
  };
  const std::uint64_t fused_before = nav_fused();
  const std::uint64_t imu_before = b.loop().front_end().nav_filter().counters().imu_samples;
  const std::uint64_t depth_before = b.loop().front_end().counters(SensorId::kDepth).accepted;
  ASSERT_GT(imu_before, 0U);
  b.set_now_ns(1'000 * kNsPerMs);  // the simulator restarted
  for (int i = 0; i < 3; ++i) {
    b.send_heartbeat();
    b.step();
  }
  ASSERT_EQ(b.loop().counters().sync_reanchors, 1U);
  EXPECT_GE(nav_fused(), fused_before);
  EXPECT_GE(b.loop().front_end().nav_filter().counters().imu_samples, imu_before);
  EXPECT_GE(b.loop().front_end().counters(SensorId::kDepth).accepted, depth_before);
  for (int i = 0; i < 5; ++i) {
    b.healthy_step();
  }
  // and go on counting on the new time base
  EXPECT_GT(b.loop().front_end().nav_filter().counters().imu_samples, imu_before);
}

// The NaN attack's armed variant through the whole loop: armed and tracking, a burst of 116
// AHRS frames ramping the yaw rate to 16 rad/s within one period, then Syncs 1028 ms apart with
// one AHRS frame (16 rad/s) each. It once ended with the vehicle armed while the filter's
// covariance had an eigenvalue of -5.9e113 (the Syncs were accepted and the covariance
// propagated over each gap). Now every such Sync is refused (counted) and starts no step: on
// that time line the firmware commands no thrust at all (the ESCs' setpoint timeout stops the
// thrusters), and its covariance stays finite and positive semi-definite.
TEST(FaultMatrix, YawRateBurstThenLongSyncGapsCommandNothing) {
  LoopBench b(shipped_config());
  arm_and_track(b);
  const auto ahrs = [&b](TimeNs t_ns, double rate) {
    b.send(proto::Ahrs{true, static_cast<std::uint16_t>((t_ns / kNsPerMs) % 16384),
                       std::remainder(rate * 0.05, 2.0 * std::numbers::pi) + std::numbers::pi,
                       rate});
  };
  for (int k = 1; k <= 116; ++k) {
    ahrs(b.now_ns() - 50 * kNsPerMs + (50 * kNsPerMs * k) / 116, 16.0 * k / 116.0);
  }
  b.send_heartbeat();
  b.step();
  const std::uint64_t steps = b.loop().counters().steps;
  const std::uint64_t setpoint_frames = b.setpoint_frames();
  const std::uint64_t rejected = b.loop().counters().sync_rejected;
  for (int k = 0; k < 200; ++k) {
    b.set_now_ns(b.now_ns() + (1028 - 50) * kNsPerMs);
    ahrs(b.now_ns() - 5 * kNsPerMs, 16.0);
    b.send_heartbeat();
    b.step();
    const Eigen::Matrix<double, 8, 8> p = b.loop().last().estimate_covariance;
    ASSERT_TRUE(p.allFinite()) << "step " << k;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 8, 8>> eig(p);
    ASSERT_GE(eig.eigenvalues().minCoeff(), -1e-9 * std::max(1.0, eig.eigenvalues().maxCoeff()))
        << "step " << k;
  }
  EXPECT_EQ(b.loop().counters().steps, steps) << "a step ran on the attack's time line";
  EXPECT_EQ(b.setpoint_frames(), setpoint_frames) << "thrust commanded on the attack's time line";
  EXPECT_EQ(b.loop().counters().sync_rejected, rejected + 200U);
}

// A 2^32 ms jump: three consistent Syncs near the top of the 32-bit ms range (the model
// estimator, whose propagation once ran once per 5 ms of sample age). No step takes longer
// than the period, whatever the frames' times.
TEST(FaultMatrix, HugeTimeJumpKeepsEveryStepShorterThanThePeriod) {
  FirmwareConfig cfg = default_config();
  cfg.sensors.velocity_policy = auv::firmware::VelocityPolicy::kModel;
  LoopBench b(cfg);
  arm_and_track(b);
  b.set_now_ns(static_cast<TimeNs>(std::numeric_limits<std::uint32_t>::max() - 1000) * kNsPerMs);
  std::chrono::nanoseconds worst{0};
  for (int i = 0; i < 10; ++i) {
    b.send_sensors();
    b.send_heartbeat();
    const auto t0 = std::chrono::steady_clock::now();
    b.step();
    worst = std::max(worst, std::chrono::steady_clock::now() - t0);
  }
  EXPECT_EQ(b.loop().counters().sync_reanchors, 1U);
  EXPECT_LT(worst, std::chrono::milliseconds(50));
}

// Clean stop: shutdown() while tracking sends disarmed, zero-thrust setpoints and a heartbeat in
// state stopping, and queues the stop event.
TEST(FaultMatrix, ShutdownSendsDisarmedZeroSetpoints) {
  LoopBench b(default_config());
  arm_and_track(b);
  ASSERT_TRUE(b.any_thrust());
  (void)events(b);
  b.loop().shutdown(StopReason::kIdle);
  b.drain_vehicle();
  EXPECT_FALSE(b.setpoints(0).armed);
  EXPECT_FALSE(b.any_thrust());
  EXPECT_EQ(b.firmware_heartbeat().state, proto::NodeState::kStopping);
  const std::vector<LoopEvent> ev = events(b);
  ASSERT_FALSE(ev.empty());
  EXPECT_EQ(ev.back().kind, LoopEventKind::kStop);
  EXPECT_EQ(ev.back().stop, StopReason::kIdle);
}

// The event lines an operator reads.
TEST(FaultMatrix, EventLinesNameModesCausesAndReasons) {
  LoopEvent e;
  e.kind = LoopEventKind::kModeChange;
  e.time_ns = 12'345 * kNsPerMs;
  e.from = Mode::kArmed;
  e.to = Mode::kFailsafe;
  e.causes = kCauseSensor;
  e.failed_sensors = 1U << idx(SensorId::kDepth);
  std::array<char, 256> line{};
  auv::firmware::format_event(e, line.data(), line.size());
  EXPECT_STREQ(line.data(), "auv-fw: t=12.345 s mode armed -> failsafe (causes: sensor depth)");
  LoopEvent tr;
  tr.kind = LoopEventKind::kTracking;
  tr.time_ns = 2'000 * kNsPerMs;
  tr.tracking = true;
  auv::firmware::format_event(tr, line.data(), line.size());
  EXPECT_STREQ(
      line.data(),
      "auv-fw: t=2.000 s tracking: the trajectory started (ControllerStatus mode tracking)");
  tr.tracking = false;
  auv::firmware::format_event(tr, line.data(), line.size());
  EXPECT_STREQ(line.data(),
               "auv-fw: t=2.000 s hold: holding the pose (ControllerStatus mode armed_hold)");
  LoopEvent r;
  r.kind = LoopEventKind::kRejectSummary;
  r.counts[static_cast<std::size_t>(RejectCount::kBadCrc)] = 3;
  r.counts[static_cast<std::size_t>(RejectCount::kSampleImplausible)] = 1;
  auv::firmware::format_event(r, line.data(), line.size());
  EXPECT_STREQ(line.data(),
               "auv-fw: t=0.000 s refused since the last report: bad_crc 3 sample_implausible 1");
  std::array<char, 16> tiny{};
  EXPECT_LT(auv::firmware::format_event(r, tiny.data(), tiny.size()), tiny.size());
}

// A burst of sensor frames larger than the period's queue (a stalled reader catching up) drops
// sensor messages, counted, never a command: the disarm that follows the burst is honoured.
TEST(FaultMatrix, SensorBurstNeverDropsACommand) {
  LoopBench b(default_config());
  arm_and_track(b);
  const auto st = static_cast<std::uint16_t>((b.now_ns() / 1'000'000) % 16384);
  for (std::size_t i = 0; i < auv::firmware::kMaxQueuedMessages + 50; ++i) {
    b.send(proto::Ahrs{true, st, 0.1, 0.0});
  }
  b.send_command(proto::CommandCode::kDisarm);
  ASSERT_TRUE(b.step());
  EXPECT_EQ(b.loop().counters().queue_overflows, 50U);
  EXPECT_EQ(b.loop().last().mode, Mode::kDisarmed);
  EXPECT_FALSE(b.any_thrust());
}

}  // namespace
