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

#include "auv/firmware/config.hpp"
#include "auv/hal/protocol_messages.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/scenario.hpp"
#include "auv/sitl/one_process_run.hpp"

namespace {

using auv::hal::proto::VehicleMode;
using auv::sim::can_node::CanRunResult;

/// The firmware's receive IDs (tests/vcan/cases/vcan_random_flood.sh floods the same 18).
const std::vector<std::uint32_t> kFirmwareRxIds = {0x010, 0x012, 0x020, 0x200, 0x201, 0x210,
                                                   0x220, 0x230, 0x300, 0x301, 0x302, 0x303,
                                                   0x304, 0x305, 0x306, 0x307, 0x701, 0x702};
constexpr double kToleranceN = 25.0;

struct Setup {
  auv::sim::ScenarioConfig scenario;
  auv::sim::can_node::NodeConfig node;
  auv::firmware::FirmwareConfig fw;
};

Setup make_setup(bool mac) {
  Setup s;
  const auv::sim::ScenarioLoad l =
      auv::sim::load_scenario_file(AUV_SIM_SCENARIO_DIR "/spiral_disturbed_ts50.toml",
                                   {std::string("sim.duration_s=") + (std::getenv("AUV_FLOOD_DUR") ? std::getenv("AUV_FLOOD_DUR") : "40")});
  EXPECT_TRUE(l.config.has_value()) << l.error;
  s.scenario = *l.config;
  std::string err;
  EXPECT_TRUE(auv::sim::can_node::load_node_config(AUV_SIM_CAN_DEFAULT_NODE_CONFIG, s.node, err))
      << err;
  EXPECT_TRUE(auv::firmware::load_config(AUV_FW_DEFAULT_CONFIG, s.fw, err)) << err;
  if (mac) {
    auv::hal::auth::Key key{};
    for (std::size_t i = 0; i < key.size(); ++i) {
      key[i] = static_cast<std::uint8_t>(0x11U * i);
    }
    s.fw.authority.authenticated = true;
    s.fw.authority.key = key;
    s.node.authenticated = true;
    s.node.mac_key = key;
  }
  return s;
}

bool armed(std::uint8_t mode) {
  return mode == static_cast<std::uint8_t>(VehicleMode::kTracking) ||
         mode == static_cast<std::uint8_t>(VehicleMode::kArmedHold);
}

/// Step by step up to the first step whose mode differs: the largest difference of an armed
/// setpoint (before it, the modes are equal, so no step is armed where the clean one was not).
struct Comparison {
  std::size_t steps = 0;
  double max_diff_n = 0.0;
  std::size_t first_beyond = SIZE_MAX;  ///< first step with an armed setpoint beyond tolerance
  std::size_t divergence = SIZE_MAX;  ///< first step whose mode differs (SIZE_MAX: none)
  std::uint8_t clean_mode = 0;
  std::uint8_t flood_mode = 0;
};

Comparison compare(const CanRunResult& clean, const CanRunResult& flood) {
  Comparison c;
  c.steps = std::min(clean.steps.size(), flood.steps.size());
  for (std::size_t k = 0; k < c.steps; ++k) {
    const auto& a = clean.steps[k];
    const auto& b = flood.steps[k];
    if (a.firmware_mode != b.firmware_mode) {
      c.divergence = k;
      c.clean_mode = a.firmware_mode;
      c.flood_mode = b.firmware_mode;
      break;
    }
    if (!armed(b.firmware_mode)) {
      continue;
    }
    for (std::size_t i = 0; i < a.setpoints_n.size(); ++i) {
      const double d = std::abs(a.setpoints_n[i] - b.setpoints_n[i]);
      c.max_diff_n = std::max(c.max_diff_n, d);
      if (d > kToleranceN && c.first_beyond == SIZE_MAX) {
        c.first_beyond = k;
      }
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

FloodRun run(bool mac, std::uint64_t frames, std::uint64_t seed) {
  const Setup s = make_setup(mac);
  FloodRun r;
  r.clean = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {});
  EXPECT_TRUE(r.clean.ok) << r.clean.error;
  r.flood.frames = frames;
  r.flood.seed = seed;
  r.flood.start_s = s.node.start_trajectory_at_s + 0.5;  // tracking by then
  r.flood.ids = kFirmwareRxIds;
  if (const char* ids = std::getenv("AUV_FLOOD_IDS")) {
    r.flood.ids.clear();
    for (const char* p = ids; *p != 0;) {
      char* end = nullptr;
      r.flood.ids.push_back(static_cast<std::uint32_t>(std::strtoul(p, &end, 16)));
      p = *end == ',' ? end + 1 : end;
    }
  }
  r.flooded = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {}, &r.outcome, &r.flood);
  EXPECT_TRUE(r.flooded.ok) << r.flooded.error;
  r.cmp = compare(r.clean, r.flooded);
  std::printf(
      "random flood (%s): %llu frames sent, firmware rx_rejected %llu, missed steps %llu, "
      "sync_auth authenticated %llu bad_mac %llu unauthenticated %llu, disarms %llu holds %llu, "
      "%zu steps compared, max armed setpoint difference %.3f N (first beyond %.0f N: step %lld), "
      "failsafe causes '%s', mode divergence %s\n",
      mac ? "MAC on" : "plain", static_cast<unsigned long long>(r.flood.sent),
      static_cast<unsigned long long>(r.outcome.rx_rejected),
      static_cast<unsigned long long>(r.flooded.missed_steps),
      static_cast<unsigned long long>(r.outcome.sync_authenticated),
      static_cast<unsigned long long>(r.outcome.sync_bad_mac),
      static_cast<unsigned long long>(r.outcome.sync_unauthenticated),
      static_cast<unsigned long long>(r.outcome.disarms_honoured),
      static_cast<unsigned long long>(r.outcome.holds_honoured),
      r.cmp.divergence == SIZE_MAX ? r.cmp.steps : r.cmp.divergence, r.cmp.max_diff_n, kToleranceN,
      r.cmp.first_beyond == SIZE_MAX ? -1LL : static_cast<long long>(r.cmp.first_beyond),
      auv::sitl::failsafe_cause_text(r.outcome.failsafe_causes).c_str(),
      r.cmp.divergence == SIZE_MAX
          ? "none"
          : ("at step " + std::to_string(r.cmp.divergence) + ": " +
             std::to_string(r.cmp.clean_mode) + " -> " + std::to_string(r.cmp.flood_mode))
                .c_str());
  if (std::getenv("AUV_FLOOD_DEBUG") != nullptr) {
    std::printf("%s\n", r.flooded.firmware_lines.c_str());
    for (std::size_t k = 25; k < r.cmp.steps && k < 75; ++k) {
      std::printf("step %zu mode %d/%d sp0 %.1f/%.1f sp4 %.1f/%.1f\n", k, r.clean.steps[k].firmware_mode,
                  r.flooded.steps[k].firmware_mode, r.clean.steps[k].setpoints_n[0],
                  r.flooded.steps[k].setpoints_n[0], r.clean.steps[k].setpoints_n[4],
                  r.flooded.steps[k].setpoints_n[4]);
    }
  }
  return r;
}

/// The departure from the clean run's mode, when there is one, has a reason the firmware names.
void expect_named_departure(const FloodRun& r) {
  if (r.cmp.divergence == SIZE_MAX) {
    return;
  }
  switch (static_cast<VehicleMode>(r.cmp.flood_mode)) {
    case VehicleMode::kFailsafe:
      EXPECT_TRUE(r.outcome.failsafe);
      EXPECT_NE(r.outcome.failsafe_causes, 0U)
          << "failsafe without a cause: "
          << auv::sitl::failsafe_cause_text(r.outcome.failsafe_causes);
      break;
    case VehicleMode::kDisarmed:
      EXPECT_GE(r.outcome.disarms_honoured, 1U) << "disarmed, but no disarm was counted";
      break;
    case VehicleMode::kArmedHold:
      EXPECT_EQ(r.cmp.clean_mode, static_cast<std::uint8_t>(VehicleMode::kTracking))
          << "armed where the clean run was not";
      EXPECT_GE(r.outcome.holds_honoured, 1U) << "holding, but no hold was counted";
      break;
    default:
      ADD_FAILURE() << "mode " << int{r.cmp.flood_mode} << " instead of " << int{r.cmp.clean_mode}
                    << " at step " << r.cmp.divergence << ", reason not named";
  }
}

// The bench's link check (the MAC on): 10^6 random frames on the firmware's receive IDs during
// armed tracking cost no step and change no armed setpoint by more than 25 N from the clean
// run's; a departure from the clean run's mode is a disarm, hold or failsafe the firmware counts.
TEST(RandomFlood, MillionFramesWithTheMacChangeNoSetpoint) {
  const FloodRun r = run(true, 1'000'000, 18);
  EXPECT_EQ(r.flood.sent, 1'000'000U);
  EXPECT_GT(r.outcome.rx_rejected, 900'000U) << "the flood did not reach the firmware";
  EXPECT_EQ(r.flooded.missed_steps, 0U) << "a random frame cost a lock-step step";
  EXPECT_EQ(r.flooded.steps.size(), r.clean.steps.size());
  EXPECT_LE(r.cmp.max_diff_n, kToleranceN);
  expect_named_departure(r);
}

}  // namespace
