// control_tuning_sweep mu|pid|tde|mu_tde|mu_axis: the closed-loop sweeps behind the default gains
// chosen in docs/control.md. mu, pid, tde: the paper's spiral (eq 74) with its disturbances from
// 15 s (section 5), 40 s, vehicle starting at rest at the origin, RK4 plant (tests/support) with
// the disturbance integrated at Ts/10; printed per run: RMS position error (x, y, z) and RMS yaw
// error over the last 20 s, RMS step-to-step force change (chattering) and max |F|.
// mu_tde, mu_axis: the three GSTA laws on the sim_host scenarios' set-ups (undisturbed spiral at
// Ts 50 ms / h 200 ms, RMS from 5 s; disturbed spiral at Ts 100 ms / h 400 ms, RMS from the
// disturbance onset at 15 s; depth/yaw profile at Ts 100 ms / h 400 ms, disturbed, 60 s, RMS from
// 5 s), printing also the force total variation per second summed over x, y, z (the chattering
// figure the simulator reports). mu_tde sweeps (mu1, mu2) on all axes at once; mu_axis varies one
// axis around the shipped defaults.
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
  double force_tv_n_s = 0.0;  ///< sum over x, y, z of |F(k) - F(k-1)|, per second of window
  bool valid = true;
};

/// Run length, metric window and disturbance of one closed-loop run.
struct RunSpec {
  double duration_s = 40.0;
  double window_start_s = 20.0;
  bool disturbed = true;
};

Vec4 paper_disturbance(double t_s) {
  if (t_s < 15.0) {
    return Vec4::Zero();
  }
  const double w = 2.0 * std::numbers::pi * 10.0;
  return (Vec4() << -3.0, 2.0 * std::cos(w * t_s), -5.0, 3.0 * std::sin(w * t_s)).finished();
}

RunMetrics run(const ControllerConfig& cfg, const auv::control::TrajectoryConfig& traj,
               const RunSpec& spec = {}) {
  RunMetrics m;
  auv::control::TrackingController c(cfg);
  if (c.config_error() != auv::control::ConfigError::kOk) {
    m.valid = false;
    return m;
  }
  auv::test::Plant4Dof plant(cfg.model);
  constexpr int kSub = 10;
  const int steps = static_cast<int>(std::lround(spec.duration_s / cfg.dt_s));
  double sum_pos = 0.0;
  double sum_yaw = 0.0;
  double sum_df = 0.0;
  double sum_tv = 0.0;
  int n = 0;
  Vec4 previous = Vec4::Zero();
  for (int k = 0; k < steps; ++k) {
    const double t = k * cfg.dt_s;
    const auv::control::ControlOutput out =
        c.update(auv::control::sample_trajectory(traj, t), plant.state());
    m.valid = m.valid && out.valid;
    if (t >= spec.window_start_s - 1e-9) {
      sum_pos += out.error.head<3>().squaredNorm();
      sum_yaw += out.error(auv::control::kDofYaw) * out.error(auv::control::kDofYaw);
      sum_df += (out.force - previous).squaredNorm();
      sum_tv += (out.force - previous).head<3>().cwiseAbs().sum();
      m.max_force_n = std::max(m.max_force_n, out.force.cwiseAbs().maxCoeff());
      ++n;
    }
    previous = out.force;
    for (int j = 0; j < kSub; ++j) {
      const Vec4 rho = spec.disturbed ? paper_disturbance(t + j * cfg.dt_s / kSub) : Vec4::Zero();
      plant.step(out.force, rho, cfg.dt_s / kSub, 1);
    }
    if (!plant.state().pose.allFinite()) {
      m.valid = false;
      return m;
    }
  }
  m.rms_pos_m = std::sqrt(sum_pos / n);
  m.rms_yaw_rad = std::sqrt(sum_yaw / n);
  m.rms_force_step_n = std::sqrt(sum_df / n);
  m.force_tv_n_s = sum_tv / (spec.duration_s - spec.window_start_s);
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
  // "nominal" in docs/control.md section 9 is the law given the model's M (docs/control.md, "13.
  // Named variants"; the "GSTA, known inertia").
  for (const ControllerKind kind : {ControllerKind::kGstaKnownInertia, ControllerKind::kGstaTde}) {
    for (const double ts : {0.05, 0.1}) {
      for (const double mu1 : {0.5, 1.0, 1.5, 2.0}) {
        for (const double mu2 : {0.5, 1.0, 2.0, 3.0}) {
          ControllerConfig cfg = base(kind, ts);
          cfg.gsta.mu1 = Vec4::Constant(mu1);
          cfg.gsta.mu2 = Vec4::Constant(mu2);
          char label[96];
          const std::string_view name = auv::control::to_string(kind);
          std::snprintf(label, sizeof label, "%.*s Ts=%.2f h=%.1f mu1=%.1f mu2=%.1f",
                        static_cast<int>(name.size()), name.data(), ts, cfg.tde_delay_s, mu1, mu2);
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
    cfg.mhat = auv::control::mass_diagonal(
        cfg.model);  // the default is Mbar (docs/control.md, section 13)
    char label[96];
    std::snprintf(label, sizeof label, "nominal_gsta Ts=%.2f mhat=M", ts);
    print(label, run(cfg, traj));
    cfg.mhat = cfg.mbar;
    std::snprintf(label, sizeof label, "nominal_gsta Ts=%.2f mhat=table2 mbar", ts);
    print(label, run(cfg, traj));
  }
}

/// One sim_host scenario set-up (sim_host/scenarios/*.toml): period, TDE delay, trajectory.
struct ScenarioSpec {
  const char* name;
  double ts_s;
  double h_s;
  auv::control::TrajectoryKind trajectory;
  RunSpec run;
};

constexpr ScenarioSpec kScenarios[] = {
    {"spiral_undisturbed_ts50",
     0.05,
     0.2,
     auv::control::TrajectoryKind::kSpiral,
     {40.0, 5.0, false}},
    {"spiral_disturbed_ts100_h400",
     0.1,
     0.4,
     auv::control::TrajectoryKind::kSpiral,
     {40.0, 15.0, true}},
    {"depth_yaw_ts100_h400", 0.1, 0.4, auv::control::TrajectoryKind::kDepthYaw, {60.0, 5.0, true}},
};

/// Prints one line per scenario: the three GSTA laws with the given per-axis mu1, mu2.
void print_gsta_laws(const char* tag, const Vec4& mu1, const Vec4& mu2) {
  for (const ScenarioSpec& sc : kScenarios) {
    auv::control::TrajectoryConfig traj;
    traj.kind = sc.trajectory;
    std::printf("%-28s %-27s %s", tag, sc.name, "");
    for (const ControllerKind kind :
         {ControllerKind::kFullModelGsta, ControllerKind::kGstaKnownInertia,
          ControllerKind::kGstaTde}) {
      ControllerConfig cfg = base(kind, sc.ts_s);
      cfg.tde_delay_s = sc.h_s;
      cfg.gsta.mu1 = mu1;
      cfg.gsta.mu2 = mu2;
      const RunMetrics m = run(cfg, traj, sc.run);
      const std::string_view name = auv::control::to_string(kind);
      std::printf(" | %.*s pos=%.4f yaw=%.4f tv=%6.0f%s", static_cast<int>(name.size()),
                  name.data(), m.rms_pos_m, m.rms_yaw_rad, m.force_tv_n_s,
                  m.valid ? "" : " INVALID");
    }
    std::printf("\n");
  }
}

void sweep_mu_tde() {
  for (const double mu1 : {1.0, 1.5, 2.0, 2.5, 3.0}) {
    for (const double mu2 : {2.0, 2.5, 3.0, 3.5}) {
      char tag[48];
      std::snprintf(tag, sizeof tag, "mu1=%.1f mu2=%.1f", mu1, mu2);
      print_gsta_laws(tag, Vec4::Constant(mu1), Vec4::Constant(mu2));
    }
  }
}

void sweep_mu_axis() {
  const auv::control::GstaGains defaults;
  constexpr const char* kAxis[] = {"x", "y", "z", "yaw"};
  print_gsta_laws("defaults", defaults.mu1, defaults.mu2);
  for (Eigen::Index i = 0; i < 4; ++i) {
    for (const double mu1 : {0.5, 1.0, 1.5, 2.0, 3.0}) {
      for (const double mu2 : {1.0, 1.5, 2.0, 2.5, 3.0, 3.5}) {
        Vec4 mu1_v = defaults.mu1;
        Vec4 mu2_v = defaults.mu2;
        mu1_v(i) = mu1;
        mu2_v(i) = mu2;
        char tag[48];
        std::snprintf(tag, sizeof tag, "%s: mu1=%.1f mu2=%.1f", kAxis[i], mu1, mu2);
        print_gsta_laws(tag, mu1_v, mu2_v);
      }
    }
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
  } else if (what == "mu_tde") {
    sweep_mu_tde();
  } else if (what == "mu_axis") {
    sweep_mu_axis();
  } else {
    std::fprintf(stderr, "usage: %s mu|pid|tde|mu_tde|mu_axis\n", argv[0]);
    return 2;
  }
  return 0;
}
