// The fusion horizon at load (fusion_horizon.hpp): "auto" derived from [time.<sensor>], a
// configured horizon checked against every sensor's worst age on arrival, and the rings' bound,
// each refusal naming the sensor or the key that limits, with the figures.
#include "auv/firmware/estimation/fusion_horizon.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "auv/firmware/core/config.hpp"

namespace {

using auv::firmware::FirmwareConfig;
using auv::firmware::parse_config;

/// The shipped auv-fw.toml.
std::string shipped_text() {
  std::ifstream in(AUV_FW_DEFAULT_CONFIG);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

/// `text` with `key` of table `table` set to `value` (the line's comment dropped).
std::string set(std::string text, const std::string& table, const std::string& key,
                const std::string& value) {
  const std::size_t t = text.find("\n[" + table + "]");
  EXPECT_NE(t, std::string::npos) << "test bug: no table " << table;
  const std::size_t k = text.find("\n" + key + " = ", t + 1);
  EXPECT_NE(k, std::string::npos) << "test bug: no key " << key << " in " << table;
  if (t == std::string::npos || k == std::string::npos) {
    return text;
  }
  const std::size_t end = text.find('\n', k + 1);
  text.replace(k + 1, end - k - 1, key + " = " + value);
  return text;
}

/// The shipped config with the DVL and the fix declared as the simulated sensors (60 ms latency;
/// the shipped file declares the 300 ms worst case): the figures below are for a 160 ms horizon.
std::string default_text() {
  return set(set(shipped_text(), "time.dvl", "max_latency_ms", "60.0"), "time.position",
             "max_latency_ms", "60.0");
}

/// The shipped config with the DVL's and the fix's max_latency_ms set.
std::string with_latency(double dvl_ms, double fix_ms, std::string text = default_text()) {
  text = set(text, "time.dvl", "max_latency_ms", std::to_string(dvl_ms));
  return set(text, "time.position", "max_latency_ms", std::to_string(fix_ms));
}

std::string error_for(const std::string& text) {
  FirmwareConfig cfg;
  std::string err;
  const bool ok = parse_config(text, cfg, err);
  EXPECT_EQ(ok, err.empty());
  return err;
}

FirmwareConfig loaded(const std::string& text) {
  FirmwareConfig cfg;
  std::string err;
  EXPECT_TRUE(parse_config(text, cfg, err)) << err;
  return cfg;
}

// The shipped file says "auto" and declares a DVL up to 300 ms late with its 100 ms ping (worst
// age 350 ms): 400 ms with the 50 ms period. With the simulated 60 ms declared: 110 + 50 ms.
TEST(FusionHorizon, ShippedAutoFollowsTheDvl) {
  const FirmwareConfig shipped = loaded(shipped_text());
  EXPECT_TRUE(shipped.sensors.nav.fusion_delay_auto);
  EXPECT_DOUBLE_EQ(shipped.sensors.nav.fusion_delay_ms, 400.0);
  EXPECT_EQ(auv::firmware::describe_fusion_horizon(shipped.time, 50.0, shipped.sensors.nav),
            "400 ms (auto: dvl worst age 350 ms + one 50 ms period)");
  const FirmwareConfig cfg = loaded(default_text());
  EXPECT_TRUE(cfg.sensors.nav.fusion_delay_auto);
  EXPECT_DOUBLE_EQ(cfg.sensors.nav.fusion_delay_ms, 160.0);
  EXPECT_DOUBLE_EQ(auv::firmware::worst_age_ms(cfg.time.stamp[0]), 110.0);
  EXPECT_EQ(auv::firmware::describe_fusion_horizon(cfg.time, 50.0, cfg.sensors.nav),
            "160 ms (auto: dvl worst age 110 ms + one 50 ms period)");
}

// A DVL and a fix 300 ms late: "auto" gives the DVL's 350 ms (300 + half the 100 ms ping) plus
// a period, 400 ms, within the rings; the oldest sensor decides.
TEST(FusionHorizon, AutoFollowsTheOldestSensor) {
  EXPECT_DOUBLE_EQ(loaded(with_latency(300.0, 300.0)).sensors.nav.fusion_delay_ms, 400.0);
  // The fix older than the DVL: the fix decides (500 + 50).
  EXPECT_DOUBLE_EQ(loaded(with_latency(60.0, 500.0)).sensors.nav.fusion_delay_ms, 550.0);
  // A sensor stamped on reception is as old as its receive_latency_ms.
  std::string text = set(default_text(), "time.depth", "stamp", "\"receive\"");
  text = set(text, "time.depth", "receive_latency_ms", "250.0");
  EXPECT_DOUBLE_EQ(loaded(text).sensors.nav.fusion_delay_ms, 300.0);
}

// The user raised fusion_delay_ms to 300 ms and was refused naming imu_max_rate_hz:
// the rings now hold it (and up to 1160 ms at 200 Hz, Ts = 50 ms: 1210 ms less the half of the
// DVL's 100 ms ping the IMU ring keeps before the horizon).
TEST(FusionHorizon, AConfiguredLongHorizonLoads) {
  const FirmwareConfig cfg =
      loaded(set(with_latency(300.0, 300.0), "navigation", "fusion_delay_ms", "350.0"));
  EXPECT_FALSE(cfg.sensors.nav.fusion_delay_auto);
  EXPECT_DOUBLE_EQ(cfg.sensors.nav.fusion_delay_ms, 350.0);
  EXPECT_DOUBLE_EQ(loaded(set(default_text(), "navigation", "fusion_delay_ms", "1160.0"))
                       .sensors.nav.fusion_delay_ms,
                   1160.0);
  EXPECT_NE(error_for(set(default_text(), "navigation", "fusion_delay_ms", "1161.0"))
                .find("fusion_delay_ms = 1161 is too long"),
            std::string::npos);
}

// Refusal: a configured horizon shorter than a sensor's worst age, the DVL (150 ms
// latency, mid-ping stamp: 200 ms) on 150 ms. The message names the sensor, its age and how it
// is made up, the horizon, and what to set.
TEST(FusionHorizon, HorizonShorterThanTheDvlsAgeIsRefusedNamingIt) {
  const std::string text = set(with_latency(150.0, 60.0), "navigation", "fusion_delay_ms", "150.0");
  EXPECT_EQ(error_for(text),
            "config: navigation.fusion_delay_ms = 150 is shorter than the dvl's worst age on "
            "arrival, 200 ms (time.dvl max_latency_ms 150 + window_ms 100 / 2): its samples "
            "would be dropped unfused; set fusion_delay_ms >= 200 or \"auto\" (250 ms)");
}

// The same refusal names whichever sensor is too old.
class HorizonAgeRefusal : public ::testing::TestWithParam<const char*> {};
TEST_P(HorizonAgeRefusal, NamesTheSensor) {
  const std::string sensor = GetParam();
  std::string text = set(default_text(), "navigation", "fusion_delay_ms", "150.0");
  text = set(text, "time." + sensor, "max_latency_ms", "180.0");
  text = set(text, "time." + sensor, "window_ms", "0.0");
  EXPECT_EQ(error_for(text), "config: navigation.fusion_delay_ms = 150 is shorter than the " +
                                 sensor + "'s worst age on arrival, 180 ms (time." + sensor +
                                 " max_latency_ms 180): its samples would be dropped unfused; "
                                 "set fusion_delay_ms >= 180 or \"auto\" (230 ms)");
}
INSTANTIATE_TEST_SUITE_P(EverySensor, HorizonAgeRefusal,
                         ::testing::Values("dvl", "position", "depth", "ahrs"));

// Without the filter as the estimator nothing is fused on the horizon: no age refusal.
TEST(FusionHorizon, NoAgeCheckWithoutTheFilter) {
  std::string text = set(with_latency(300.0, 300.0), "navigation", "fusion_delay_ms", "150.0");
  text = set(text, "sensors", "velocity_policy", "\"hold\"");
  EXPECT_EQ(error_for(text), "");
}

// Refusal: "auto" from a sensor so old the horizon does not fit the rings. It names the sensor's
// keys (what the user changed), the horizon and the rings' limit, and the rate that would fit.
TEST(FusionHorizon, AutoHorizonBeyondTheRingsNamesTheSensor) {
  EXPECT_EQ(error_for(with_latency(1500.0, 60.0)),
            "config: navigation.fusion_delay_ms = \"auto\" gives 1600 ms, the dvl's worst age on "
            "arrival 1550 ms (time.dvl max_latency_ms 1500 + window_ms 100 / 2) + one 50 ms "
            "period: too long, the filter's 256-sample rings at imu_max_rate_hz = 200 with the "
            "50 ms period hold at most 1160 ms; lower time.dvl.max_latency_ms or window_ms, or "
            "imu_max_rate_hz to at most 148.2 Hz");
}

// Refusal: a configured horizon beyond the rings names fusion_delay_ms, not imu_max_rate_hz
// (the rate is the shipped one; the horizon is what does not fit).
TEST(FusionHorizon, ConfiguredHorizonBeyondTheRingsNamesTheHorizon) {
  EXPECT_EQ(error_for(set(default_text(), "navigation", "fusion_delay_ms", "1500.0")),
            "config: navigation.fusion_delay_ms = 1500 is too long: the filter's 256-sample "
            "rings at imu_max_rate_hz = 200 with the 50 ms period hold at most 1160 ms (set "
            "fusion_delay_ms <= 1160 ms, or imu_max_rate_hz <= 157.5 Hz at this horizon)");
}

// Refusal: a rate the rings cannot hold even without a horizon names imu_max_rate_hz.
TEST(FusionHorizon, RateBeyondTheRingsNamesTheRate) {
  std::string text = set(default_text(), "navigation", "imu_max_rate_hz", "2000.0");
  text = set(text, "loop", "period_ms", "200.0");
  EXPECT_EQ(error_for(text),
            "config: navigation.imu_max_rate_hz = 2000 is more than the filter's 256-sample "
            "rings hold even without a fusion horizon at the 200 ms period (at most 1008 Hz)");
  // At Ts = 50 ms the same rate fits without a horizon: the horizon is named, with the rate.
  const std::string fast =
      error_for(set(default_text(), "navigation", "imu_max_rate_hz", "2000.0"));
  EXPECT_EQ(fast.rfind("config: navigation.fusion_delay_ms = \"auto\" gives 160 ms", 0), 0U)
      << fast;
  EXPECT_NE(fast.find("imu_max_rate_hz to at most 969.2 Hz"), std::string::npos) << fast;
}

// Refusal: a sensor timeout shorter than the sensor's worst age (the front end would refuse
// every sample as too old before the filter saw it).
TEST(FusionHorizon, TimeoutShorterThanTheAgeIsRefused) {
  EXPECT_EQ(error_for(with_latency(1050.0, 60.0)),
            "config: sensors.dvl_timeout_ms = 1000 is shorter than the dvl's worst age on "
            "arrival, 1100 ms (time.dvl max_latency_ms 1050 + window_ms 100 / 2): every sample "
            "would be refused as too old");
}

// Refusal: a value that is neither a number in range nor "auto".
TEST(FusionHorizon, BadValuesAreRefused) {
  EXPECT_EQ(error_for(set(default_text(), "navigation", "fusion_delay_ms", "\"automatic\"")),
            "config: navigation.fusion_delay_ms must be a number in [1, 2000] or \"auto\", got "
            "\"automatic\"");
  EXPECT_EQ(error_for(set(default_text(), "navigation", "fusion_delay_ms", "true")),
            "config: navigation.fusion_delay_ms must be a number in [1, 2000] or \"auto\"");
  EXPECT_EQ(error_for(set(default_text(), "navigation", "fusion_delay_ms", "0.5")),
            "config: navigation.fusion_delay_ms must be in [1, 2000], got 0.5");
  EXPECT_EQ(error_for(set(default_text(), "time.dvl", "window_ms", "-1.0")),
            "config: time.dvl.window_ms must be in [0, 10000], got -1");
  EXPECT_EQ(error_for(set(default_text(), "time.ahrs", "max_latency_ms", "1e300")),
            "config: time.ahrs.max_latency_ms must be in [0, 10000], got 1e+300");
}

}  // namespace
