#include "auv/sim/feasibility.hpp"

#include <cmath>
#include <cstdio>

#include "auv/control/kinematics.hpp"
#include "auv/control/model.hpp"
#include "auv/control/reference.hpp"
#include "auv/protocol/text_codec.hpp"
#include "auv/sim/disturbance.hpp"
#include "auv/sim/output.hpp"

namespace auv::sim {

namespace {

using control::Vec4;
using proto::json_string;

/// v with `digits` decimals ("%.*f").
std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string pct(double share) {
  return fixed(100.0 * share, 1) + " %";
}

}  // namespace

ExactTracking exact_tracking(const ScenarioConfig& scenario, const double tau_s, const double t_s) {
  const control::ReferenceSample ref = control::sample_trajectory(scenario.trajectory, tau_s);
  const double psi = ref.pos(control::kDofYaw);
  const double r = ref.vel(control::kDofYaw);
  const control::RotationSet rot = control::rotation_set(psi, r);
  ExactTracking out;
  out.body_vel = rot.j_inv * ref.vel;
  // J^-1 = J^T, so d/dt J^-1 = (dJ/dt)^T.
  out.body_acc = rot.j_dot.transpose() * ref.vel + rot.j_inv * ref.acc;
  const Vec4 m = control::mass_diagonal(scenario.plant);
  out.force = m.cwiseProduct(out.body_acc) -
              control::hydrodynamics_g(scenario.plant, out.body_vel) -
              disturbance_force(scenario.disturbance, t_s);
  return out;
}

FeasibilityReport analyse_feasibility(const ScenarioConfig& scenario, const ThrusterSet& thrusters,
                                      const double trajectory_start_s) {
  FeasibilityReport rep;
  rep.source = thrusters.source;
  rep.start_s = trajectory_start_s;
  rep.end_s = scenario.sim.duration_s;
  rep.step_s = scenario.sim.inner_step_max_s;
  const auto n_thr = static_cast<std::size_t>(thrusters.max_thrust_n.size());
  for (std::size_t i = 0; i < n_thr; ++i) {
    ThrusterShare s;
    s.name = i < thrusters.names.size() ? thrusters.names[i] : "thruster" + std::to_string(i);
    s.max_thrust_n = thrusters.max_thrust_n(static_cast<Eigen::Index>(i));
    rep.thrusters.push_back(s);
  }
  if (!(trajectory_start_s >= 0.0) || !(trajectory_start_s < rep.end_s) || n_thr == 0 ||
      !(rep.step_s > 0.0)) {
    return rep;
  }
  const auto count =
      static_cast<std::size_t>(std::floor((rep.end_s - rep.start_s) / rep.step_s + 1e-9)) + 1;
  std::vector<double> sum_sq(n_thr, 0.0);
  // Sized once: the loop below runs once per reference sample (1 ms over the whole run).
  Eigen::VectorXd thrust(static_cast<Eigen::Index>(n_thr));
  std::size_t over = 0;
  bool finite = true;
  for (std::size_t k = 0; k < count; ++k) {
    const double tau = static_cast<double>(k) * rep.step_s;
    const double t = rep.start_s + tau;
    const ExactTracking ex = exact_tracking(scenario, tau, t);
    if (disturbance_active(scenario.disturbance, t)) {
      rep.disturbance_included = true;
    }
    thrust.noalias() = thrusters.pseudo_inverse * ex.force;
    if (!ex.force.allFinite() || !thrust.allFinite()) {
      finite = false;
      break;
    }
    rep.peak_force_abs = rep.peak_force_abs.cwiseMax(ex.force.cwiseAbs());
    bool any_over = false;
    for (std::size_t i = 0; i < n_thr; ++i) {
      const double share =
          std::abs(thrust(static_cast<Eigen::Index>(i))) / rep.thrusters[i].max_thrust_n;
      sum_sq[i] += share * share;
      if (share > rep.thrusters[i].peak_share) {
        rep.thrusters[i].peak_share = share;
        rep.thrusters[i].peak_time_s = t;
      }
      any_over = any_over || share > 1.0;
    }
    over += any_over ? 1U : 0U;
  }
  if (!finite) {
    return rep;
  }
  rep.samples = count;
  rep.valid = true;
  rep.over_capacity_fraction = static_cast<double>(over) / static_cast<double>(count);
  for (std::size_t i = 0; i < n_thr; ++i) {
    ThrusterShare& s = rep.thrusters[i];
    s.rms_share = std::sqrt(sum_sq[i] / static_cast<double>(count));
    if (s.peak_share > rep.peak_share) {
      rep.peak_share = s.peak_share;
      rep.peak_thruster = i;
      rep.peak_time_s = s.peak_time_s;
    }
    if (s.rms_share > rep.rms_share_max) {
      rep.rms_share_max = s.rms_share;
      rep.rms_thruster = i;
    }
  }
  return rep;
}

std::string feasibility_summary_lines(const FeasibilityReport& r) {
  if (!r.valid) {
    return "reference_feasibility: n/a (no trajectory in this run)\n";
  }
  std::string s;
  s += "reference_thrusters: " + r.source + "\n";
  s += "reference_peak_thrust_share: " + fixed(r.peak_share, 4) + "\n";
  s += "reference_peak_thruster: " + r.thrusters[r.peak_thruster].name + "\n";
  s += "reference_peak_time_s: " + fixed(r.peak_time_s, 3) + "\n";
  s += "reference_rms_thrust_share: " + fixed(r.rms_share_max, 4) + "\n";
  s += "reference_rms_thruster: " + r.thrusters[r.rms_thruster].name + "\n";
  s += "reference_over_capacity_fraction: " + fixed(r.over_capacity_fraction, 4) + "\n";
  s += std::string("reference_feasible: ") + (r.exceeds_capacity() ? "no" : "yes") + "\n";
  return s;
}

std::string feasibility_human_line(const FeasibilityReport& r) {
  if (!r.valid) {
    return "reference feasibility: n/a (no trajectory in this run)";
  }
  return "reference feasibility (exact tracking through the allocation of " + r.source +
         "): peak " + pct(r.peak_share) + " of " + r.thrusters[r.peak_thruster].name +
         "'s capacity at t = " + fixed(r.peak_time_s, 3) + " s, RMS up to " + pct(r.rms_share_max) +
         " (" + r.thrusters[r.rms_thruster].name + ")" +
         (r.disturbance_included ? ", disturbance included" : "") +
         (r.exceeds_capacity() ? ": NOT feasible" : ": feasible");
}

std::string feasibility_warning(const FeasibilityReport& r) {
  if (!r.exceeds_capacity()) {
    return {};
  }
  return "WARNING: exact tracking of this reference needs " + pct(r.peak_share) + " of " +
         r.thrusters[r.peak_thruster].name + "'s capacity (" +
         fixed(r.thrusters[r.peak_thruster].max_thrust_n, 0) +
         " N) at t = " + fixed(r.peak_time_s, 3) + " s and more than 100 % on " +
         fixed(100.0 * r.over_capacity_fraction, 1) +
         " % of the run: with these thrusters the allocation saturates and no controller can "
         "track it (docs/simulator.md, \"Feasibility\")";
}

std::string feasibility_json(const FeasibilityReport& r, const int indent) {
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  std::string s = "{\n";
  s += pad + "  \"valid\": " + (r.valid ? "true" : "false") + ",\n";
  s += pad + "  \"thrusters_source\": " + json_string(r.source) + ",\n";
  s += pad + "  \"window_start_s\": " + json_num(r.start_s) + ",\n";
  s += pad + "  \"window_end_s\": " + json_num(r.end_s) + ",\n";
  s += pad + "  \"grid_step_s\": " + json_num(r.step_s) + ",\n";
  s += pad + "  \"disturbance_included\": " + (r.disturbance_included ? "true" : "false") + ",\n";
  const bool v = r.valid;
  const double nan = std::nan("");
  s += pad + "  \"peak_share\": " + json_num(v ? r.peak_share : nan) + ",\n";
  s += pad + "  \"peak_thruster\": " +
       (v ? json_string(r.thrusters[r.peak_thruster].name) : std::string("null")) + ",\n";
  s += pad + "  \"peak_time_s\": " + json_num(v ? r.peak_time_s : nan) + ",\n";
  s += pad + "  \"rms_share_max\": " + json_num(v ? r.rms_share_max : nan) + ",\n";
  s +=
      pad + "  \"over_capacity_fraction\": " + json_num(v ? r.over_capacity_fraction : nan) + ",\n";
  s += pad + "  \"exceeds_capacity\": " + (r.exceeds_capacity() ? "true" : "false") + ",\n";
  s += pad + "  \"peak_force_abs\": [";
  for (Eigen::Index i = 0; i < 4; ++i) {
    s += (i == 0 ? "" : ", ") + json_num(v ? r.peak_force_abs(i) : nan);
  }
  s += "],\n" + pad + "  \"thrusters\": [\n";
  for (std::size_t i = 0; i < r.thrusters.size(); ++i) {
    const ThrusterShare& t = r.thrusters[i];
    s += pad + "    {\"name\": " + json_string(t.name) +
         ", \"max_thrust_n\": " + json_num(t.max_thrust_n) +
         ", \"peak_share\": " + json_num(v ? t.peak_share : nan) +
         ", \"peak_time_s\": " + json_num(v ? t.peak_time_s : nan) +
         ", \"rms_share\": " + json_num(v ? t.rms_share : nan) + "}" +
         (i + 1 < r.thrusters.size() ? "," : "") + "\n";
  }
  s += pad + "  ]\n" + pad + "}";
  return s;
}

}  // namespace auv::sim
