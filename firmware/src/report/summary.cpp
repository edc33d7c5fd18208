#include "auv/firmware/report/summary.hpp"

#include <array>
#include <cinttypes>
#include <string>
#include <utility>

#include "auv/firmware/estimation/fusion_horizon.hpp"
#include "auv/hal/realtime.hpp"
#include "auv/protocol/codec.hpp"

namespace auv::firmware {

namespace {
/// A name's length as printf's "%.*s" precision: the names are string_views, not C strings.
int width(std::string_view s) {
  return static_cast<int>(s.size());
}
}  // namespace

std::vector<std::uint32_t> firmware_rx_ids() {
  namespace proto = auv::proto;
  std::vector<std::uint32_t> ids;
  for (const proto::MessageSpec& m : proto::kMessages) {
    const bool wanted =
        m.kind == proto::MessageKind::kSync || m.kind == proto::MessageKind::kCommand ||
        m.kind == proto::MessageKind::kSyncAuth || m.kind == proto::MessageKind::kAhrs ||
        m.kind == proto::MessageKind::kAhrsMotion ||
        m.kind == proto::MessageKind::kThrusterTelemetry ||
        m.kind == proto::MessageKind::kPressureDepth ||
        m.kind == proto::MessageKind::kDvlVelocity || m.kind == proto::MessageKind::kPositionFix ||
        (m.kind == proto::MessageKind::kHeartbeat &&
         (m.instance == static_cast<std::uint8_t>(proto::NodeId::kSimulator) ||
          m.instance == static_cast<std::uint8_t>(proto::NodeId::kTopside))) ||
        // The firmware's own IDs: its socket never receives its own sends, so a frame on one of
        // them is another firmware's (CanAdapter: kForeignFirmwareFrames).
        m.sender == "Firmware";
    if (wanted) {
      ids.push_back(m.id);
    }
  }
  return ids;
}

std::string thruster_lag_summary(const ThrusterModel& m) {
  std::string text;
  char line[320];
  for (std::size_t g = 0; g < kLagGroupCount; ++g) {
    const auto group = static_cast<LagGroup>(g);
    const LagEstimate& e = m.estimate(group);
    if (!e.has_thrusters)
      continue;
    const std::string_view name = to_string(group);
    const char* source = !e.identified         ? "prior"
                         : e.from_acceleration ? "acceleration"
                                               : "telemetry";
    std::snprintf(line, sizeof line,
                  "thruster_lag_%.*s: tau_ms %.1f source %s best_ms %.1f plausible_ms %.1f-%.1f "
                  "confidence %.2f samples %.0f lead_gain %.2f safe_down_to_ms %.1f\n",
                  width(name), name.data(), e.tau_s * 1e3, source, e.best_s * 1e3, e.lower_s * 1e3,
                  e.upper_s * 1e3, e.confidence, e.samples, e.lead_gain, e.safe_s * 1e3);
    text += line;
    if (!e.identified && e.tau_s > 0.0) {
      std::snprintf(line, sizeof line,
                    "WARNING: thruster lag (%.*s) not identified: the prior %.1f ms is in use "
                    "with a lead safe down to %.1f ms\n",
                    width(name), name.data(), e.tau_s * 1e3, e.safe_s * 1e3);
      text += line;
    }
  }
  const ThrusterModelCounters& c = m.counters();
  std::snprintf(line, sizeof line,
                "thruster_telemetry: used %" PRIu64 " scored %" PRIu64 " rejected %" PRIu64
                " implausible %" PRIu64 " inconsistent %" PRIu64 " late %" PRIu64 " failed %" PRIu64
                " ignored %" PRIu64 " recovered %" PRIu64 " duplicates %" PRIu64 "\n",
                c.telemetry_used, c.telemetry_scored, c.telemetry_rejected, c.telemetry_implausible,
                c.telemetry_inconsistent, c.telemetry_late, c.telemetry_failed, c.telemetry_ignored,
                c.telemetry_recovered, c.telemetry_duplicates);
  text += line;
  std::string failed;
  for (std::size_t k = 0; k < kMaxThrusters; ++k) {
    if (m.telemetry_failed(k)) {
      failed += " " + std::to_string(k);
    }
  }
  if (!failed.empty()) {
    std::snprintf(line, sizeof line,
                  "WARNING: thruster telemetry failed (refused %d times in a row), ignored:%s\n",
                  kLagTelemetryFailCount, failed.c_str());
  } else {
    line[0] = '\0';
  }
  text += line;
  return text;
}

std::string bus_trust_summary(const CanAdapter& loop) {
  const LoopCounters c = loop.counters();
  std::string text;
  char line[400];
  std::snprintf(line, sizeof line,
                "time_rules: irregular %" PRIu64 " conflicts %" PRIu64 " unexpected %" PRIu64
                " time_faults %" PRIu64 " held_steps %" PRIu64 "\n",
                c.sync_irregular, c.sync_conflicts, c.sync_unexpected, c.time_faults,
                loop.core().counters().held_steps);
  text += line;
  std::snprintf(line, sizeof line,
                "bus_nodes: own_id_frames %" PRIu64 " foreign_firmware %" PRIu64
                " counter_breaks %" PRIu64 " duplicate_senders %" PRIu64 "\n",
                c.own_id_frames, c.foreign_firmware, c.counter_breaks, c.duplicate_senders);
  text += line;
  if (c.time_faults > 0 || c.foreign_firmware > 0 || c.duplicate_senders > 0) {
    std::snprintf(line, sizeof line,
                  "WARNING: the bus has %s%s%s (docs/firmware.md, \"Fault matrix\")\n",
                  c.time_faults > 0 ? "two Sync time lines or irregular Syncs; " : "",
                  c.foreign_firmware > 0 ? "another firmware; " : "",
                  c.duplicate_senders > 0 ? "two senders on one ID" : "");
    text += line;
  }
  return text;
}

namespace {

/// Command authority (command_authority.hpp): every Command by outcome, then the handshake's,
/// the queue's and the MACs' own counters.
void print_command_counters(std::FILE* out, const CanAdapter& loop) {
  namespace proto = auv::proto;
  const CommandAuthority& au = loop.authority();
  const AuthorityCounters& ac = au.counters();
  const std::string_view seed = to_string(au.seed_source());
  std::fprintf(out, "command_authority: %s nonce_seed %.*s\n",
               au.authenticated() ? "authenticated" : "plain", width(seed), seed.data());
  std::fprintf(out, "command_outcomes:");
  for (std::size_t i = 0; i < proto::kCommandOutcomeCount; ++i) {
    const std::string_view outcome = proto::to_string(static_cast<proto::CommandOutcome>(i));
    std::fprintf(out, " %.*s %" PRIu64, width(outcome), outcome.data(), ac.outcomes[i]);
  }
  std::fprintf(out, "\n");
  std::fprintf(out,
               "command_handshake: challenges %" PRIu64 " superseded %" PRIu64 " cancelled %" PRIu64
               " duplicates %" PRIu64 " disarms %" PRIu64 " holds %" PRIu64
               " safe_unauthenticated %" PRIu64 " replies_suppressed %" PRIu64 "\n",
               ac.challenges_issued, ac.challenges_superseded, ac.challenges_cancelled,
               ac.duplicates, ac.disarms_honoured, ac.holds_honoured, ac.safe_unauthenticated,
               ac.replies_suppressed);
  const CommandQueueCounters& cq = loop.command_queue();
  std::fprintf(out,
               "command_queue: queued %" PRIu64 " collapsed %" PRIu64 " superseded %" PRIu64
               " dropped %" PRIu64 " safe_counter_bypass %" PRIu64 "\n",
               cq.queued, cq.collapsed, cq.superseded, cq.overflow, loop.safe_counter_bypass());
  std::fprintf(out,
               "sync_auth: authenticated %" PRIu64 " bad_mac %" PRIu64 " stale %" PRIu64
               " unauthenticated %" PRIu64 "\n",
               ac.sync_authenticated, ac.sync_bad_mac, ac.sync_stale, ac.sync_unauthenticated);
}

/// Each sensor's admission counters (sensor_frontend.hpp), the AHRS motion's after them.
void print_sensor_counters(std::FILE* out, const CanAdapter& loop) {
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    const auto id = static_cast<SensorId>(i);
    const SensorCounters& s = loop.front_end().counters(id);
    const std::string_view name = to_string(id);
    std::fprintf(out,
                 "sensor_%.*s: accepted %" PRIu64 " invalid %" PRIu64
                 " rejected_non_finite %" PRIu64 " rejected_out_of_order %" PRIu64
                 " rejected_future %" PRIu64 " rejected_too_old %" PRIu64
                 " rejected_implausible %" PRIu64 " unconfirmed %" PRIu64 " withdrawn %" PRIu64
                 " contested %" PRIu64 "\n",
                 width(name), name.data(), s.accepted, s.invalid, s.rejected_non_finite,
                 s.rejected_out_of_order, s.rejected_future, s.rejected_too_old,
                 s.rejected_implausible, s.unconfirmed, s.withdrawn, s.contested);
  }
  const SensorCounters& motion = loop.front_end().motion_counters();
  std::fprintf(out,
               "sensor_ahrs_motion: accepted %" PRIu64 " invalid %" PRIu64
               " rejected_non_finite %" PRIu64 " rejected_out_of_order %" PRIu64
               " rejected_future %" PRIu64 " rejected_too_old %" PRIu64
               " rejected_implausible %" PRIu64 " withdrawn %" PRIu64 " contested %" PRIu64 "\n",
               motion.accepted, motion.invalid, motion.rejected_non_finite,
               motion.rejected_out_of_order, motion.rejected_future, motion.rejected_too_old,
               motion.rejected_implausible, motion.withdrawn, motion.contested);
}

/// The time base: TimeSyncs sent as master, and each sensor's sample age when applied (now -
/// sample time on the firmware's clock): a sensor stamped in another clock shows here.
void print_time_base(std::FILE* out, const TimeBase& tb) {
  std::fprintf(out, "time_syncs_sent: %" PRIu64 "\n", tb.time_syncs_sent());
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    const auto id = static_cast<SensorId>(i);
    const SampleAgeStats& a = tb.ages(id);
    const std::string_view name = to_string(id);
    const std::string_view source = to_string(tb.stamp(id).source);
    std::fprintf(out,
                 "time_%.*s: stamp %.*s samples %" PRIu64 " stale_on_arrival %" PRIu64
                 " age_ms last %.1f mean %.1f max %.1f\n",
                 width(name), name.data(), width(source), source.data(), a.samples,
                 a.stale_on_arrival, static_cast<double>(a.last_age_ns) * 1e-6,
                 a.mean_age_ns * 1e-6, static_cast<double>(a.max_age_ns) * 1e-6);
  }
}

/// The loop's periods, overruns, jitter and compute time (realtime.hpp).
void print_timing(std::FILE* out, const TimingStats& timing, const DurationHistogram* compute) {
  std::fprintf(out, "periods: %" PRIu64 "\n", timing.periods);
  std::fprintf(out, "overruns: %" PRIu64 "\n", timing.overruns);
  std::fprintf(out, "skipped_periods: %" PRIu64 "\n", timing.skipped_periods);
  std::fprintf(out, "jitter_us: mean %.1f max %.1f\n", timing.jitter_mean_ns * 1e-3,
               static_cast<double>(timing.jitter_max_ns) * 1e-3);
  std::fprintf(out, "compute_us: mean %.1f max %.1f\n", timing.compute_mean_ns * 1e-3,
               static_cast<double>(timing.compute_max_ns) * 1e-3);
  if (compute != nullptr) {
    std::fprintf(out, "compute_percentiles_us: p50 %.1f p99 %.1f max %.1f over_1ms %" PRIu64 "\n",
                 static_cast<double>(compute->quantile_ns(0.50)) * 1e-3,
                 static_cast<double>(compute->quantile_ns(0.99)) * 1e-3,
                 static_cast<double>(compute->max_ns()) * 1e-3, compute->overflow());
  }
}

}  // namespace

void print_summary(std::FILE* out, const CanAdapter& loop, const TimingStats& timing,
                   const DurationHistogram* compute) {
  namespace proto = auv::proto;
  const LoopCounters& c = loop.counters();
  const ModeCounters& m = loop.modes().counters();
  std::fprintf(out, "steps: %" PRIu64 "\n", c.steps);
  const std::string_view mode = to_string(loop.last().mode);
  std::fprintf(out, "mode: %.*s\n", width(mode), mode.data());
  std::fprintf(out, "failsafe_causes: 0x%x\n", loop.modes().failsafe_causes());
  std::fprintf(out, "failsafe_entries: %u\n", m.failsafe_entries);
  std::fprintf(out, "commands: accepted %u rejected %u\n", m.commands_accepted,
               m.commands_rejected);
  print_command_counters(out, loop);
  std::fprintf(out, "frames_read: %" PRIu64 "\n", c.frames_read);
  std::fprintf(out, "sync_rejected: %" PRIu64 "\n", c.sync_rejected);
  std::fprintf(out, "sync_reanchors: %" PRIu64 "\n", c.sync_reanchors);
  std::fputs(bus_trust_summary(loop).c_str(), out);
  std::fprintf(out, "frames_accepted: %" PRIu64 "\n", loop.receiver().accepted());
  for (std::size_t i = 1; i < proto::kRejectReasonCount; ++i) {
    const auto reason = static_cast<proto::RejectReason>(i);
    const std::string_view name = proto::to_string(reason);
    std::fprintf(out, "rx_rejected_%.*s: %" PRIu64 "\n", width(name), name.data(),
                 loop.receiver().rejected(reason));
  }
  std::fprintf(out, "rx_lost_frames: %" PRIu64 "\n", loop.receiver().lost_frames());
  std::fprintf(out, "rx_counter_retracted: %" PRIu64 "\n", loop.receiver().retracted());
  std::fprintf(out, "queue_overflows: %" PRIu64 "\n", c.queue_overflows);
  std::fprintf(out, "tx_failures: %" PRIu64 "\n", c.tx_failures);
  std::fprintf(out, "sensor_failures: %" PRIu64 "\n", c.sensor_failures);
  std::fprintf(out, "non_finite: %" PRIu64 "\n", c.non_finite);
  print_sensor_counters(out, loop);
  std::fputs(thruster_lag_summary(loop.thruster_model()).c_str(), out);
  std::fprintf(out, "bad_trajectory_id: %" PRIu64 "\n", c.bad_trajectory_id);
  std::fprintf(out, "bad_controller_id: %" PRIu64 "\n", c.bad_controller_id);
  std::fprintf(out, "events_dropped: %" PRIu64 "\n", loop.events_dropped());
  print_time_base(out, loop.time_base());
  std::fprintf(out, "%s", fusion_summary_lines(loop).c_str());
  print_timing(out, timing, compute);
  std::fputs(navigation_summary(loop.core()).c_str(), out);
  const long rss_kib = hal::peak_rss_kib();
  if (rss_kib >= 0) {
    std::fprintf(out, "max_rss_kib: %ld\n", rss_kib);
  }
  std::fprintf(out, "%s", fusion_warning_lines(loop).c_str());
}

namespace {

/// Samples of each sensor the filter dropped for age (SensorId order), and on full rings.
struct FusionDrops {
  std::array<std::uint64_t, kSensorCount> too_old{};
  std::uint64_t ring_full = 0;
};

FusionDrops fusion_drops(const NavCounters& n) {
  FusionDrops d;
  const auto late = [&](NavAid a) { return n.rejected_late[static_cast<std::size_t>(a)]; };
  d.too_old[static_cast<std::size_t>(SensorId::kDvl)] = late(NavAid::kDvl);
  d.too_old[static_cast<std::size_t>(SensorId::kPosition)] = late(NavAid::kPosition);
  d.too_old[static_cast<std::size_t>(SensorId::kDepth)] = late(NavAid::kDepth);
  d.too_old[static_cast<std::size_t>(SensorId::kAhrs)] =
      std::uint64_t{late(NavAid::kHeading)} + n.imu_rejected_late;
  d.ring_full = n.imu_overflow;
  for (const std::uint64_t o : n.overflow) {
    d.ring_full += o;
  }
  return d;
}

/// ostream's 6 significant digits, as the config messages.
std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

TimeConfig stamps_of(const TimeBase& tb) {
  TimeConfig t;
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    t.stamp[i] = tb.stamp(static_cast<SensorId>(i));
  }
  return t;
}

}  // namespace

std::string fusion_summary_lines(const CanAdapter& loop) {
  const FirmwareConfig& cfg = loop.core().config();
  const NavFilterConfig& nav = loop.front_end().nav_filter().config();
  std::string s = "nav_fusion_horizon: " +
                  describe_fusion_horizon(stamps_of(loop.time_base()), cfg.loop.period_ms, nav) +
                  "\n";
  const FusionDrops d = fusion_drops(loop.front_end().nav_filter().counters());
  s += "nav_dropped_too_old:";
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    s +=
        " " + std::string(to_string(static_cast<SensorId>(i))) + " " + std::to_string(d.too_old[i]);
  }
  s += " ring_full " + std::to_string(d.ring_full) + "\n";
  // Measurements of strays the link found out, taken back before fusion (docs/protocol.md,
  // "Counter").
  const NavCounters& n = loop.front_end().nav_filter().counters();
  return s + "nav_withdrawn: dvl " + std::to_string(n.withdrawn[0]) + " position " +
         std::to_string(n.withdrawn[1]) + " depth " + std::to_string(n.withdrawn[2]) + " accel " +
         std::to_string(n.accel_withdrawn) + "\n";
}

std::string fusion_warning_lines(const CanAdapter& loop) {
  const NavFilterConfig& nav = loop.front_end().nav_filter().config();
  const FusionDrops d = fusion_drops(loop.front_end().nav_filter().counters());
  const std::string horizon = number_text(nav.fusion_delay_ms);
  std::string s;
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    if (d.too_old[i] == 0) {
      continue;
    }
    const auto id = static_cast<SensorId>(i);
    const std::string name(to_string(id));
    char oldest[64];
    std::snprintf(oldest, sizeof oldest, "%.1f",
                  static_cast<double>(loop.time_base().ages(id).max_age_ns) * 1e-6);
    s += "WARNING: navigation dropped " + std::to_string(d.too_old[i]) + " " + name +
         " samples older than its " + horizon + " ms fusion horizon on arrival (oldest seen " +
         oldest + " ms at the step): they were never fused; set [time." + name +
         "] max_latency_ms and window_ms to the sensor's (fusion_delay_ms = \"auto\" follows "
         "them)\n";
  }
  if (d.ring_full > 0) {
    s += "WARNING: navigation dropped " + std::to_string(d.ring_full) + " samples on full rings (" +
         std::to_string(kNavRingCapacity) +
         " per sensor): a sensor is faster than [navigation] imu_max_rate_hz = " +
         number_text(nav.imu_max_rate_hz) + " at the " + horizon + " ms horizon\n";
  }
  return s;
}

namespace {

// The innovation monitor (docs/firmware.md, "Consistency"): each aid's standing, its alarms, the
// samples not fused since, and the margins (largest NIS, largest drift statistic). One line.
std::string consistency_line(const NavFilter& f) {
  std::string s;
  char line[256];
  const NavCounters& n = f.counters();
  s += "nav_consistency:";
  for (std::size_t a = 0; a < kNavAidCount; ++a) {
    const auto aid = static_cast<NavAid>(a);
    const std::string_view name = to_string(aid);
    const std::string_view st = to_string(f.aid_state(aid));
    std::snprintf(line, sizeof line,
                  " %.*s %.*s (step %" PRIu64 " drift %" PRIu64 " not_fused %" PRIu64
                  " nis_max %.1f drift_max %.1f)",
                  width(name), name.data(), width(st), st.data(), n.step_alarms[a],
                  n.drift_alarms[a], n.rejected_inconsistent[a], n.nis_max[a], n.drift_max[a]);
    s += line;
  }
  s += "\n";
  return s;
}

}  // namespace

std::string navigation_summary(const VehicleCore& core) {
  std::string s;
  char line[256];
  const std::uint8_t causes = core.modes().failsafe_causes();
  std::string names;
  for (const auto& [bit, name] : kFailsafeCauseNames) {
    if ((causes & bit) != 0) {
      names += ' ';
      names += name;
    }
  }
  const std::string_view mode = to_string(core.last().mode);
  std::snprintf(line, sizeof line, "firmware_mode: %.*s (failsafe causes:%s)\n", width(mode),
                mode.data(), names.empty() ? " none" : names.c_str());
  s += line;
  const CoreCounters& c = core.counters();
  if (core.config().sensors.velocity_policy != VelocityPolicy::kFilter) {
    return s;
  }
  s += "nav_health_steps:";
  for (std::size_t i = 0; i < c.nav_health_steps.size(); ++i) {
    const std::string_view h = to_string(static_cast<NavHealth>(i));
    std::snprintf(line, sizeof line, " %.*s %" PRIu64, width(h), h.data(), c.nav_health_steps[i]);
    s += line;
  }
  s += "\n";
  const NavFilter& f = core.front_end().nav_filter();
  const NavCounters& n = f.counters();
  const auto pos = static_cast<std::size_t>(NavAid::kPosition);
  s += !f.initialised()            ? "nav_start: not initialised\n"
       : n.started_without_fix > 0 ? "nav_start: without a fix (x, y = 0 at the filter's start: "
                                     "the nav frame's horizontal origin)\n"
                                   : "nav_start: at a position fix\n";
  std::snprintf(line, sizeof line, "nav_fixes: fused %" PRIu64 " rejected_gate %" PRIu64 "\n",
                n.fused[pos], n.rejected_gate[pos]);
  s += line;
  s += consistency_line(f);
  std::snprintf(line, sizeof line, "nav_numeric_resets: %" PRIu64 "\n", n.numeric_resets);
  s += line;
  // The admission's envelope and rate-limit refusals of every signal that drives the estimate
  // (a clean run has none: the limits hold what the vehicle can do).
  const SensorFrontEnd& fe = core.front_end();
  s += "sensor_rejected_implausible:";
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    const std::string_view name = to_string(static_cast<SensorId>(i));
    std::snprintf(line, sizeof line, " %.*s %" PRIu64, width(name), name.data(),
                  fe.counters(static_cast<SensorId>(i)).rejected_implausible);
    s += line;
  }
  std::snprintf(line, sizeof line, " ahrs_motion %" PRIu64 "\n",
                fe.motion_counters().rejected_implausible);
  s += line;
  std::snprintf(line, sizeof line, "nav_position_sigma_m: now %.4f max_armed %.4f\n",
                core.front_end().nav_output().position_sigma_m, c.position_sigma_max_m);
  s += line;
  const FailsafeConfig& fs = core.config().failsafe;
  const std::string_view policy = to_string(fs.uncertainty_policy);
  std::snprintf(line, sizeof line,
                "uncertainty_policy: %.*s bound_m %.3f triggers %" PRIu64 " steps_above %" PRIu64,
                width(policy), policy.data(), fs.uncertainty_bound_m, c.uncertainty_triggers,
                c.uncertainty_steps);
  s += line;
  if (c.uncertainty_first_s >= 0.0) {
    std::snprintf(line, sizeof line, " first_s %.2f\n", c.uncertainty_first_s);
    s += line;
  } else {
    s += " first_s none\n";
  }
  return s;
}

void print_log_summary(std::FILE* out, const hal::FrameLog& log, const hal::CandumpWriter& writer) {
  std::fprintf(out,
               "log_frames: written %" PRIu64 " dropped %" PRIu64 " write_errors %" PRIu64
               " out_of_order %" PRIu64 "\n",
               writer.written(), log.dropped(), writer.write_errors(), log.late_records());
}

}  // namespace auv::firmware
