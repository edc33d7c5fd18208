// The navigation filter's fusion horizon against the sensors' ages (docs/firmware.md, "Fusion
// horizon").
//
// A sample reaches the filter some time after its time of validity: its age on arrival, at
// worst the sensor's latency (from the end of the sample's window to its frame on the bus) plus
// half the window of a sample averaged over it and stamped at its middle (a DVL's ping). A frame
// is handed to the filter at the first step at or after its arrival and refused when older than
// the previous step's horizon (now - fusion_delay), so a sensor's samples are all fused exactly
// when its worst age is at most fusion_delay_ms; an older one is dropped (counted per aid,
// NavCounters::rejected_late). This file derives the horizon from the configured ages
// (fusion_delay_ms = "auto": the oldest sensor's worst age plus one control period of margin for
// latency jitter and bus queueing) or checks a configured one against them, and checks that the
// horizon fits the filter's fixed rings, each time naming the key that limits.
//
// Start-up only: allocates its messages.
#pragma once

#include <string>

#include "auv/firmware/can/time_base.hpp"
#include "auv/firmware/estimation/nav_filter.hpp"
#include "auv/firmware/estimation/sensor_frontend.hpp"

namespace auv::firmware {

/// Margin of a derived ("auto") horizon over the oldest sensor's worst age, in control periods.
inline constexpr double kAutoHorizonMarginPeriods = 1.0;
/// The longest horizon admitted (the schema's bound of fusion_delay_ms).
inline constexpr double kMaxFusionDelayMs = 2000.0;

/// Worst age of one sensor's sample on arrival, ms: max_latency_ms + window_ms / 2; with
/// stamp = "receive" at least receive_latency_ms (the stamp is the reception time minus it).
double worst_age_ms(const SensorStampConfig& s);

struct OldestSensor {
  SensorId sensor = SensorId::kDvl;
  double age_ms = 0.0;  ///< worst_age_ms() of that sensor
};
/// The sensor with the largest worst age (the first in SensorId order on ties).
OldestSensor oldest_sensor(const TimeConfig& t);

/// The derived horizon: the oldest sensor's worst age plus kAutoHorizonMarginPeriods periods.
double auto_fusion_delay_ms(const TimeConfig& t, double period_ms);

/// The longest fusion_delay_ms the rings hold at this rate and period (<= 0: none fits), and the
/// highest imu_max_rate_hz they hold at this horizon (nav_ring_samples, kNavRingCapacity).
/// before_horizon_ms: what the IMU ring keeps before the horizon besides (half the DVL's window).
double max_fusion_delay_ms(double imu_max_rate_hz, double period_ms,
                           double before_horizon_ms = 0.0);
double max_imu_rate_hz(double fusion_delay_ms, double period_ms, double before_horizon_ms = 0.0);

/// Loader step: resolves sensors.nav.fusion_delay_ms when fusion_delay_auto, then checks, in
/// order, that the horizon fits the rings (naming imu_max_rate_hz only when no horizon would
/// fit at that rate, else fusion_delay_ms, or the oldest sensor's keys when "auto"), that every
/// sensor's worst age is within it (with the navigation filter as the estimator), and that
/// every sensor's timeout is at least its worst age. "" when usable, else the message after
/// "config: ", e.g.
///   navigation.fusion_delay_ms = 150 is shorter than the dvl's worst age on arrival, 200 ms
///   (time.dvl max_latency_ms 150 + window_ms 100 / 2): its samples would be dropped unfused;
///   set fusion_delay_ms >= 200 or "auto" (250 ms)
std::string resolve_fusion_horizon(const TimeConfig& time, double period_ms,
                                   FrontEndConfig& sensors);

/// One line on how the horizon was chosen, e.g. "160 ms (auto: dvl worst age 110 ms + one 50 ms
/// period)" or "150 ms (configured; oldest sensor dvl, 110 ms)".
std::string describe_fusion_horizon(const TimeConfig& time, double period_ms,
                                    const NavFilterConfig& nav);

}  // namespace auv::firmware
