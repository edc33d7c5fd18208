#include "auv/firmware/core/config.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "auv/protocol/messages.hpp"

namespace {

using auv::firmware::FirmwareConfig;
using auv::firmware::load_config;
using auv::firmware::parse_config;

std::string default_text() {
  std::ifstream in(AUV_FW_DEFAULT_CONFIG);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

/// The default file with the first occurrence of `from` replaced by `to` (which must exist).
std::string with(const std::string& from, const std::string& to) {
  std::string text = default_text();
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << "test bug: '" << from << "' not in the default config";
  if (pos != std::string::npos) {
    text.replace(pos, from.size(), to);
  }
  return text;
}

/// The error message parse_config() gives for `text` (empty if it was accepted).
std::string error_for(const std::string& text) {
  FirmwareConfig cfg;
  std::string err;
  const bool ok = parse_config(text, cfg, err);
  EXPECT_EQ(ok, err.empty());
  return err;
}

// The shipped default config loads and carries the documented values.
TEST(FirmwareConfig, DefaultFileLoads) {
  FirmwareConfig cfg;
  std::string err;
  ASSERT_TRUE(load_config(AUV_FW_DEFAULT_CONFIG, cfg, err)) << err;
  EXPECT_DOUBLE_EQ(cfg.loop.period_ms, 50.0);
  EXPECT_DOUBLE_EQ(cfg.controller.dt_s, 0.05);
  EXPECT_DOUBLE_EQ(cfg.controller.tde_delay_s, 0.2);
  EXPECT_EQ(cfg.controller.kind, auv::control::ControllerKind::kGstaTde);
  EXPECT_EQ(cfg.allocation.count, 8U);
  EXPECT_EQ(cfg.thruster_names[7], "lateral_aft_starboard");
  EXPECT_DOUBLE_EQ(cfg.allocation.thrusters[4].x_m, 0.53);
  // Sized for the paper's spiral with margin (docs/simulator.md, "Feasibility").
  EXPECT_DOUBLE_EQ(cfg.allocation.thrusters[0].max_thrust_n, 400.0);
  EXPECT_DOUBLE_EQ(cfg.allocation.thrusters[2].max_thrust_n, 3000.0);
  EXPECT_DOUBLE_EQ(cfg.allocation.thrusters[7].max_thrust_n, 3000.0);
  EXPECT_EQ(cfg.failsafe.action, auv::firmware::FailsafeAction::kHoldDepth);
  EXPECT_EQ(cfg.can.interface, "virtual");
  EXPECT_EQ(cfg.sensors.velocity_policy, auv::firmware::VelocityPolicy::kFilter);
  // With the filter the DVL and the position fix are judged by the filter's health.
  EXPECT_FALSE(cfg.sensors.required[0]);
  EXPECT_TRUE(cfg.sensors.required[2]);
  EXPECT_TRUE(cfg.sensors.nav.fusion_delay_auto);
  EXPECT_DOUBLE_EQ(cfg.sensors.nav.fusion_delay_ms, 400.0);  // "auto" (fusion_horizon_test.cpp)
  EXPECT_DOUBLE_EQ(cfg.sensors.period_s, 0.05);
  EXPECT_DOUBLE_EQ(cfg.thruster_model.time_constant_s, 0.05);
  EXPECT_TRUE(cfg.thruster_model.lag_compensation);
}

// Periods and timeouts are bounded by what the code can represent and the vehicle can do:
// a period that rounds to 0 ns (SIGFPE in the scheduler), one that overflows a cast, and a
// timeout that overflows llround (the firmware would never arm) are refused with the key.
TEST(FirmwareConfig, PeriodsAndTimeoutsAreBounded) {
  EXPECT_EQ(error_for(with("period_ms = 50.0 ", "period_ms = 1e-300 ")),
            "config: loop.period_ms must be in [1, 1000], got 1e-300");
  EXPECT_EQ(error_for(with("period_ms = 50.0 ", "period_ms = 1e300 ")),
            "config: loop.period_ms must be in [1, 1000], got 1e+300");
  EXPECT_EQ(error_for(with("simulator_timeout_ms = 2500.0", "simulator_timeout_ms = 1e300")),
            "config: heartbeat.simulator_timeout_ms must be in [1, 600000], got 1e+300");
  EXPECT_EQ(error_for(with("dvl_timeout_ms = 1000.0", "dvl_timeout_ms = 0.0")),
            "config: sensors.dvl_timeout_ms must be in [1, 600000], got 0");
  EXPECT_EQ(error_for(with("telemetry_timeout_ms = 300.0", "telemetry_timeout_ms = inf")),
            "config: allocation.telemetry_timeout_ms must be a finite number, got inf");
}

// Every other key is bounded too, where it is parsed and with the key in the message: each ms
// or s value that becomes int64 ns (a tiny value rounding to 0 ns, a huge one overflowing
// llround), and every physical quantity (masses, forces, gains, sigmas, lengths, angles), so no
// finite but absurd number reaches the loop.
TEST(FirmwareConfig, EveryKeyIsBounded) {
  EXPECT_EQ(error_for(with("sync_period_ms = 500.0", "sync_period_ms = 1e-300")),
            "config: time.sync_period_ms must be in [10, 1000], got 1e-300");
  EXPECT_EQ(error_for(with("receive_latency_ms = 0.0", "receive_latency_ms = 1e300")),
            "config: time.dvl.receive_latency_ms must be in [0, 10000], got 1e+300");
  EXPECT_EQ(error_for(with("fusion_delay_ms = \"auto\"", "fusion_delay_ms = 1e-300")),
            "config: navigation.fusion_delay_ms must be in [1, 2000], got 1e-300");
  EXPECT_EQ(error_for(with("imu_timeout_ms = 50.0", "imu_timeout_ms = 1e300")),
            "config: navigation.imu_timeout_ms must be in [1, 600000], got 1e+300");
  EXPECT_EQ(error_for(with("heading_fusion_period_ms = 50.0", "heading_fusion_period_ms = 1e300")),
            "config: navigation.heading_fusion_period_ms must be in [0, 600000], got 1e+300");
  EXPECT_EQ(error_for(with("gate_reset_ms = 2000.0", "gate_reset_ms = 1e-300")),
            "config: navigation.gate_reset_ms must be in [1, 600000], got 1e-300");
  EXPECT_EQ(error_for(with("dvl_aid_timeout_ms = 1000.0", "dvl_aid_timeout_ms = 1e300")),
            "config: navigation.dvl_aid_timeout_ms must be in [1, 600000], got 1e+300");
  EXPECT_EQ(error_for(with("dvl_noise_m_s = 0.0032", "dvl_noise_m_s = 1e300")),
            "config: navigation.dvl_noise_m_s must be in (0, 1000], got 1e+300");
  EXPECT_EQ(error_for(with("gate_nis = [15.13, 18.42, 21.11]", "gate_nis = [15.13, 1e300, 21.11]")),
            "config: navigation.gate_nis[1] must be in (0, 1e+06], got 1e+300");
  EXPECT_EQ(error_for(with("tde_delay_s = 0.2 ", "tde_delay_s = 1e300 ")),
            "config: controller.tde_delay_s must be in (0, 10], got 1e+300");
  // The old key in ms is refused with its new name (scenario files and auv-fw share the key).
  EXPECT_EQ(error_for(with("tde_delay_s = 0.2 ", "tde_delay_ms = 200.0 ")),
            "config: controller.tde_delay_ms is no longer read: renamed to tde_delay_s, in "
            "seconds (200 ms = 0.2)");
  EXPECT_EQ(error_for(with("m_u_kg = 391.5", "m_u_kg = 1e300")),
            "config: vehicle.m_u_kg must be in (0, 1e+06], got 1e+300");
  EXPECT_EQ(error_for(with("buoyancy_w_n = -5.0", "buoyancy_w_n = -1e300")),
            "config: vehicle.buoyancy_w_n must be in [-100000, 100000], got -1e+300");
  EXPECT_EQ(error_for(with("k1 = [3.0, 3.0, 3.0, 3.0]", "k1 = [3.0, 3.0, 3.0, 1e300]")),
            "config: controller.k1[3] must be in (0, 1e+06], got 1e+300");
  EXPECT_EQ(error_for(with("delta = [0.2, 0.1, 0.1, 0.1]", "delta = [0.2, 0.1, 1.5, 0.1]")),
            "config: controller.delta[2] must be in [0, 1], got 1.5");
  EXPECT_EQ(error_for(with("kp = [4698.0,", "kp = [1e300,")),
            "config: controller.pid.kp[0] must be in [0, 1e+07] N/m (yaw N m/rad), got 1e+300");
  EXPECT_EQ(error_for(with("hold_depth_max_force_n = 200.0", "hold_depth_max_force_n = 1e300")),
            "config: failsafe.hold_depth_max_force_n must be in (0, 100000], got 1e+300");
  EXPECT_EQ(error_for(with("radius_m = 1.0", "radius_m = 1e300")),
            "config: trajectory.spiral.radius_m must be in [0, 1000], got 1e+300");
  EXPECT_EQ(error_for(with("omega_rad_s = 2.0", "omega_rad_s = -1e300")),
            "config: trajectory.spiral.omega_rad_s must be in [-10, 10], got -1e+300");
  EXPECT_EQ(error_for(with("ramp_end_s = 30.0", "ramp_end_s = 1e300")),
            "config: trajectory.depth_yaw.ramp_end_s must be in [0, 86400], got 1e+300");
  EXPECT_EQ(error_for(with("depth_end_m = 2.0", "depth_end_m = 1e300")),
            "config: trajectory.depth_yaw.depth_end_m must be in [-11000, 11000], got 1e+300");
  EXPECT_EQ(error_for(with("x_m = 0.0", "x_m = 1e300")),
            "config: thrusters[0].x_m must be in [-100, 100], got 1e+300");
}

// The text is checked for UTF-8 before toml++ sees it (toml++ 3.3.0 reaches
// __builtin_unreachable on some invalid UTF-8); the offset of the first bad byte is given.
TEST(FirmwareConfig, InvalidUtf8IsRefusedBeforeParsing) {
  EXPECT_EQ(error_for("[loop]\nperiod_ms = 50.0 # \xC3\x28\n"),
            "config: invalid UTF-8 at byte offset 26");
  EXPECT_EQ(error_for("a = \"\xED\xA0\x80\"\n"), "config: invalid UTF-8 at byte offset 5");
  // Valid multi-byte UTF-8 in a comment is fine (and the file still loads).
  EXPECT_EQ(
      error_for(with("# auv-fw configuration.", "# auv-fw configuration \xC2\xB5s \xE2\x9C\x93.")),
      "");
}

// A config path that is a directory says so (it used to read as an empty file: "loop is
// missing"); a file with invalid UTF-8 names the path and the offset.
TEST(FirmwareConfig, DirectoryAndBinaryFilesAreRefusedWithTheReason) {
  FirmwareConfig cfg;
  std::string err;
  EXPECT_FALSE(load_config("/", cfg, err));
  EXPECT_EQ(err, "config: /: is a directory, not a file");
  const std::string path = ::testing::TempDir() + "/auv_fw_binary_config.toml";
  {
    std::ofstream out(path, std::ios::binary);
    out << "[loop]\n\xFF\xFE";
  }
  EXPECT_FALSE(load_config(path, cfg, err));
  EXPECT_EQ(err, "config: " + path + ": invalid UTF-8 at byte offset 7");
  std::remove(path.c_str());
}

// Navigation keys are checked like every other, and the buffer bound names its keys (every
// refusal of the horizon: fusion_horizon_test.cpp).
TEST(FirmwareConfig, NavigationValuesAreChecked) {
  EXPECT_EQ(error_for(with("fusion_delay_ms = \"auto\"", "fusion_delay_ms = -1.0")),
            "config: navigation.fusion_delay_ms must be in [1, 2000], got -1");
  const std::string big = error_for(with("imu_max_rate_hz = 200.0", "imu_max_rate_hz = 2000.0"));
  EXPECT_NE(big.find("navigation.fusion_delay_ms"), std::string::npos) << big;
  EXPECT_NE(big.find("imu_max_rate_hz"), std::string::npos) << big;
  EXPECT_EQ(error_for(with("dvl_noise_m_s = 0.0032", "dvl_noise = 0.0032")),
            "config: navigation.dvl_noise is not a known field");
  EXPECT_EQ(error_for(with("thruster_time_constant_s = 0.05", "thruster_time_constant_s = 11.0")),
            "config: allocation.thruster_time_constant_s must be in [0, 10], got 11");
}

// The thruster lag's uncertainty range and identification keys are checked, and the prior must
// lie inside the range (docs/firmware.md, "Thruster lag model").
TEST(FirmwareConfig, ThrusterLagKeysAreChecked) {
  EXPECT_EQ(error_for(with("lead_pole_bound = 0.85", "lead_pole_bound = 1.0")),
            "config: allocation.lead_pole_bound must be in [0.05, 0.99], got 1");
  EXPECT_EQ(error_for(with("lag_id_memory_s = 10.0", "lag_id_memory_s = 0.1")),
            "config: allocation.lag_id_memory_s must be in [0.5, 3600], got 0.1");
  EXPECT_EQ(error_for(with("thruster_time_constant_min_s = 0.025",
                           "thruster_time_constant_min_s = 0.06")),
            "config: allocation.thruster_time_constant_s must be 0 or within "
            "[thruster_time_constant_min_s, thruster_time_constant_max_s]");
  EXPECT_EQ(
      error_for(with("thruster_time_constant_max_s = 0.2", "thruster_time_constant_max_s = 0.02")),
      "config: allocation.thruster_time_constant_max_s must be > thruster_time_constant_min_s");
}

/// The TOML text without comments, blank lines and max_thrust_n lines, one line per key.
std::string keys_without_max_thrust(const std::string& path) {
  std::ifstream in(path);
  std::string line, out;
  while (std::getline(in, line)) {
    if (const std::size_t hash = line.find('#'); hash != std::string::npos) {
      line.resize(hash);
    }
    while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) {
      line.pop_back();
    }
    if (line.empty() || line.rfind("max_thrust_n", 0) == 0) {
      continue;
    }
    out += line + "\n";
  }
  return out;
}

// The realistic-thruster config loads, has 100 N thrusters, and is the default config in every
// other key (the two files are kept in step; a section added to one must go into the other).
TEST(FirmwareConfig, RealisticConfigDiffersOnlyInMaxThrust) {
  std::string path = AUV_FW_DEFAULT_CONFIG;
  path.replace(path.rfind("auv-fw.toml"), std::string("auv-fw.toml").size(),
               "auv-fw-realistic.toml");
  FirmwareConfig cfg;
  std::string err;
  ASSERT_TRUE(load_config(path, cfg, err)) << err;
  ASSERT_EQ(cfg.allocation.count, 8U);
  for (std::size_t i = 0; i < cfg.allocation.count; ++i) {
    EXPECT_DOUBLE_EQ(cfg.allocation.thrusters[i].max_thrust_n, 100.0) << i;
  }
  EXPECT_EQ(keys_without_max_thrust(path), keys_without_max_thrust(AUV_FW_DEFAULT_CONFIG));
}

// A bad thruster value is refused with the field's full path and the value.
TEST(FirmwareConfig, NegativeMaxThrustNamesTheThruster) {
  std::string text = default_text();
  // Fourth [[thrusters]] entry is index 3.
  std::size_t pos = 0;
  for (int i = 0; i < 4; ++i) {
    pos = text.find("max_thrust_n = ", pos + 1);
  }
  const auto eol = text.find('\n', pos);
  text.replace(pos, eol - pos, "max_thrust_n = -5");
  EXPECT_EQ(error_for(text), "config: thrusters[3].max_thrust_n must be > 0, got -5");
}

// A missing field is named.
TEST(FirmwareConfig, MissingFieldIsNamed) {
  EXPECT_EQ(error_for(with("depth_timeout_ms = 250.0", "")),
            "config: sensors.depth_timeout_ms is missing");
}

// A misspelt field is refused rather than silently ignored.
TEST(FirmwareConfig, UnknownFieldIsRefused) {
  EXPECT_EQ(error_for(with("period_ms = 50.0", "period_ms = 50.0\nperiod_s = 0.05")),
            "config: loop.period_s is not a known field");
}

// Wrong types are refused.
TEST(FirmwareConfig, WrongTypeIsRefused) {
  EXPECT_EQ(error_for(with("lock_memory = true", "lock_memory = 1")),
            "config: realtime.lock_memory must be true or false");
  EXPECT_EQ(error_for(with("period_ms = 50.0", "period_ms = \"50\"")),
            "config: loop.period_ms must be a number");
}

// Out-of-range numbers, NaN and infinity are refused.
TEST(FirmwareConfig, OutOfRangeAndNonFiniteNumbersAreRefused) {
  EXPECT_EQ(error_for(with("period_ms = 50.0", "period_ms = 0.0")),
            "config: loop.period_ms must be in [1, 1000], got 0");
  EXPECT_EQ(error_for(with("period_ms = 50.0", "period_ms = nan")),
            "config: loop.period_ms must be a finite number, got nan");
  EXPECT_EQ(error_for(with("hold_depth_kp_n_per_m = 200.0", "hold_depth_kp_n_per_m = -inf")),
            "config: failsafe.hold_depth_kp_n_per_m must be a finite number, got -inf");
  EXPECT_EQ(error_for(with("sched_fifo_priority = 80", "sched_fifo_priority = 100")),
            "config: realtime.sched_fifo_priority must be in [0, 99], got 100");
}

// Vector gains need exactly four elements, each checked.
TEST(FirmwareConfig, GainVectorsAreCheckedElementwise) {
  EXPECT_EQ(error_for(with("k1 = [3.0, 3.0, 3.0, 3.0]", "k1 = [3.0, 3.0, 3.0]")),
            "config: controller.k1 must be an array of 4 numbers or one number for all 4");
  EXPECT_EQ(error_for(with("k2 = [5.0, 5.0, 5.0, 5.0]", "k2 = [5.0, 5.0, -1.0, 5.0]")),
            "config: controller.k2[2] must be in (0, 1e+06], got -1");
}

// Names that select behaviour must be one of the documented choices.
TEST(FirmwareConfig, UnknownEnumNamesAreRefused) {
  EXPECT_EQ(error_for(with("kind = \"gsta_tde\"", "kind = \"gsta-tde\"")),
            "config: controller.kind must be \"full_model\", \"nominal_gsta\", \"gsta_tde\", "
            "\"pid\", \"gsta_known_inertia\" or \"tdc\", got \"gsta-tde\"");
  EXPECT_EQ(error_for(with("action = \"hold_depth\"", "action = \"surface\"")),
            "config: failsafe.action must be \"zero_thrust\" or \"hold_depth\", got \"surface\"");
  EXPECT_EQ(error_for(with("saturation = \"group_scale\"", "saturation = \"none\"")),
            "config: allocation.saturation must be \"scale\", \"clip\" or \"group_scale\", got "
            "\"none\"");
  EXPECT_EQ(
      error_for(with("required = [\"depth\",", "required = [\"gps\",")),
      "config: sensors.required[0] must be one of \"dvl\", \"position\", \"depth\", \"ahrs\"");
}

// The velocity policy must be one of the documented names.
TEST(FirmwareConfig, UnknownVelocityPolicyIsRefused) {
  EXPECT_EQ(
      error_for(with("velocity_policy = \"filter\"", "velocity_policy = \"kalman\"")),
      "config: sensors.velocity_policy must be \"filter\", \"hold\" or \"model\", got \"kalman\"");
}

// The navigation-uncertainty keys: the policy's names, the bound and the slow factor's range,
// and the new [navigation] keys' bounds.
TEST(FirmwareConfig, UncertaintyPolicyAndDeadReckoningKeysAreChecked) {
  EXPECT_EQ(error_for(with("uncertainty_policy = \"hold\"", "uncertainty_policy = \"stop\"")),
            "config: failsafe.uncertainty_policy must be \"none\", \"hold\", \"slow\" or "
            "\"surface\", got \"stop\"");
  EXPECT_EQ(error_for(with("uncertainty_bound_m = 0.1", "uncertainty_bound_m = 0.0")),
            "config: failsafe.uncertainty_bound_m must be in (0, 10000], got 0");
  EXPECT_EQ(error_for(with("slow_factor = 0.5", "slow_factor = 1.5")),
            "config: failsafe.slow_factor must be in (0, 1], got 1.5");
  EXPECT_EQ(error_for(with("start_max_distance_m = 1.0", "start_max_distance_m = 0.0")),
            "config: failsafe.start_max_distance_m must be in (0, 10000], got 0");
  EXPECT_EQ(error_for(with("fix_blend_time_s = 0.3", "fix_blend_time_s = -1.0")),
            "config: navigation.fix_blend_time_s must be in [0, 600], got -1");
  EXPECT_EQ(error_for(with("position_aid_timeout_ms = 5000.0", "position_aid_timeout_ms = 0.0")),
            "config: navigation.position_aid_timeout_ms must be in [1, 600000], got 0");
  EXPECT_EQ(error_for(with("init_position_m = 0.02", "init_position_m = 0.0")),
            "config: navigation.init_position_m must be in (0, 1000], got 0");
}

// A thruster stronger than the setpoint frame can carry is refused.
TEST(FirmwareConfig, MaxThrustAboveWireRangeIsRefused) {
  const double range_n = auv::proto::tables::kSetpoints0[1].max;
  std::ostringstream expected;
  expected << "config: thrusters[0].max_thrust_n must be <= " << range_n
           << " (the setpoint frame's range), got 1e+06";
  EXPECT_EQ(error_for(with("max_thrust_n = 400.0", "max_thrust_n = 1000000.0")), expected.str());
}

// A thruster direction must be a unit vector.
TEST(FirmwareConfig, NonUnitThrusterDirectionIsRefused) {
  EXPECT_EQ(error_for(with("direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.6, 1.0]")),
            "config: thrusters[0].direction must be a unit vector, got length 1.16619");
  // Each component is in [-1, 1] before the length is looked at.
  EXPECT_EQ(error_for(with("direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.0, 2.0]")),
            "config: thrusters[0].direction[2] must be in [-1, 1], got 2");
}

// A geometry that cannot produce every generalized force is refused at start-up.
TEST(FirmwareConfig, RankDeficientGeometryIsRefused) {
  std::string text = default_text();
  // Turn every lateral thruster into a surge thruster: no sway force is left.
  std::size_t pos = 0;
  while ((pos = text.find("direction = [0.0, 1.0, 0.0]", pos)) != std::string::npos) {
    text.replace(pos, 27, "direction = [1.0, 0.0, 0.0]");
  }
  EXPECT_EQ(error_for(text),
            "config: thrusters cannot produce every generalized force F_u, F_v, F_w, T_r "
            "(allocation matrix has rank < 4)");
}

// A controller setting the control library refuses is reported too (h shorter than Ts).
TEST(FirmwareConfig, ControllerRefusedByControlValidate) {
  const std::string err = error_for(with("tde_delay_s = 0.2 ", "tde_delay_s = 0.01 "));
  EXPECT_EQ(err.rfind("config: controller refused by control::validate: ", 0), 0U) << err;
}

// TOML syntax errors give the line.
TEST(FirmwareConfig, SyntaxErrorGivesLine) {
  const std::string err = error_for("[loop]\nperiod_ms = = 3\n");
  EXPECT_EQ(err.rfind("config: TOML syntax error at line 2", 0), 0U) << err;
}

// A missing file is an error naming the path.
TEST(FirmwareConfig, MissingFileIsAnError) {
  FirmwareConfig cfg;
  std::string err;
  EXPECT_FALSE(load_config("/nonexistent/auv-fw.toml", cfg, err));
  EXPECT_EQ(err, "config: /nonexistent/auv-fw.toml: no such file");
}

// [time]: the TimeSync period and each sensor's stamp source, strict like every section.
TEST(FirmwareConfig, TimeSectionIsReadAndChecked) {
  FirmwareConfig cfg;
  std::string err;
  ASSERT_TRUE(parse_config(with("[time.dvl]\nstamp = \"sensor\"\nreceive_latency_ms = 0.0",
                                "[time.dvl]\nstamp = \"receive\"\nreceive_latency_ms = 60.0"),
                           cfg, err))
      << err;
  EXPECT_DOUBLE_EQ(cfg.time.sync_period_ms, 500.0);
  EXPECT_EQ(cfg.time.stamp[0].source, auv::firmware::StampSource::kReceive);
  EXPECT_DOUBLE_EQ(cfg.time.stamp[0].receive_latency_ms, 60.0);
  EXPECT_EQ(cfg.time.stamp[3].source, auv::firmware::StampSource::kSensor);

  EXPECT_EQ(error_for(with("[time.dvl]\nstamp = \"sensor\"", "[time.dvl]\nstamp = \"kernel\"")),
            "config: time.dvl.stamp must be \"sensor\" or \"receive\", got \"kernel\"");
  EXPECT_EQ(error_for(with("[time.depth]\nstamp = \"sensor\"\nreceive_latency_ms = 0.0",
                           "[time.depth]\nstamp = \"sensor\"\nreceive_latency_ms = -1.0")),
            "config: time.depth.receive_latency_ms must be in [0, 10000], got -1");
  EXPECT_EQ(error_for(with("sync_period_ms = 500.0", "sync_period_ms = 1500.0")),
            "config: time.sync_period_ms must be in [10, 1000], got 1500");
  EXPECT_EQ(error_for(with("sync_period_ms = 500.0", "sync_period_ms = 0.0")),
            "config: time.sync_period_ms must be in [10, 1000], got 0");
  EXPECT_EQ(error_for(with("sync_period_ms = 500.0", "sync_period_s = 0.5")),
            "config: time.sync_period_s is not a known field");
  const std::string position_table = default_text().substr(
      default_text().find("[time.position]"),
      default_text().find("[time.depth]") - default_text().find("[time.position]"));
  EXPECT_EQ(error_for(with(position_table, "")), "config: time.position is missing");
}

}  // namespace

namespace {
// [authority]: the key is 32 hex digits or empty (never echoed), the seed an integer >= 0, the
// validity and the freshness window bounded.
TEST(FirmwareConfig, AuthoritySectionIsChecked) {
  FirmwareConfig cfg;
  std::string err;
  ASSERT_TRUE(parse_config(default_text(), cfg, err)) << err;
  EXPECT_FALSE(cfg.authority.authenticated);
  EXPECT_EQ(cfg.authority.nonce_seed, 0U);
  ASSERT_TRUE(parse_config(with("mac_key = \"\"", "mac_key = \"000102030405060708090a0b0c0d0e0f\""),
                           cfg, err))
      << err;
  EXPECT_TRUE(cfg.authority.authenticated);
  EXPECT_EQ(cfg.authority.key[15], 0x0F);
  const std::string bad_key = error_for(with("mac_key = \"\"", "mac_key = \"secret-password\""));
  EXPECT_NE(bad_key.find("authority.mac_key"), std::string::npos) << bad_key;
  EXPECT_NE(bad_key.find("15 characters"), std::string::npos) << bad_key;
  EXPECT_EQ(bad_key.find("secret-password"), std::string::npos) << bad_key;
  EXPECT_NE(error_for(with("nonce_seed = 0", "nonce_seed = -3")).find("authority.nonce_seed"),
            std::string::npos);
  EXPECT_NE(error_for(with("challenge_validity_ms = 1000.0", "challenge_validity_ms = 1e300"))
                .find("authority.challenge_validity_ms must be in [50, 60000]"),
            std::string::npos);
  EXPECT_NE(error_for(with("freshness_window_ms = 1000.0", "freshness_window_ms = 5000.0"))
                .find("authority.freshness_window_ms must be in [1, 2000]"),
            std::string::npos);
}
// The plausibility envelope must hold what the vehicle can do with its thrusters (terminal speed,
// acceleration, heave and yaw rate, within each sensor's range): a tighter limit would refuse
// real motion exactly when the vehicle moves hardest.
TEST(FirmwareConfig, PlausibilityBelowTheVehiclesCapabilityIsRefused) {
  const std::string speed = error_for(with("speed_max_m_s = 6.0", "speed_max_m_s = 3.0"));
  EXPECT_NE(speed.find("config: plausibility.speed_max_m_s = 3 is below what the vehicle can do"),
            std::string::npos)
      << speed;
  const std::string yaw = error_for(with("yaw_rate_max_rad_s = 16.0", "yaw_rate_max_rad_s = 2.0"));
  EXPECT_NE(yaw.find("plausibility.yaw_rate_max_rad_s = 2 is below"), std::string::npos) << yaw;
}

}  // namespace
