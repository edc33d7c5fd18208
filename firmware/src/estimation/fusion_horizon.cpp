#include "auv/firmware/estimation/fusion_horizon.hpp"

#include <algorithm>
#include <cmath>

#include "auv/config/config_schema.hpp"

namespace auv::firmware {
namespace {

using auv::config::format_number;

std::string name_of(SensorId id) {
  return std::string(to_string(id));
}

/// A bound for a message: rounded down to 0.1 (a figure the user can set and that still fits).
std::string floor_text(double v) {
  return format_number(std::floor(v * 10.0) / 10.0);
}

/// "(time.dvl max_latency_ms 150 + window_ms 100 / 2)" or "(time.dvl receive_latency_ms 107.5)".
std::string age_terms(SensorId id, const SensorStampConfig& s) {
  const std::string table = "time." + name_of(id);
  const double stamped = s.max_latency_ms + 0.5 * s.window_ms;
  if (s.source == StampSource::kReceive && s.receive_latency_ms > stamped) {
    return "(" + table + " receive_latency_ms " + format_number(s.receive_latency_ms) + ")";
  }
  std::string t = "(" + table + " max_latency_ms " + format_number(s.max_latency_ms);
  if (s.window_ms > 0.0) {
    t += " + window_ms " + format_number(s.window_ms) + " / 2";
  }
  return t + ")";
}

std::string periods_text(double period_ms) {
  const std::string p = format_number(period_ms) + " ms period";
  return kAutoHorizonMarginPeriods == 1.0 ? "one " + p
                                          : format_number(kAutoHorizonMarginPeriods) + " x " + p;
}

}  // namespace

double worst_age_ms(const SensorStampConfig& s) {
  const double stamped = s.max_latency_ms + 0.5 * s.window_ms;
  return s.source == StampSource::kReceive ? std::max(stamped, s.receive_latency_ms) : stamped;
}

OldestSensor oldest_sensor(const TimeConfig& t) {
  OldestSensor o;
  o.age_ms = worst_age_ms(t.stamp[0]);
  for (std::size_t i = 1; i < kSensorCount; ++i) {
    const double age = worst_age_ms(t.stamp[i]);
    if (age > o.age_ms) {
      o = OldestSensor{static_cast<SensorId>(i), age};
    }
  }
  return o;
}

double auto_fusion_delay_ms(const TimeConfig& t, double period_ms) {
  return oldest_sensor(t).age_ms + kAutoHorizonMarginPeriods * period_ms;
}

double max_fusion_delay_ms(double imu_max_rate_hz, double period_ms, double before_horizon_ms) {
  const double ring_ms = (static_cast<double>(kNavRingCapacity) - 4.0) / imu_max_rate_hz * 1e3;
  return std::min(ring_ms - period_ms - before_horizon_ms, kMaxFusionDelayMs);
}

double max_imu_rate_hz(double fusion_delay_ms, double period_ms, double before_horizon_ms) {
  return (static_cast<double>(kNavRingCapacity) - 4.0) /
         ((fusion_delay_ms + period_ms + before_horizon_ms) * 1e-3);
}

std::string resolve_fusion_horizon(const TimeConfig& time, double period_ms,
                                   FrontEndConfig& sensors) {
  NavFilterConfig& nav = sensors.nav;
  const OldestSensor oldest = oldest_sensor(time);
  const std::string oldest_name = name_of(oldest.sensor);
  const SensorStampConfig& oldest_stamp = time.stamp[static_cast<std::size_t>(oldest.sensor)];
  if (nav.fusion_delay_auto) {
    nav.fusion_delay_ms = auto_fusion_delay_ms(time, period_ms);
  }
  const double delay_ms = nav.fusion_delay_ms;
  const double rate_hz = nav.imu_max_rate_hz;
  // The IMU ring also keeps half the DVL's window before the horizon (its samples are window
  // means, NavFilterConfig::dvl_window_ms).
  const double before_ms = 0.5 * time.stamp[static_cast<std::size_t>(SensorId::kDvl)].window_ms;
  const std::string ring = "the filter's " + std::to_string(kNavRingCapacity) + "-sample rings";

  // The rings (and the horizon's own bound).
  const double period_s = period_ms * 1e-3;
  const auto capacity = static_cast<double>(kNavRingCapacity);
  if (nav_ring_samples(before_ms, rate_hz, period_s) > capacity) {
    return "navigation.imu_max_rate_hz = " + format_number(rate_hz) + " is more than " + ring +
           " hold even without a fusion horizon at the " + format_number(period_ms) +
           " ms period (at most " + floor_text(max_imu_rate_hz(0.0, period_ms, before_ms)) + " Hz)";
  }
  const double delay_max_ms = max_fusion_delay_ms(rate_hz, period_ms, before_ms);
  if (delay_ms > delay_max_ms) {
    const bool ring_limited = delay_max_ms < kMaxFusionDelayMs;
    const std::string limit =
        ring_limited
            ? ring + " at imu_max_rate_hz = " + format_number(rate_hz) + " with the " +
                  format_number(period_ms) + " ms period hold at most " + floor_text(delay_max_ms) +
                  " ms"
            : "the longest horizon admitted is " + format_number(kMaxFusionDelayMs) + " ms";
    if (nav.fusion_delay_auto) {
      std::string m =
          "navigation.fusion_delay_ms = \"auto\" gives " + format_number(delay_ms) + " ms, the " +
          oldest_name + "'s worst age on arrival " + format_number(oldest.age_ms) + " ms " +
          age_terms(oldest.sensor, oldest_stamp) + " + " + periods_text(period_ms) +
          ": too long, " + limit + "; lower time." + oldest_name + ".max_latency_ms or window_ms";
      if (ring_limited) {
        m += ", or imu_max_rate_hz to at most " +
             floor_text(max_imu_rate_hz(delay_ms, period_ms, before_ms)) + " Hz";
      }
      return m;
    }
    std::string m = "navigation.fusion_delay_ms = " + format_number(delay_ms) +
                    " is too long: " + limit +
                    " (set fusion_delay_ms <= " + floor_text(delay_max_ms) + " ms";
    if (ring_limited) {
      m +=
          ", or imu_max_rate_hz <= " + floor_text(max_imu_rate_hz(delay_ms, period_ms, before_ms)) +
          " Hz at this horizon";
    }
    return m + ")";
  }

  // Every sensor's samples must arrive within the horizon (the filter is the estimator).
  if (sensors.velocity_policy == VelocityPolicy::kFilter && oldest.age_ms > delay_ms) {
    return "navigation.fusion_delay_ms = " + format_number(delay_ms) + " is shorter than the " +
           oldest_name + "'s worst age on arrival, " + format_number(oldest.age_ms) + " ms " +
           age_terms(oldest.sensor, oldest_stamp) +
           ": its samples would be dropped unfused; set fusion_delay_ms >= " +
           format_number(oldest.age_ms) + " or \"auto\" (" +
           format_number(auto_fusion_delay_ms(time, period_ms)) + " ms)";
  }
  // A sample older than its sensor's freshness timeout is refused by the front end.
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    const auto id = static_cast<SensorId>(i);
    const double age = worst_age_ms(time.stamp[i]);
    if (sensors.timeout_ms[i] < age) {
      return "sensors." + name_of(id) + "_timeout_ms = " + format_number(sensors.timeout_ms[i]) +
             " is shorter than the " + name_of(id) + "'s worst age on arrival, " +
             format_number(age) + " ms " + age_terms(id, time.stamp[i]) +
             ": every sample would be refused as too old";
    }
  }
  return {};
}

std::string describe_fusion_horizon(const TimeConfig& time, double period_ms,
                                    const NavFilterConfig& nav) {
  const OldestSensor oldest = oldest_sensor(time);
  const std::string who =
      name_of(oldest.sensor) + " worst age " + format_number(oldest.age_ms) + " ms";
  if (nav.fusion_delay_auto) {
    return format_number(nav.fusion_delay_ms) + " ms (auto: " + who + " + " +
           periods_text(period_ms) + ")";
  }
  return format_number(nav.fusion_delay_ms) + " ms (configured; oldest sensor " + who + ")";
}

}  // namespace auv::firmware
