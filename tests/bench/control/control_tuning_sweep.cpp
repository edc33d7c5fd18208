// control_tuning_sweep mu|pid|tde: the closed-loop sweeps behind the default gains chosen in
// docs/control.md. Each run: the paper's spiral (eq 74) with its disturbances from 15 s
// (section 5), 40 s, vehicle starting at rest at the origin, RK4 plant (tests/support) with the
// disturbance integrated at Ts/10. Printed per run: RMS position error (x, y, z) and RMS yaw
// error over the last 20 s, RMS step-to-step force change (chattering) and max |F|.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string_view>

#include "auv/control/model.hpp"
#include "auv/control/reference.hpp"
#include "auv/control/tracking_controller.hpp"
#include "plant4dof.hpp"

namespace {

using auv::control::ControllerConfig;
using auv::control::ControllerKind;
using auv::control::Vec4;

struct RunMetrics {
  double rms_pos_m = 0.0;
  double rms_yaw_rad = 0.0;
  double rms_force_step_n = 0.0;
  double max_force_n = 0.0;
  bool valid = true;
};

Vec4 paper_disturbance(double t_s) {
  if (t_s < 15.0) {
    return Vec4::Zero();
  }
  const double w = 2.0 * std::numbers::pi * 10.0;
  return (Vec4() << -3.0, 2.0 * std::cos(w * t_s), -5.0, 3.0 * std::sin(w * t_s)).finished();
}

RunMetrics run(const ControllerConfig& cfg, const auv::control::TrajectoryConfig& traj) {
  RunMetrics m;
  auv::control::TrackingController c(cfg);
  if (c.config_error() != auv::control::ConfigError::kOk) {
    m.valid = false;
    return m;
  }
  auv::test::Plant4Dof plant(cfg.model);
  constexpr double kDuration_s = 40.0;
  constexpr double kTail_s = 20.0;
  constexpr int kSub = 10;
  const int steps = static_cast<int>(std::lround(kDuration_s / cfg.dt_s));
  double sum_pos = 0.0;
  double sum_yaw = 0.0;
  double sum_df = 0.0;
  int n = 0;
  Vec4 previous = Vec4::Zero();
  for (int k = 0; k < steps; ++k) {
    const double t = k * cfg.dt_s;
    const auv::control::ControlOutput out =
        c.update(auv::control::sample_trajectory(traj, t), plant.state());
    m.valid = m.valid && out.valid;
    if (t >= kDuration_s - kTail_s) {
      sum_pos += out.error.head<3>().squaredNorm();
      sum_yaw += out.error(auv::control::kDofYaw) * out.error(auv::control::kDofYaw);
      sum_df += (out.force - previous).squaredNorm();
      m.max_force_n = std::max(m.max_force_n, out.force.cwiseAbs().maxCoeff());
      ++n;
    }
    previous = out.force;
    for (int j = 0; j < kSub; ++j) {
      plant.step(out.force, paper_disturbance(t + j * cfg.dt_s / kSub), cfg.dt_s / kSub, 1);
    }
    if (!plant.state().pose.allFinite()) {
      m.valid = false;
      return m;
    }
  }
  m.rms_pos_m = std::sqrt(sum_pos / n);
  m.rms_yaw_rad = std::sqrt(sum_yaw / n);
  m.rms_force_step_n = std::sqrt(sum_df / n);
  return m;
}

void print(const char* label, const RunMetrics& m) {
  std::printf("%-48s pos_rms_m=%.4f yaw_rms_rad=%.4f dF_rms_n=%7.1f max_F_n=%6.0f%s\n", label,
              m.rms_pos_m, m.rms_yaw_rad, m.rms_force_step_n, m.max_force_n,
              m.valid ? "" : " INVALID");
}

ControllerConfig base(ControllerKind kind, double ts) {
  ControllerConfig cfg;
  cfg.kind = kind;
  cfg.dt_s = ts;
  cfg.tde_delay_s = 4.0 * ts;
  return cfg;
}

void sweep_mu() {
  const auv::control::TrajectoryConfig traj;
  for (const ControllerKind kind : {ControllerKind::kNominalGsta, ControllerKind::kGstaTde}) {
    for (const double ts : {0.05, 0.1}) {
      for (const double mu1 : {0.5, 1.0, 1.5, 2.0}) {
        for (const double mu2 : {0.5, 1.0, 2.0, 3.0}) {
          ControllerConfig cfg = base(kind, ts);
          cfg.gsta.mu1 = Vec4::Constant(mu1);
          cfg.gsta.mu2 = Vec4::Constant(mu2);
          char label[96];
          std::snprintf(label, sizeof label, "%s Ts=%.2f h=%.1f mu1=%.1f mu2=%.1f",
                        auv::control::to_string(kind).data(), ts, cfg.tde_delay_s, mu1, mu2);
          print(label, run(cfg, traj));
        }
      }
    }
  }
}

void sweep_pid() {
  const auv::control::TrajectoryConfig traj;
  for (const double ts : {0.05, 0.1}) {
    for (const double w : {1.0, 1.5, 2.0, 3.0, 4.0}) {
      ControllerConfig cfg = base(ControllerKind::kPid, ts);
      const Vec4 m = auv::control::mass_diagonal(cfg.model);
      cfg.pid.kp = 3.0 * w * w * m;
      cfg.pid.ki = w * w * w * m;
      cfg.pid.kd = 3.0 * w * m;
      char label[96];
      std::snprintf(label, sizeof label, "pid Ts=%.2f triple pole %.1f rad/s", ts, w);
      print(label, run(cfg, traj));
    }
    ControllerConfig ff = base(ControllerKind::kPid, ts);
    ff.pid.feedforward_mass_kg = auv::control::mass_diagonal(ff.model);
    char label[96];
    std::snprintf(label, sizeof label, "pid Ts=%.2f defaults + feedforward m_ff = M", ts);
    print(label, run(ff, traj));
  }
}

void sweep_tde() {
  const auv::control::TrajectoryConfig traj;
  for (const double ts : {0.05, 0.1}) {
    for (const int d : {1, 2, 4, 8}) {
      for (const double delta : {0.1, 0.5, 1.0}) {
        for (const bool true_mass : {false, true}) {
          ControllerConfig cfg = base(ControllerKind::kGstaTde, ts);
          cfg.tde_delay_s = d * ts;
          cfg.delta = Vec4::Constant(delta);
          if (true_mass) {
            cfg.mbar = auv::control::mass_diagonal(cfg.model);
          }
          char label[96];
          std::snprintf(label, sizeof label, "gsta_tde Ts=%.2f h=%.2f delta=%.1f mbar=%s", ts,
                        cfg.tde_delay_s, delta, true_mass ? "M" : "table2");
          print(label, run(cfg, traj));
        }
      }
    }
  }
  for (const double ts : {0.05, 0.1}) {
    ControllerConfig cfg = base(ControllerKind::kNominalGsta, ts);
    cfg.mhat = cfg.mbar;
    char label[96];
    std::snprintf(label, sizeof label, "nominal_gsta Ts=%.2f mhat=table2 mbar", ts);
    print(label, run(cfg, traj));
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string_view what = argc == 2 ? argv[1] : "";
  if (what == "mu") {
    sweep_mu();
  } else if (what == "pid") {
    sweep_pid();
  } else if (what == "tde") {
    sweep_tde();
  } else {
    std::fprintf(stderr, "usage: %s mu|pid|tde\n", argv[0]);
    return 2;
  }
  return 0;
}
