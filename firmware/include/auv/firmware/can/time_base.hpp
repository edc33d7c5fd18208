// The vehicle's one time base (docs/firmware.md, "Time base"; docs/protocol.md, "Time base").
//
// The firmware's clock is the bus's time: lock-step, the step's (Sync's) bus time; real time,
// CLOCK_MONOTONIC. The firmware is the bus's time master: it sends TimeSync every
// time.sync_period_ms (TimeSyncSchedule), so a node that follows it stamps its samples in
// firmware time (proto::TimeSyncFollower). A sensor that cannot follow is configured
// stamp = "receive": its sample time is the frame's reception time on the firmware's clock (the
// kernel's SocketCAN receive stamp, mapped to CLOCK_MONOTONIC by hal) minus that sensor's
// configured latency, and the frame's own sample_time is ignored.
//
// Lock-step: the bus has no time between Syncs, so a frame's reception time is the step's bus
// time (the simulator releases every frame due at or before t, then Sync(t)); TimeSync carries the
// step time too. Runs stay bit-identical and deterministic.
//
// Pure: no clock, no I/O; allocation-free, exception-free, O(1) per call.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "auv/firmware/estimation/sensor_frontend.hpp"
#include "auv/protocol/messages.hpp"

namespace auv::firmware {

/// Where a sensor's sample time comes from.
enum class StampSource : std::uint8_t {
  kSensor = 0,   ///< the frame's sample_time (the sensor follows TimeSync, or shares the clock)
  kReceive = 1,  ///< reception time minus the configured latency
};
std::string_view to_string(StampSource source);
bool parse_stamp_source(std::string_view name, StampSource& out);

struct SensorStampConfig {
  StampSource source = StampSource::kSensor;
  double receive_latency_ms = 0.0;  ///< >= 0; used by kReceive only
  /// The sensor's worst latency: from the end of a sample's window (the sample instant of a
  /// point sample) to its frame on the bus. With window_ms it bounds the sample's age on arrival,
  /// which the navigation filter's fusion horizon must cover (fusion_horizon.hpp).
  double max_latency_ms = 0.0;
  /// A sample averaged over a window and stamped at its middle (a DVL's ping): that window; 0
  /// for a point sample.
  double window_ms = 0.0;
};

struct TimeConfig {
  double sync_period_ms = 500.0;  ///< TimeSync period, 0 < period <= 1000 (follower pair gap)
  /// Per SensorId. AhrsMotion is stamped like the AHRS (same sensor, same clock).
  std::array<SensorStampConfig, kSensorCount> stamp{};
};

/// Longest TimeSync period a follower pairs (proto::TimeSyncFollowerConfig::max_pair_gap_ns is
/// 1.5 s, the margin covers the firmware's step granularity and jitter).
inline constexpr double kMaxSyncPeriodMs = 1000.0;

/// Sample time of one sensor frame on the firmware's clock. kSensor: the latest instant <= now_ns
/// whose ms count has the low 14 bits sample_time_ms (unwrap_sample_time). kReceive: rx_time_ns
/// minus receive_latency_ms (rounded to the ns). Pure.
TimeNs resolve_sample_time(const SensorStampConfig& cfg, std::uint16_t sample_time_ms,
                           TimeNs rx_time_ns, TimeNs now_ns);

/// Age statistics of the samples one sensor delivered (now - sample time when applied).
struct SampleAgeStats {
  std::uint64_t samples = 0;
  std::uint64_t stale_on_arrival = 0;  ///< age above the sensor's freshness timeout
  TimeNs last_age_ns = 0;
  TimeNs max_age_ns = 0;
  double mean_age_ns = 0.0;
};

/// Per-sensor resolution with statistics, and the TimeSync schedule of the master.
class TimeBase {
 public:
  /// timeout_ms: each sensor's freshness timeout (FrontEndConfig::timeout_ms), for
  /// SampleAgeStats::stale_on_arrival.
  TimeBase(const TimeConfig& cfg, const std::array<double, kSensorCount>& timeout_ms);

  /// resolve_sample_time() with the sensor's configuration; records the sample's age at now_ns.
  TimeNs sample_time(SensorId sensor, std::uint16_t sample_time_ms, TimeNs rx_time_ns,
                     TimeNs now_ns);

  /// Called once per step with non-decreasing now_ns: true when a TimeSync is due (the first
  /// step, then every sync_period_ms on the grid of the first one; a step late by more than a
  /// period re-aligns the grid). `out` is then the message to send; call time_sync_sent() with
  /// whether it went out: its time is now_ns, carried by the next TimeSync when it was sent.
  bool time_sync_due(TimeNs now_ns, proto::TimeSync& out);
  void time_sync_sent(bool sent);

  const SampleAgeStats& ages(SensorId sensor) const {
    return ages_[static_cast<std::size_t>(sensor)];
  }
  const SensorStampConfig& stamp(SensorId sensor) const {
    return cfg_.stamp[static_cast<std::size_t>(sensor)];
  }
  std::uint64_t time_syncs_sent() const { return time_syncs_sent_; }

 private:
  TimeConfig cfg_;
  TimeNs period_ns_;
  std::array<TimeNs, kSensorCount> timeout_ns_{};
  std::array<SampleAgeStats, kSensorCount> ages_{};

  bool schedule_started_ = false;
  TimeNs next_due_ns_ = 0;
  std::uint8_t sequence_ = 0;
  bool previous_valid_ = false;
  TimeNs pending_time_ns_ = 0;  ///< time of the TimeSync handed out by time_sync_due()
  TimeNs previous_time_ns_ = 0;
  std::uint64_t time_syncs_sent_ = 0;
};

}  // namespace auv::firmware
