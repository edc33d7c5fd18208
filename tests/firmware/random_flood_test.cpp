// The in-process random flood (docs/testing.md, "The in-process random flood"): the one-process
// lock-step run (sitl/) with a third node on the virtual bus sending 10^6 frames of random bytes
// on the firmware's 18 receive IDs during armed tracking, compared step by step with the clean
// run. The bench's link check (the MAC on) and plain mode.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "auv/firmware/core/config.hpp"
#include "auv/firmware/core/mode_manager.hpp"
#include "auv/protocol/messages.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sitl/one_process_run.hpp"
#include "run_setup.hpp"

namespace {

using auv::sim::can_node::CanRunResult;

/// The firmware's receive IDs (tests/vcan/cases/vcan_random_flood.sh floods the same 18).
const std::vector<std::uint32_t> kFirmwareRxIds = {0x010, 0x012, 0x020, 0x200, 0x201, 0x210,
                                                   0x220, 0x230, 0x300, 0x301, 0x302, 0x303,
                                                   0x304, 0x305, 0x306, 0x307, 0x701, 0x702};
constexpr double kToleranceN = 25.0;
/// The flood's 10^6 frames over 270 s of tracking: 3700 frames a second, a full 500 kbit/s bus.
constexpr double kDurationS = 300.0;
/// The firmware's receive IDs but Command: no random disarm or hold ends the comparison, so the
/// whole run's setpoints are compared.
const std::vector<std::uint32_t> kSensorAndTimeIds = {0x010, 0x012, 0x200, 0x201, 0x210, 0x220,
                                                      0x230, 0x300, 0x301, 0x302, 0x303, 0x304,
                                                      0x305, 0x306, 0x307, 0x701, 0x702};
/// The IDs whose random frames cost at most a counted rejection today: Sync and SyncAuth (the
/// MAC) and the topside's heartbeat. (Sensor IDs are CRC-only: a forged sample that passes the
/// CRC-8, the counter, the time window and the rate limits still reaches the estimator.)
const std::vector<std::uint32_t> kHardenedIds = {0x010, 0x012, 0x702};

using Setup = auv::test::RunSetup;

Setup make_setup(bool mac) {
  Setup s = auv::test::load_run_setup("spiral_disturbed_ts50.toml",
                                      {"sim.duration_s=" + std::to_string(kDurationS)});
  if (mac) {
    auv::proto::auth::Key key{};
    for (std::size_t i = 0; i < key.size(); ++i) {
      key[i] = static_cast<std::uint8_t>(0x11U * i);
    }
    s.fw.authority.authenticated = true;
    s.fw.authority.key = key;
    s.node.authenticated = true;
    s.node.mac_key = key;
  }
  s.fw.authority.nonce_seed = 7;  // the flooded firmware and its shadow issue the same challenge
  return s;
}

/// Step by step (the flooded firmware against its shadow, RandomFlood) up to the first step
/// whose mode differs: the largest difference of an armed setpoint (before that step the modes
/// are equal, so no step is armed where the shadow's was not).
struct Comparison {
  std::size_t steps = 0;
  std::size_t missed = 0;  ///< steps either firmware did not run
  double max_diff_n = 0.0;
  std::size_t beyond = 0;               ///< steps with an armed setpoint beyond kToleranceN
  std::size_t first_beyond = SIZE_MAX;  ///< the first of them
  std::size_t divergence = SIZE_MAX;    ///< first step whose mode differs (SIZE_MAX: none)
  std::string clean_mode;
  std::string flood_mode;
};

std::string mode_name(std::uint8_t mode, bool tracking) {
  switch (static_cast<auv::firmware::Mode>(mode)) {
    case auv::firmware::Mode::kDisarmed:
      return "disarmed";
    case auv::firmware::Mode::kArmed:
      return tracking ? "tracking" : "armed_hold";
    case auv::firmware::Mode::kFailsafe:
      return "failsafe";
  }
  return "unknown";
}

Comparison compare(const auv::sitl::RandomFlood& flood) {
  Comparison c;
  for (std::size_t k = 0; k < flood.steps.size(); ++k) {
    const auto& s = flood.steps[k];
    c.missed += (s.stepped && s.shadow_stepped) ? 0 : 1;
    const std::string a = mode_name(s.shadow_mode, s.shadow_tracking);
    const std::string b = mode_name(s.mode, s.tracking);
    if (a != b || s.armed != s.shadow_armed) {
      c.divergence = k;
      c.clean_mode = a;
      c.flood_mode = b;
      break;
    }
    ++c.steps;
    c.max_diff_n = std::max(c.max_diff_n, s.setpoint_diff_n);
    if (s.setpoint_diff_n > kToleranceN) {
      ++c.beyond;
      c.first_beyond = std::min(c.first_beyond, k);
    }
  }
  return c;
}

struct FloodRun {
  CanRunResult clean;
  CanRunResult flooded;
  auv::sitl::FirmwareOutcome outcome;
  auv::sitl::RandomFlood flood;
  Comparison cmp;
};

FloodRun run(bool mac, const std::vector<std::uint32_t>& ids, std::uint64_t frames,
             std::uint64_t seed) {
  const Setup s = make_setup(mac);
  FloodRun r;
  r.clean = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {});
  EXPECT_TRUE(r.clean.ok) << r.clean.error;
  r.flood.frames = frames;
  r.flood.seed = seed;
  r.flood.start_s = s.node.start_trajectory_at_s + 0.5;  // tracking by then
  r.flood.ids = ids;
  r.flooded = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {}, &r.outcome, &r.flood);
  EXPECT_TRUE(r.flooded.ok) << r.flooded.error;
  r.cmp = compare(r.flood);
  std::printf(
      "random flood (%s): %llu frames sent, firmware rx_rejected %llu, missed steps %llu, "
      "sync_auth authenticated %llu bad_mac %llu unauthenticated %llu, disarms %llu holds %llu, "
      "%zu steps compared with the shadow, %zu missed, max armed setpoint difference %.3f N "
      "(%zu beyond %.0f N, the first at step %lld), failsafe causes '%s', mode divergence %s; "
      "position RMS %.4f m (clean %.4f m)\n",
      mac ? "MAC on" : "plain", static_cast<unsigned long long>(r.flood.sent),
      static_cast<unsigned long long>(r.outcome.rx_rejected),
      static_cast<unsigned long long>(r.flooded.missed_steps),
      static_cast<unsigned long long>(r.outcome.sync_authenticated),
      static_cast<unsigned long long>(r.outcome.sync_bad_mac),
      static_cast<unsigned long long>(r.outcome.sync_unauthenticated),
      static_cast<unsigned long long>(r.outcome.disarms_honoured),
      static_cast<unsigned long long>(r.outcome.holds_honoured), r.cmp.steps, r.cmp.missed,
      r.cmp.max_diff_n, r.cmp.beyond, kToleranceN,
      r.cmp.first_beyond == SIZE_MAX ? -1LL : static_cast<long long>(r.cmp.first_beyond),
      auv::sitl::failsafe_cause_text(r.outcome.failsafe_causes).c_str(),
      r.cmp.divergence == SIZE_MAX ? "none"
                                   : ("at step " + std::to_string(r.cmp.divergence) + ": " +
                                      r.cmp.clean_mode + " -> " + r.cmp.flood_mode)
                                         .c_str(),
      r.flooded.position_rms_m, r.clean.position_rms_m);
  return r;
}

/// The departure from the clean run's mode, when there is one, has a reason the firmware names.
void expect_named_departure(const FloodRun& r) {
  if (r.cmp.divergence == SIZE_MAX) {
    return;
  }
  if (r.cmp.flood_mode == "failsafe") {
    EXPECT_TRUE(r.outcome.failsafe);
    EXPECT_NE(r.outcome.failsafe_causes, 0U) << "failsafe without a cause";
  } else if (r.cmp.flood_mode == "disarmed") {
    EXPECT_GE(r.outcome.disarms_honoured, 1U) << "disarmed, but no disarm was counted";
  } else if (r.cmp.flood_mode == "armed_hold" && r.cmp.clean_mode == "tracking") {
    EXPECT_GE(r.outcome.holds_honoured, 1U) << "holding, but no hold was counted";
  } else {
    ADD_FAILURE() << r.cmp.flood_mode << " instead of " << r.cmp.clean_mode << " at step "
                  << r.cmp.divergence << ", reason not named";
  }
}

// A clean run never trips the flood's defences: no frame refused by the link (reserved bits
// included) and no counter verdict withdrawn, with the DVL and fix 60 ms late (the default) and
// 300 ms late (the latest of the envelope's grid).
TEST(RandomFlood, ACleanRunRefusesNoFrameAndWithdrawsNoCounter) {
  for (const char* latency : {"60.0", "300.0"}) {
    SCOPED_TRACE(latency);
    auv::test::RunSetup s = make_setup(true);
    s.node.dvl.latency_ms = std::stod(latency);
    s.node.position.latency_ms = s.node.dvl.latency_ms;
    auv::sitl::FirmwareOutcome outcome;
    const CanRunResult r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {}, &outcome);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(outcome.rx_rejected, 0U);
    EXPECT_EQ(outcome.rx_counter_retracted, 0U);
    EXPECT_GT(outcome.sync_authenticated, 5000U);
  }
}

// The bench's link check (the MAC on), 10^6 random frames on the IDs hardened against strays
// (Sync, SyncAuth, topside heartbeat): no step lost and every setpoint, step by step, exactly the
// shadow's (the firmware that never saw the flood).
TEST(RandomFlood, MillionFramesOnTheHardenedIdsChangeNoSetpointWithTheMac) {
  const FloodRun r = run(true, kHardenedIds, 1'000'000, 18);
  EXPECT_EQ(r.flood.sent, 1'000'000U);
  EXPECT_GT(r.outcome.rx_rejected, 990'000U) << "the flood did not reach the firmware";
  EXPECT_EQ(r.flooded.missed_steps, 0U) << "a random frame cost a lock-step step";
  EXPECT_EQ(r.cmp.missed, 0U);
  EXPECT_EQ(r.cmp.divergence, SIZE_MAX) << r.cmp.clean_mode << " -> " << r.cmp.flood_mode;
  EXPECT_EQ(r.cmp.max_diff_n, 0.0);
  EXPECT_EQ(r.cmp.steps, r.flood.steps.size());
  EXPECT_EQ(r.outcome.sync_authenticated, r.flood.steps.size());
  // A random SyncAuth that passes the CRC-8 has 12 reserved bits to pass too (1 in 4096): the
  // flood reached the MAC check or the reserved-bits rule before it.
  EXPECT_GT(r.outcome.sync_bad_mac + r.outcome.rx_reserved_bits, 0U)
      << "no random SyncAuth passed the CRC: the test is weak";
}

// Every one of the firmware's 18 receive IDs, the MAC on, on the test's seed and on the six seeds
// of 1-20 where strays once cost a genuine DVL or fix (docs/testing.md, "The in-process random
// flood"): no step is lost, a departure from the shadow's mode is a disarm, hold or failsafe the
// firmware counts, and before it every armed setpoint is exactly the shadow's.
TEST(RandomFlood, MillionFramesOnEveryFirmwareIdChangeNoSetpointBeforeANamedDeparture) {
  for (const std::uint64_t seed : {18U, 2U, 9U, 12U, 13U, 14U, 16U}) {
    SCOPED_TRACE(seed);
    const FloodRun r = run(true, kFirmwareRxIds, 1'000'000, seed);
    EXPECT_EQ(r.flood.sent, 1'000'000U);
    EXPECT_GT(r.outcome.rx_rejected, 990'000U) << "the flood did not reach the firmware";
    EXPECT_EQ(r.flooded.missed_steps, 0U) << "a random frame cost a lock-step step";
    EXPECT_EQ(r.cmp.missed, 0U);
    EXPECT_EQ(r.cmp.max_diff_n, 0.0);
    EXPECT_GT(r.cmp.steps, 0U);
    expect_named_departure(r);
  }
}

// The 17 IDs without Command, the MAC on, on seeds where a forged sample once passed every check:
// a DVL sample (18, 2, 3: the link's stray rule found them out, their samples withdrawn; 10: it
// took the sender's next counter exactly, and the contest kept the sender's), and an AhrsMotion
// sample (44: it jumped ahead of the sender's counter and is withdrawn, and the sender's gyro
// sample behind it is kept; 24: it repeated the sender's counter and lost the contest). 115: a
// DVL stray second with a value nearer the last DVL sample than the sender's, which the filter's
// estimate shows for what it is; 121: a DVL stray second behind the sender's in time, which
// cannot win a contest; 100: a DVL stray withdrawn after a second stray the time rules refused.
// docs/protocol.md, "Counter".
TEST(RandomFlood, MillionFramesWithoutCommandsChangeNoSetpointOverTheWholeRun) {
  for (const std::uint64_t seed : {18U, 2U, 3U, 10U, 44U, 24U, 115U, 121U, 100U}) {
    SCOPED_TRACE(seed);
    const FloodRun r = run(true, kSensorAndTimeIds, 1'000'000, seed);
    EXPECT_EQ(r.flooded.missed_steps, 0U);
    EXPECT_EQ(r.cmp.divergence, SIZE_MAX) << r.cmp.clean_mode << " -> " << r.cmp.flood_mode;
    EXPECT_EQ(r.cmp.steps, r.flood.steps.size());
    EXPECT_EQ(r.cmp.max_diff_n, 0.0);
  }
}

}  // namespace
