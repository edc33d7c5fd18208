#include "auv/firmware/can/time_base.hpp"

#include <algorithm>
#include <cmath>

#include "auv/firmware/can/can_adapter.hpp"

namespace auv::firmware {
namespace {

using hal::ms_to_ns;

}  // namespace

std::string_view to_string(StampSource source) {
  switch (source) {
    case StampSource::kSensor:
      return "sensor";
    case StampSource::kReceive:
      return "receive";
  }
  return "?";
}

bool parse_stamp_source(std::string_view name, StampSource& out) {
  if (name == "sensor") {
    out = StampSource::kSensor;
    return true;
  }
  if (name == "receive") {
    out = StampSource::kReceive;
    return true;
  }
  return false;
}

TimeNs resolve_sample_time(const SensorStampConfig& cfg, std::uint16_t sample_time_ms,
                           TimeNs rx_time_ns, TimeNs now_ns) {
  if (cfg.source == StampSource::kReceive) {
    return rx_time_ns - ms_to_ns(cfg.receive_latency_ms);
  }
  return unwrap_sample_time(sample_time_ms, now_ns);
}

TimeBase::TimeBase(const TimeConfig& cfg, const std::array<double, kSensorCount>& timeout_ms)
    : cfg_(cfg), period_ns_(std::max<TimeNs>(1, ms_to_ns(cfg.sync_period_ms))) {
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    timeout_ns_[i] = ms_to_ns(timeout_ms[i]);
  }
}

TimeNs TimeBase::sample_time(SensorId sensor, std::uint16_t sample_time_ms, TimeNs rx_time_ns,
                             TimeNs now_ns) {
  const auto i = static_cast<std::size_t>(sensor);
  const TimeNs t = resolve_sample_time(cfg_.stamp[i], sample_time_ms, rx_time_ns, now_ns);
  SampleAgeStats& a = ages_[i];
  const TimeNs age = now_ns - t;
  ++a.samples;
  a.last_age_ns = age;
  a.max_age_ns = a.samples == 1 ? age : std::max(a.max_age_ns, age);
  a.mean_age_ns += (static_cast<double>(age) - a.mean_age_ns) / static_cast<double>(a.samples);
  if (age > timeout_ns_[i]) {
    ++a.stale_on_arrival;
  }
  return t;
}

bool TimeBase::time_sync_due(TimeNs now_ns, proto::TimeSync& out) {
  if (!schedule_started_) {
    schedule_started_ = true;
    next_due_ns_ = now_ns;
  }
  if (now_ns < next_due_ns_) {
    return false;
  }
  next_due_ns_ += period_ns_;
  if (next_due_ns_ <= now_ns) {
    next_due_ns_ = now_ns + period_ns_;
  }
  out.previous_valid = previous_valid_;
  out.sequence = sequence_;
  out.previous_time_us =
      previous_valid_ ? static_cast<std::uint64_t>(previous_time_ns_ / 1000) : std::uint64_t{0};
  sequence_ = static_cast<std::uint8_t>((sequence_ + 1U) % proto::kTimeSyncSequenceModulo);
  pending_time_ns_ = now_ns;
  return true;
}

void TimeBase::time_sync_sent(bool sent) {
  previous_valid_ = sent && pending_time_ns_ >= 0;
  previous_time_ns_ = pending_time_ns_;
  if (sent) {
    ++time_syncs_sent_;
  }
}

}  // namespace auv::firmware
