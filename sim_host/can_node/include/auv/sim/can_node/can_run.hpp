// Runs of the simulator over CAN: the one-process run (simulator node and FirmwareLoop on the
// in-process virtual bus, lock-step) and the simulator side of two-process runs over SocketCAN
// (lock-step Sync master, or its own real-time clock). Host code.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "auv/firmware/config.hpp"
#include "auv/firmware/firmware_loop.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/can_node/sim_can_node.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sim::can_node {

struct CanRunOptions {
  std::string interface = "virtual";  ///< "virtual" = one process; else SocketCAN name
  bool realtime = false;              ///< SocketCAN only: own real-time clock, no Sync
  std::string log_path;               ///< candump log of all traffic ("" = none)
  std::string csv_path;               ///< per-step truth, reference, error, setpoints ("" = none)
  double wait_firmware_s = 10.0;      ///< two-process lock-step: wait for auv-fw's heartbeat
  double step_timeout_s = 2.0;        ///< two-process lock-step: wait for each step's answer
  /// Real time only: the simulator's own clock is CLOCK_MONOTONIC + this (a clock error between
  /// the two computers, simulated on one host); TimeSync following has to absorb it.
  double clock_offset_s = 0.0;
};

/// One row per control period.
struct CanRunStep {
  double t_s = 0.0;
  control::Vec4 truth = control::Vec4::Zero();           ///< plant pose xi1 (psi unwrapped)
  control::Vec4 truth_body_vel = control::Vec4::Zero();  ///< plant body velocity xi2
  control::Vec4 reference = control::Vec4::Zero();       ///< zeta1_d (zero before trajectory start)
  control::Vec4 error = control::Vec4::Zero();           ///< reference - truth, yaw wrapped
  std::array<double, 8> setpoints_n{};
  std::uint8_t firmware_mode = 0;  ///< ControllerStatus mode on the wire
  bool tracking = false;           ///< trajectory running (t >= start)
  /// The firmware's state estimate after its step at t_s, [x y z psi u v w r] (FirmwareLoop
  /// StepReport::estimate): known in the one-process run only (not on the wire).
  bool has_estimate = false;
  firmware::NavVector estimate = firmware::NavVector::Zero();
  /// Its covariance (StepReport::estimate_covariance) when the estimator gives one.
  bool has_covariance = false;
  firmware::NavCovariance covariance = firmware::NavCovariance::Zero();
};

/// Two-sided 95 % bounds of a chi-square variable: P(X < lower) = P(X > upper) = 0.025.
inline constexpr double kChi2Dof8Lower95 = 2.179731;
inline constexpr double kChi2Dof8Upper95 = 17.534546;
inline constexpr double kChi2Dof3Lower95 = 0.215795;
inline constexpr double kChi2Dof3Upper95 = 9.348404;

/// Estimation error (estimate - truth, yaw wrapped) over the tracking window (trajectory running,
/// trajectory time >= the scenario's transient_s), and its consistency with the estimator's
/// covariance P: NEES = e' P^-1 e (8 dof, full P), and the same on the position (x y z) and body
/// velocity (u v w) blocks of P (3 dof each); a step counts as inside when its NEES lies within
/// the two-sided 95 % chi-square bounds. NaN where there is nothing to measure.
struct EstimationMetrics {
  std::size_t samples = 0;        ///< window steps with an estimate
  std::array<double, 8> rms{};    ///< per state, units of [x y z psi u v w r]
  double position_rms_m = 0.0;    ///< sqrt(mean(ex^2 + ey^2 + ez^2))
  double velocity_rms_m_s = 0.0;  ///< sqrt(mean(eu^2 + ev^2 + ew^2))
  std::size_t nees_samples = 0;   ///< window steps with a covariance
  double nees_mean = 0.0;
  double nees_in_bounds_share = 0.0;           ///< 8 dof
  double position_nees_in_bounds_share = 0.0;  ///< 3 dof
  double velocity_nees_in_bounds_share = 0.0;  ///< 3 dof
};

/// Computes EstimationMetrics from recorded steps (the window as compute_metrics' position RMS).
EstimationMetrics compute_estimation_metrics(const ScenarioConfig& scenario, const NodeConfig& node,
                                             const std::vector<CanRunStep>& steps);

struct CanRunResult {
  bool ok = false;
  std::string error;
  std::vector<CanRunStep> steps;
  std::uint64_t missed_steps = 0;  ///< two-process lock-step: no answer within step_timeout_s
  double position_rms_m = 0.0;     ///< 3-D position error RMS, trajectory time >= transient_s
  double position_max_m = 0.0;
  double position_rms_disturbed_m = 0.0;  ///< same after the disturbance starts (NaN if none)
  double position_max_disturbed_m = 0.0;
  double yaw_rms_rad = 0.0;
  EstimationMetrics estimation{};  ///< one-process run; NaN (samples = 0) over SocketCAN
  std::uint64_t frames_sent = 0;
  std::uint64_t setpoint_frames = 0;
  TimeSyncReport time_sync{};  ///< real time: how the node followed auv-fw's TimeSync
  hal::TimeSyncFollowerCounters time_sync_counters{};
  std::uint64_t unsynchronized_samples = 0;
  std::uint64_t free_running_samples = 0;
};

/// The firmware runs inside this process on the virtual bus, in lock-step. The firmware's
/// period must equal the scenario's Ts; its trajectory is replaced by the scenario's.
CanRunResult run_one_process(const ScenarioConfig& scenario, const NodeConfig& node,
                             firmware::FirmwareConfig fw, const CanRunOptions& options);

/// The simulator side only, over SocketCAN; auv-fw runs as another process on the same bus.
CanRunResult run_socketcan(const ScenarioConfig& scenario, const NodeConfig& node,
                           const firmware::AllocationConfig& geometry,
                           const CanRunOptions& options);

/// Writes the steps as CSV (columns in docs/firmware.md, "can_steps.csv"); estimate and standard
/// deviation fields are empty where unknown. false with a message on an I/O error.
bool write_steps_csv(const std::string& path, const std::vector<CanRunStep>& steps,
                     std::string& error);

}  // namespace auv::sim::can_node
