// Feasibility of a scenario's reference for a set of thrusters: the generalized force that EXACT
// tracking needs along the reference, allocated to the thrusters without saturation, as a share
// of each thruster's capacity. A peak share above 1 means no controller can track the reference
// exactly with these thrusters: the allocation saturates (docs/simulator.md, "Feasibility").
//
// Exact-tracking force at trajectory time tau (reference zeta1_d, analytic derivatives from
// control/reference.hpp) and simulation time t (the disturbance's clock):
//   xi2  = J(psi_d)^-1 dzeta1_d                       body velocity along the reference
//   dxi2 = d/dt(J(psi_d)^-1) dzeta1_d + J(psi_d)^-1 ddzeta1_d
//   F    = M dxi2 - G(xi2) - rho(t)                   from the plant M dxi2 = G(xi2) + F + rho
// with the plant's true model (scenario [plant], control::hydrodynamics_g) and the scenario's
// disturbance rho (zero when disabled or before its start): F also cancels the disturbance.
// The initial mismatch between the vehicle's state and the reference's (the transient) and the
// impulses at a reference's kinks (depth_yaw's ramp ends, where the reference reports zero
// acceleration) are not part of it.
//
// The thrusters come in as the allocation's unconstrained map t = P F and the limits max_i
// (vehicle_thrusters.hpp builds them from the vehicle description through vehicle::ThrustAllocator,
// the allocation the firmware runs). Host code (allocates); pure otherwise.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "auv/control/types.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sim {

/// Thrusters as the allocation sees them: unconstrained thrust t = pseudo_inverse * F (N), and
/// each thruster's |t_i| limit.
struct ThrusterSet {
  std::string source;  ///< where the geometry came from (e.g. the auv-fw config path), for output
  std::vector<std::string> names;
  Eigen::MatrixXd pseudo_inverse;  ///< N x 4
  Eigen::VectorXd max_thrust_n;    ///< N, each > 0
};

struct ExactTracking {
  control::Vec4 body_vel = control::Vec4::Zero();  ///< xi2 along the reference
  control::Vec4 body_acc = control::Vec4::Zero();  ///< dxi2
  control::Vec4 force = control::Vec4::Zero();     ///< F (N, N, N, N m), disturbance included
};

/// The exact-tracking force at trajectory time tau_s, disturbance evaluated at sim time t_s.
ExactTracking exact_tracking(const ScenarioConfig& scenario, double tau_s, double t_s);

struct ThrusterShare {
  std::string name;
  double max_thrust_n = 0.0;
  double peak_share = 0.0;  ///< max over the window of |t_i| / max_i
  double peak_time_s = 0.0;
  double rms_share = 0.0;  ///< sqrt(mean over the window of (t_i / max_i)^2)
};

struct FeasibilityReport {
  bool valid = false;  ///< false: no window (trajectory never started) or a non-finite force
  std::string source;
  double start_s = 0.0;  ///< window in simulation time: [start_s, end_s]
  double end_s = 0.0;
  double step_s = 0.0;  ///< grid step (the scenario's inner RK4 step)
  std::size_t samples = 0;
  bool disturbance_included = false;     ///< the scenario's disturbance acts inside the window
  std::vector<ThrusterShare> thrusters;  ///< in the allocation's order
  control::Vec4 peak_force_abs = control::Vec4::Zero();  ///< max |F_i| per axis
  std::size_t peak_thruster = 0;                         ///< index of the largest peak share
  double peak_share = 0.0;                               ///< its value
  double peak_time_s = 0.0;
  double rms_share_max = 0.0;  ///< largest per-thruster RMS share
  std::size_t rms_thruster = 0;
  double over_capacity_fraction = 0.0;  ///< share of samples where some |t_i| > max_i
  bool exceeds_capacity() const { return valid && peak_share > 1.0; }
};

/// Samples the exact-tracking force every scenario.sim.inner_step_max_s over the simulation
/// window [trajectory_start_s, sim.duration_s] (trajectory time tau = t - trajectory_start_s;
/// `auv-sim run` starts the trajectory at 0, `auv-sim can` at the topside's start command) and
/// maps it through the thrusters. trajectory_start_s < 0 or >= duration: an invalid report.
FeasibilityReport analyse_feasibility(const ScenarioConfig& scenario, const ThrusterSet& thrusters,
                                      double trajectory_start_s);

/// "key: value" lines for the `auv-sim can` summary (reference_peak_thrust_share, ...).
std::string feasibility_summary_lines(const FeasibilityReport& r);
/// One human line for `auv-sim run` ("reference needs ... of ...").
std::string feasibility_human_line(const FeasibilityReport& r);
/// "WARNING: ..." when the reference needs more than 100 % of a thruster; empty otherwise.
std::string feasibility_warning(const FeasibilityReport& r);
/// The report as one JSON object (no trailing newline), indented by `indent` spaces.
std::string feasibility_json(const FeasibilityReport& r, int indent);

}  // namespace auv::sim
