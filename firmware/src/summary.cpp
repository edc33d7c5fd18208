#include "auv/firmware/summary.hpp"

#include <cinttypes>

#include "auv/hal/protocol_codec.hpp"
#include "auv/hal/realtime.hpp"

namespace auv::firmware {

namespace {
/// A name's length as printf's "%.*s" precision: the names are string_views, not C strings.
int width(std::string_view s) {
  return static_cast<int>(s.size());
}
}  // namespace

std::vector<std::uint32_t> firmware_rx_ids() {
  namespace proto = hal::proto;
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
          m.instance == static_cast<std::uint8_t>(proto::NodeId::kTopside)));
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
                " implausible %" PRIu64 " inconsistent %" PRIu64 " late %" PRIu64 " resets %" PRIu64
                "\n",
                c.telemetry_used, c.telemetry_scored, c.telemetry_rejected, c.telemetry_implausible,
                c.telemetry_inconsistent, c.telemetry_late, c.telemetry_resets);
  text += line;
  return text;
}

void print_summary(std::FILE* out, const FirmwareLoop& loop, const TimingStats& timing,
                   const DurationHistogram* compute) {
  namespace proto = hal::proto;
  const LoopCounters& c = loop.counters();
  const ModeCounters& m = loop.modes().counters();
  std::fprintf(out, "steps: %" PRIu64 "\n", c.steps);
  const std::string_view mode = to_string(loop.last().mode);
  std::fprintf(out, "mode: %.*s\n", width(mode), mode.data());
  std::fprintf(out, "failsafe_causes: 0x%x\n", loop.modes().failsafe_causes());
  std::fprintf(out, "failsafe_entries: %u\n", m.failsafe_entries);
  std::fprintf(out, "commands: accepted %u rejected %u\n", m.commands_accepted,
               m.commands_rejected);
  // Command authority (command_authority.hpp): every Command by outcome, then the handshake's
  // and the MACs' own counters.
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
               "command_handshake: challenges %" PRIu64 " superseded %" PRIu64
               " duplicates %" PRIu64 " disarms %" PRIu64 " holds %" PRIu64
               " safe_unauthenticated %" PRIu64 " replies_suppressed %" PRIu64 "\n",
               ac.challenges_issued, ac.challenges_superseded, ac.duplicates, ac.disarms_honoured,
               ac.holds_honoured, ac.safe_unauthenticated, ac.replies_suppressed);
  std::fprintf(out,
               "sync_auth: authenticated %" PRIu64 " bad_mac %" PRIu64 " stale %" PRIu64
               " unauthenticated %" PRIu64 "\n",
               ac.sync_authenticated, ac.sync_bad_mac, ac.sync_stale, ac.sync_unauthenticated);
  std::fprintf(out, "frames_read: %" PRIu64 "\n", c.frames_read);
  std::fprintf(out, "sync_rejected: %" PRIu64 "\n", c.sync_rejected);
  std::fprintf(out, "sync_reanchors: %" PRIu64 "\n", c.sync_reanchors);
  std::fprintf(out, "frames_accepted: %" PRIu64 "\n", loop.receiver().accepted());
  for (std::size_t i = 1; i < proto::kRejectReasonCount; ++i) {
    const auto reason = static_cast<proto::RejectReason>(i);
    const std::string_view name = proto::to_string(reason);
    std::fprintf(out, "rx_rejected_%.*s: %" PRIu64 "\n", width(name), name.data(),
                 loop.receiver().rejected(reason));
  }
  std::fprintf(out, "rx_lost_frames: %" PRIu64 "\n", loop.receiver().lost_frames());
  std::fprintf(out, "queue_overflows: %" PRIu64 "\n", c.queue_overflows);
  std::fprintf(out, "tx_failures: %" PRIu64 "\n", c.tx_failures);
  std::fprintf(out, "sensor_failures: %" PRIu64 "\n", c.sensor_failures);
  std::fprintf(out, "non_finite: %" PRIu64 "\n", c.non_finite);
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    const auto id = static_cast<SensorId>(i);
    const SensorCounters& s = loop.front_end().counters(id);
    const std::string_view name = to_string(id);
    std::fprintf(out,
                 "sensor_%.*s: accepted %u invalid %u rejected_non_finite %u rejected_out_of_order "
                 "%u rejected_future %u rejected_too_old %u rejected_implausible %u unconfirmed "
                 "%u\n",
                 width(name), name.data(), s.accepted, s.invalid, s.rejected_non_finite,
                 s.rejected_out_of_order, s.rejected_future, s.rejected_too_old,
                 s.rejected_implausible, s.unconfirmed);
  }
  const SensorCounters& motion = loop.front_end().motion_counters();
  std::fprintf(out,
               "sensor_ahrs_motion: accepted %u invalid %u rejected_non_finite %u "
               "rejected_out_of_order %u rejected_future %u rejected_too_old %u "
               "rejected_implausible %u\n",
               motion.accepted, motion.invalid, motion.rejected_non_finite,
               motion.rejected_out_of_order, motion.rejected_future, motion.rejected_too_old,
               motion.rejected_implausible);
  std::fputs(thruster_lag_summary(loop.thruster_model()).c_str(), out);
  std::fprintf(out, "bad_trajectory_id: %" PRIu64 "\n", c.bad_trajectory_id);
  std::fprintf(out, "bad_controller_id: %" PRIu64 "\n", c.bad_controller_id);
  std::fprintf(out, "events_dropped: %" PRIu64 "\n", loop.events_dropped());
  // The time base: TimeSyncs sent as master, and each sensor's sample age when applied (now -
  // sample time on the firmware's clock): a sensor stamped in another clock shows here.
  const TimeBase& tb = loop.time_base();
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
  const long rss_kib = hal::peak_rss_kib();
  if (rss_kib >= 0) {
    std::fprintf(out, "max_rss_kib: %ld\n", rss_kib);
  }
}

void print_log_summary(std::FILE* out, const hal::FrameLog& log, const hal::CandumpWriter& writer) {
  std::fprintf(out,
               "log_frames: written %" PRIu64 " dropped %" PRIu64 " write_errors %" PRIu64 "\n",
               writer.written(), log.dropped(), writer.write_errors());
}

}  // namespace auv::firmware
