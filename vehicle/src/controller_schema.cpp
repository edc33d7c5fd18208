#include "auv/vehicle/controller_schema.hpp"

#include <array>

namespace auv::vehicle {
namespace {

namespace cfg = auv::config;
using cfg::closed;
using cfg::Need;
using cfg::one;
using cfg::open_lo;
using cfg::or_inf;
using control::ControllerConfig;

using CF = cfg::Field<ControllerConfig>;
// Delta weights the delayed estimate Hhat (eq 46): 1 = full TDE, 0 = none; above 1 would
// over-compensate (docs/control.md, "Delta must lie in [0, 1]").
constexpr std::array<CF, 12> kController{
    CF::array(
        "gamma", "1/s", open_lo(0.0, kMaxGain), [](auto& c) { return four(c.gamma); }, true),
    CF::array(
        "k1", "", open_lo(0.0, kMaxGain), [](auto& c) { return four(c.gsta.k1); }, true),
    CF::array(
        "k2", "", open_lo(0.0, kMaxGain), [](auto& c) { return four(c.gsta.k2); }, true),
    CF::array(
        "mu1", "", closed(0.0, kMaxGain), [](auto& c) { return four(c.gsta.mu1); }, true),
    CF::array(
        "mu2", "", closed(0.0, kMaxGain), [](auto& c) { return four(c.gsta.mu2); }, true),
    CF::array(
        "mbar", "kg (yaw kg m^2)", open_lo(0.0, kMaxMassKg), [](auto& c) { return four(c.mbar); },
        true),
    CF::array(
        "delta", "", closed(0.0, 1.0), [](auto& c) { return four(c.delta); }, true),
    // Before tde_delay_s: an old file names the old key, not "tde_delay_s is missing".
    CF::renamed("tde_delay_ms", "tde_delay_s, in seconds (200 ms = 0.2)"),
    CF::number("tde_delay_s", "", open_lo(0.0, kMaxTdeDelayS),
               [](auto& c) { return one(c.tde_delay_s); }),
    CF::array(
        "mhat", "kg (yaw kg m^2)", closed(0.0, kMaxMassKg), [](auto& c) { return four(c.mhat); },
        true),
    // Zero or inf = no limit (control::ControllerConfig::force_limit).
    CF::array(
        "force_limit", "N (yaw N m)", or_inf(closed(0.0, kMaxForceN)),
        [](auto& c) { return four(c.force_limit); }, true),
    CF::number("windup_tolerance_n", "", closed(0.0, kMaxForceN),
               [](auto& c) { return one(c.windup_tolerance_n); }),
};

// control::to_string(ControllerKind) of every kind, in id order (kAllControllerKinds).
constexpr std::array<std::string_view, 6> kKindNames{"full_model", "nominal_gsta",       "gsta_tde",
                                                     "pid",        "gsta_known_inertia", "tdc"};
constexpr std::array<CF, 1> kKind{CF::name(
    "kind", kKindNames, [](const ControllerConfig& c) { return control::to_string(c.kind); },
    [](ControllerConfig& c, std::string_view s) {
      return control::parse_controller_kind(s, c.kind);
    })};

using PF = cfg::Field<control::PidGains>;
constexpr std::array<PF, 4> kPid{
    PF::array(
        "kp", "N/m (yaw N m/rad)", closed(0.0, kMaxPidGain), [](auto& p) { return four(p.kp); },
        true),
    PF::array(
        "ki", "N/(m s) (yaw N m/(rad s))", closed(0.0, kMaxPidGain),
        [](auto& p) { return four(p.ki); }, true),
    PF::array(
        "kd", "N s/m (yaw N m s/rad)", closed(0.0, kMaxPidGain), [](auto& p) { return four(p.kd); },
        true),
    PF::array(
        "integral_limit", "m s (yaw rad s)", or_inf(open_lo(0.0, 1.0e6)),
        [](auto& p) { return four(p.integral_limit); }, true),
};

using TF = cfg::Field<control::TdcGains>;
constexpr std::array<TF, 2> kTdc{
    TF::array(
        "kp", "1/s^2", open_lo(0.0, kMaxGain), [](auto& t) { return four(t.kp); }, true),
    TF::array(
        "kd", "1/s", open_lo(0.0, kMaxGain), [](auto& t) { return four(t.kd); }, true),
};

using VF = cfg::Field<control::VehicleParams>;
constexpr cfg::Range kMass = open_lo(0.0, kMaxMassKg);
constexpr cfg::Range kDamping = closed(0.0, kMaxDamping);
constexpr std::array<VF, 13> kVehicle{
    VF::number("m_u_kg", "", kMass, [](auto& p) { return one(p.m_u_kg); }),
    VF::number("m_v_kg", "", kMass, [](auto& p) { return one(p.m_v_kg); }),
    VF::number("m_w_kg", "", kMass, [](auto& p) { return one(p.m_w_kg); }),
    VF::number("i_r_kgm2", "", kMass, [](auto& p) { return one(p.i_r_kgm2); }),
    VF::number("k_u", "N/(m/s)", kDamping, [](auto& p) { return one(p.k_u); }),
    VF::number("k_uu", "N/(m/s)^2", kDamping, [](auto& p) { return one(p.k_uu); }),
    VF::number("k_v", "N/(m/s)", kDamping, [](auto& p) { return one(p.k_v); }),
    VF::number("k_vv", "N/(m/s)^2", kDamping, [](auto& p) { return one(p.k_vv); }),
    VF::number("k_w", "N/(m/s)", kDamping, [](auto& p) { return one(p.k_w); }),
    VF::number("k_ww", "N/(m/s)^2", kDamping, [](auto& p) { return one(p.k_ww); }),
    VF::number("k_r", "N m/(rad/s)", kDamping, [](auto& p) { return one(p.k_r); }),
    VF::number("k_rr", "N m/(rad/s)^2", kDamping, [](auto& p) { return one(p.k_rr); }),
    VF::number("buoyancy_w_n", "", closed(-kMaxForceN, kMaxForceN),
               [](auto& p) { return one(p.buoyancy_w_n); }),
};

constexpr std::array<std::string_view, 2> kTrajectoryNames{"spiral", "depth_yaw"};
using RF = cfg::Field<control::TrajectoryConfig>;
constexpr std::array<RF, 1> kTrajectory{RF::name(
    "kind", kTrajectoryNames,
    [](const control::TrajectoryConfig& c) {
      return kTrajectoryNames[c.kind == control::TrajectoryKind::kDepthYaw ? 1 : 0];
    },
    [](control::TrajectoryConfig& c, std::string_view s) {
      if (s != kTrajectoryNames[0] && s != kTrajectoryNames[1]) {
        return false;
      }
      c.kind = s == kTrajectoryNames[0] ? control::TrajectoryKind::kSpiral
                                        : control::TrajectoryKind::kDepthYaw;
      return true;
    },
    Need::kRequired)};

constexpr std::array<std::string_view, 2> kHeadingNames{"constant", "tangent"};
constexpr cfg::Range kAngle = closed(-kTwoPi, kTwoPi);
using SF = cfg::Field<control::SpiralParams>;
constexpr std::array<SF, 5> kSpiral{
    SF::number("radius_m", "", closed(0.0, 1000.0), [](auto& s) { return one(s.radius_m); }),
    SF::number("omega_rad_s", "", closed(-10.0, 10.0), [](auto& s) { return one(s.omega_rad_s); }),
    SF::number("descent_m_s", "", closed(-10.0, 10.0), [](auto& s) { return one(s.descent_m_s); }),
    SF::name(
        "heading_mode", kHeadingNames,
        [](const control::SpiralParams& s) {
          return kHeadingNames[s.heading_mode == control::HeadingMode::kTangent ? 1 : 0];
        },
        [](control::SpiralParams& s, std::string_view v) {
          if (v != kHeadingNames[0] && v != kHeadingNames[1]) {
            return false;
          }
          s.heading_mode = v == kHeadingNames[0] ? control::HeadingMode::kConstant
                                                 : control::HeadingMode::kTangent;
          return true;
        }),
    SF::number("heading_rad", "", kAngle, [](auto& s) { return one(s.heading_rad); }),
};

using DF = cfg::Field<control::DepthYawParams>;
constexpr cfg::Range kDepth = closed(-kMaxDepthM, kMaxDepthM);
constexpr cfg::Range kMissionTime = closed(0.0, kMaxMissionS);
constexpr std::array<DF, 6> kDepthYaw{
    DF::number("depth_start_m", "", kDepth, [](auto& d) { return one(d.depth_start_m); }),
    DF::number("depth_end_m", "", kDepth, [](auto& d) { return one(d.depth_end_m); }),
    DF::number("ramp_start_s", "", kMissionTime, [](auto& d) { return one(d.ramp_start_s); }),
    DF::number("ramp_end_s", "", kMissionTime, [](auto& d) { return one(d.ramp_end_s); }),
    DF::number("yaw_amplitude_rad", "", kAngle, [](auto& d) { return one(d.yaw_amplitude_rad); }),
    DF::number("yaw_frequency_hz", "", closed(0.0, 10.0),
               [](auto& d) { return one(d.yaw_frequency_hz); }),
};

}  // namespace

Fields<ControllerConfig> controller_fields() {
  return kController;
}
Fields<ControllerConfig> controller_kind_field() {
  return kKind;
}
Fields<control::PidGains> pid_fields() {
  return kPid;
}
Fields<control::TdcGains> tdc_fields() {
  return kTdc;
}
Fields<control::VehicleParams> vehicle_params_fields() {
  return kVehicle;
}
Fields<control::TrajectoryConfig> trajectory_fields() {
  return kTrajectory;
}
Fields<control::SpiralParams> spiral_fields() {
  return kSpiral;
}
Fields<control::DepthYawParams> depth_yaw_fields() {
  return kDepthYaw;
}

void read_controller(cfg::Reader& r, const std::string_view path, ControllerConfig& c,
                     const bool with_kind) {
  if (with_kind) {
    r.read(path, c, {controller_kind_field(), controller_fields()}, {"pid", "tdc"});
  } else {
    r.read(path, c, {controller_fields()}, {"pid", "tdc"});
  }
  r.read(cfg::join(path, "pid"), c.pid, {pid_fields()});
  r.read(cfg::join(path, "tdc"), c.tdc, {tdc_fields()});
}

void write_controller(std::string& out, const std::string_view path, const ControllerConfig& c,
                      const bool with_kind) {
  out += "[" + std::string(path) + "]\n";
  if (with_kind) {
    cfg::write(out, controller_kind_field(), c);
  }
  cfg::write(out, controller_fields(), c);
  out += "\n[" + cfg::join(path, "pid") + "]\n";
  cfg::write(out, pid_fields(), c.pid);
  out += "\n[" + cfg::join(path, "tdc") + "]\n";
  cfg::write(out, tdc_fields(), c.tdc);
}

void read_trajectory(cfg::Reader& r, const std::string_view path, control::TrajectoryConfig& c) {
  r.read(path, c, {trajectory_fields()}, {"spiral", "depth_yaw"});
  r.read(cfg::join(path, "spiral"), c.spiral, {spiral_fields()});
  const std::string dy = cfg::join(path, "depth_yaw");
  r.read(dy, c.depth_yaw, {depth_yaw_fields()});
  if (r.ok() && c.depth_yaw.ramp_end_s <= c.depth_yaw.ramp_start_s) {
    r.fail(cfg::join(dy, "ramp_end_s"), "must be > ramp_start_s (" +
                                            cfg::format_number(c.depth_yaw.ramp_start_s) +
                                            "), got " + cfg::format_number(c.depth_yaw.ramp_end_s));
  }
}

void write_trajectory(std::string& out, const std::string_view path,
                      const control::TrajectoryConfig& c) {
  out += "[" + std::string(path) + "]\n";
  cfg::write(out, trajectory_fields(), c);
  out += "\n[" + cfg::join(path, "spiral") + "]\n";
  cfg::write(out, spiral_fields(), c.spiral);
  out += "\n[" + cfg::join(path, "depth_yaw") + "]\n";
  cfg::write(out, depth_yaw_fields(), c.depth_yaw);
}

}  // namespace auv::vehicle
