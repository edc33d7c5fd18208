// Diagnostics of the in-process random flood (docs/testing.md, "The in-process random flood"):
// runs the flood against its shadow and prints, for every step where any counter or the state of
// the flooded firmware first departs from the shadow's, what differed (which sample was taken or
// lost, by which stage) and the CRC-valid flood frames of that step; then every armed step more
// than 25 N off the shadow's with the events before it.
//
//   auv_flood_trace SEED [all|hard|ID,ID,...] [FRAMES] [DURATION_S] [mac|plain]
#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/sitl/one_process_run.hpp"
#include "run_setup.hpp"

namespace {

using auv::firmware::CanAdapter;
using Snapshot = std::map<std::string, double>;

void put_sensor(Snapshot& s, const std::string& n, const auv::firmware::SensorCounters& c) {
  s[n + ".accepted"] = static_cast<double>(c.accepted);
  s[n + ".non_finite"] = static_cast<double>(c.rejected_non_finite);
  s[n + ".out_of_order"] = static_cast<double>(c.rejected_out_of_order);
  s[n + ".invalid"] = static_cast<double>(c.invalid);
  s[n + ".future"] = static_cast<double>(c.rejected_future);
  s[n + ".too_old"] = static_cast<double>(c.rejected_too_old);
  s[n + ".implausible"] = static_cast<double>(c.rejected_implausible);
  s[n + ".unconfirmed"] = static_cast<double>(c.unconfirmed);
  s[n + ".withdrawn"] = static_cast<double>(c.withdrawn);
  s[n + ".contested"] = static_cast<double>(c.contested);
}

Snapshot snap(const CanAdapter& l) {
  Snapshot s;
  const auto& fe = l.front_end();
  for (std::size_t i = 0; i < auv::firmware::kSensorCount; ++i) {
    put_sensor(s, std::string(auv::firmware::to_string(static_cast<auv::firmware::SensorId>(i))),
               fe.counters(static_cast<auv::firmware::SensorId>(i)));
  }
  put_sensor(s, "motion", fe.motion_counters());
  const auto& n = fe.nav_filter().counters();
  for (std::size_t a = 0; a < auv::firmware::kNavAidCount; ++a) {
    const std::string p =
        "nav." + std::string(auv::firmware::to_string(static_cast<auv::firmware::NavAid>(a)));
    s[p + ".fused"] = static_cast<double>(n.fused[a]);
    s[p + ".gate"] = static_cast<double>(n.rejected_gate[a]);
    s[p + ".late"] = static_cast<double>(n.rejected_late[a]);
    s[p + ".future"] = static_cast<double>(n.rejected_future[a]);
    s[p + ".order"] = static_cast<double>(n.rejected_order[a]);
    s[p + ".invalid"] = static_cast<double>(n.rejected_invalid[a]);
    s[p + ".step_alarm"] = static_cast<double>(n.step_alarms[a]);
    s[p + ".drift_alarm"] = static_cast<double>(n.drift_alarms[a]);
    s[p + ".inconsistent"] = static_cast<double>(n.rejected_inconsistent[a]);
  }
  s["nav.soft_gated"] = static_cast<double>(n.soft_gated);
  s["nav.heading_skipped"] = static_cast<double>(n.heading_skipped);
  s["nav.imu_samples"] = static_cast<double>(n.imu_samples);
  s["nav.imu_rejected"] = static_cast<double>(n.imu_rejected);
  s["nav.numeric_resets"] = static_cast<double>(n.numeric_resets);
  const auto& t = l.thruster_model().counters();
  s["tm.used"] = static_cast<double>(t.telemetry_used);
  s["tm.rejected"] = static_cast<double>(t.telemetry_rejected);
  s["tm.implausible"] = static_cast<double>(t.telemetry_implausible);
  s["tm.inconsistent"] = static_cast<double>(t.telemetry_inconsistent);
  s["tm.late"] = static_cast<double>(t.telemetry_late);
  s["tm.failed"] = static_cast<double>(t.telemetry_failed);
  s["tm.ignored"] = static_cast<double>(t.telemetry_ignored);
  s["tm.scored"] = static_cast<double>(t.telemetry_scored);
  const auto lc = l.counters();
  s["loop.queue_overflows"] = static_cast<double>(lc.queue_overflows);
  s["loop.sync_rejected"] = static_cast<double>(lc.sync_rejected);
  s["loop.sync_irregular"] = static_cast<double>(lc.sync_irregular);
  s["loop.held"] = static_cast<double>(l.core().counters().held_steps);
  s["mode"] = static_cast<double>(l.last().mode);
  return s;
}

struct Event {
  std::size_t step = 0;
  std::string what;
};

}  // namespace

int main(int argc, char** argv) {
  const std::uint64_t seed = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 18;
  const std::string which = argc > 2 ? argv[2] : "all";
  const std::uint64_t frames = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 1'000'000;
  const double duration_s = argc > 4 ? std::strtod(argv[4], nullptr) : 300.0;
  const bool mac = argc > 5 ? std::string(argv[5]) != "plain" : true;
  const bool verbose = std::getenv("TRACE_VERBOSE") != nullptr;
  std::vector<std::uint32_t> ids;
  if (which == "all") {
    ids = {0x010, 0x012, 0x020, 0x200, 0x201, 0x210, 0x220, 0x230, 0x300,
           0x301, 0x302, 0x303, 0x304, 0x305, 0x306, 0x307, 0x701, 0x702};
  } else if (which == "hard") {
    ids = {0x010, 0x012, 0x702};
  } else {
    std::size_t pos = 0;
    while (pos < which.size()) {
      std::size_t e = which.find(',', pos);
      if (e == std::string::npos)
        e = which.size();
      ids.push_back(static_cast<std::uint32_t>(std::stoul(which.substr(pos, e - pos), nullptr, 0)));
      pos = e + 1;
    }
  }
  auv::test::RunSetup s = auv::test::load_run_setup(
      "spiral_disturbed_ts50.toml", {"sim.duration_s=" + std::to_string(duration_s)});
  if (mac) {
    auv::proto::auth::Key key{};
    for (std::size_t i = 0; i < key.size(); ++i)
      key[i] = static_cast<std::uint8_t>(0x11U * i);
    s.fw.authority.authenticated = true;
    s.fw.authority.key = key;
    s.node.authenticated = true;
    s.node.mac_key = key;
  }
  s.fw.authority.nonce_seed = 7;

  auv::sitl::RandomFlood flood;
  flood.frames = frames;
  flood.seed = seed;
  flood.start_s = s.node.start_trajectory_at_s + 0.5;
  flood.ids = ids;
  std::map<std::size_t, std::vector<auv::proto::CanFrame>> valid_frames;  // CRC-valid, per step
  flood.on_frame = [&](std::size_t k, const auv::proto::CanFrame& f) {
    const auto d = auv::proto::decode_values(f);
    if (d.reason == auv::proto::RejectReason::kNone ||
        d.reason == auv::proto::RejectReason::kOutOfRange) {
      valid_frames[k].push_back(f);
    }
  };
  const char* watch = std::getenv("TRACE_ID");
  const std::uint32_t watch_id =
      watch != nullptr ? static_cast<std::uint32_t>(std::strtoul(watch, nullptr, 0)) : 0;
  auto print_watch = [&](const char* who, std::size_t k, const auv::proto::CanFrame& f) {
    if (watch_id == 0 || f.id != watch_id)
      return;
    const auto d = auv::proto::decode_values(f);
    if (d.reason == auv::proto::RejectReason::kBadCrc)
      return;
    std::printf("  [%s step %zu] 0x%03x ctr %u reason %d\n", who, k, f.id, d.counter,
                static_cast<int>(d.reason));
  };
  flood.on_sim_frame = [&](std::size_t k, const auv::proto::CanFrame& f) {
    print_watch("sim", k, f);
  };
  const auto flood_frame = flood.on_frame;
  flood.on_frame = [&, flood_frame](std::size_t k, const auv::proto::CanFrame& f) {
    print_watch("flood", k, f);
    flood_frame(k, f);
  };
  Snapshot prev_diff;
  std::vector<Event> events;
  double max_state_prev = 0.0;
  bool departed = false;
  std::size_t depart_step = 0;
  flood.observe = [&](std::size_t k, const CanAdapter& a, const CanAdapter& b) {
    if (departed)
      return;
    if (a.last().mode != b.last().mode || a.last().tracking != b.last().tracking) {
      departed = true;
      depart_step = k;
    }
    const Snapshot sa = snap(a);
    const Snapshot sb = snap(b);
    Snapshot diff;
    for (const auto& [key, v] : sa)
      diff[key] = v - sb.at(key);
    std::string what;
    for (const auto& [key, v] : diff) {
      const double before = prev_diff.count(key) ? prev_diff[key] : 0.0;
      if (v != before) {
        char buf[128];
        std::snprintf(buf, sizeof buf, " %s%+g", key.c_str(), v - before);
        what += buf;
      }
    }
    prev_diff = diff;
    const auto& ea = a.last().estimate;
    const auto& eb = b.last().estimate;
    const double pose_d = (ea.pose - eb.pose).cwiseAbs().maxCoeff();
    const double vel_d = (ea.body_vel - eb.body_vel).cwiseAbs().maxCoeff();
    const auto& tma = a.thruster_model().thrust_n();
    const auto& tmb = b.thruster_model().thrust_n();
    double tm_d = 0.0;
    for (Eigen::Index i = 0; i < tma.size() && i < tmb.size(); ++i)
      tm_d = std::max(tm_d, std::abs(tma[i] - tmb[i]));
    const double state = std::max({pose_d, vel_d, tm_d});
    if (!what.empty() || (state > 0.0 && max_state_prev == 0.0)) {
      char buf[256];
      std::snprintf(buf, sizeof buf, " | pose %.3g vel %.3g thrust_model %.3g N", pose_d, vel_d,
                    tm_d);
      what += buf;
      events.push_back({k, what});
      std::printf("step %zu:%s\n", k, what.c_str());
      if (verbose || state > 0.0) {
        for (const auto& f : valid_frames[k]) {
          const auto d = auv::proto::decode_values(f);
          std::printf("    crc-valid 0x%03x %s ctr %u:", f.id, d.spec->name.data(), d.counter);
          for (std::size_t i = 0; i < d.spec->signals.size(); ++i)
            std::printf(" %s=%g", d.spec->signals[i].name.data(), d.values[i]);
          std::printf("%s\n", d.reason == auv::proto::RejectReason::kOutOfRange ? " (range)" : "");
        }
      }
    }
    if (verbose && what.empty()) {
      for (const auto& f : valid_frames[k]) {
        const auto d = auv::proto::decode_values(f);
        std::printf("  (step %zu) crc-valid 0x%03x %s ctr %u\n", k, f.id, d.spec->name.data(),
                    d.counter);
      }
    }
    max_state_prev = state;
  };
  auv::sitl::FirmwareOutcome outcome;
  const auto r = auv::sitl::run_one_process(s.scenario, s.node, s.fw, {}, &outcome, &flood);
  if (!r.ok) {
    std::fprintf(stderr, "run failed: %s\n", r.error.c_str());
    return 1;
  }
  std::size_t beyond = 0;
  double max_d = 0.0;
  const std::size_t last = departed ? depart_step : flood.steps.size();
  for (std::size_t k = 0; k < last; ++k) {
    const auto& st = flood.steps[k];
    max_d = std::max(max_d, st.setpoint_diff_n);
    if (st.setpoint_diff_n > 25.0) {
      ++beyond;
      std::printf("BEYOND step %zu: %.1f N\n", k, st.setpoint_diff_n);
    }
  }
  std::printf("seed %" PRIu64
              ": %zu steps compared (departure %s at %zu), %zu beyond 25 N, max %.1f N, "
              "disarms %" PRIu64 " holds %" PRIu64 " failsafe '%s'\n",
              seed, last, departed ? "yes" : "no", depart_step, beyond, max_d,
              outcome.disarms_honoured, outcome.holds_honoured,
              auv::sitl::failsafe_cause_text(outcome.failsafe_causes).c_str());
  std::printf("%s", r.firmware_lines.c_str());
  return 0;
}
