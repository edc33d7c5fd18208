// Runs of the simulator over CAN: the simulator side of two-process runs over SocketCAN
// (lock-step Sync master, or its own real-time clock) against auv-fw in another process, and the
// pieces every CAN run shares (its options, per-step rows and metrics, traffic log, CSV). The
// one-process run, which also hosts the firmware, is sitl/'s (auv/sitl/one_process_run.hpp): this
// library never links the firmware. Host code.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "auv/hal/candump_log.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/can_node/sim_can_node.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sim::can_node {

/// A state estimate [x y z psi u v w r] and its covariance, in that order (the firmware's
/// StepReport::estimate layout).
using StateVector = Eigen::Matrix<double, 8, 1>;
using StateCovariance = Eigen::Matrix<double, 8, 8>;

struct CanRunOptions {
  std::string interface = "virtual";  ///< "virtual" = one process; else SocketCAN name
  bool realtime = false;              ///< SocketCAN only: own real-time clock, no Sync
  std::string log_path;               ///< candump log of all traffic ("" = none)
  /// Two-process runs: stream the per-step rows (truth, reference, error, setpoints) to this CSV
  /// as they come and keep none in CanRunResult::steps (RowRecorder: memory flat over hours);
  /// "" keeps them in steps instead.
  std::string csv_path;
  /// Two-process runs: run until hal::stop_requested() (SIGINT/SIGTERM after
  /// hal::install_stop_handler()) instead of to the scenario's duration (the bench plant). A
  /// stop request also ends a run of the scenario's duration early.
  bool until_stopped = false;
  double wait_firmware_s = 10.0;  ///< two-process lock-step: wait for auv-fw's heartbeat
  double step_timeout_s = 2.0;    ///< two-process lock-step: wait for each step's answer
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
  /// Trajectory running (t >= start): make_step_row() uses the scripted start-trajectory
  /// instant, compute_run_metrics() then re-times every row to the firmware's own start
  /// (firmware_trajectory_start_s), so a finished run's rows hold the reference it tracked.
  bool tracking = false;
  /// The firmware's state estimate after its step at t_s, [x y z psi u v w r] (CanAdapter
  /// StepReport::estimate): known in the one-process run only (not on the wire).
  bool has_estimate = false;
  StateVector estimate = StateVector::Zero();
  /// The reference the firmware itself sampled in this step (StepReport::reference.pos while it
  /// tracked): known in the one-process run only, to check `reference` against.
  bool has_firmware_reference = false;
  control::Vec4 firmware_reference = control::Vec4::Zero();
  /// Its covariance (StepReport::estimate_covariance) when the estimator gives one.
  bool has_covariance = false;
  StateCovariance covariance = StateCovariance::Zero();
};

/// Two-sided 95 % bounds of a chi-square variable: P(X < lower) = P(X > upper) = 0.025.
inline constexpr double kChi2Dof8Lower95 = 2.179731;
inline constexpr double kChi2Dof8Upper95 = 17.534546;
inline constexpr double kChi2Dof3Lower95 = 0.215795;
inline constexpr double kChi2Dof3Upper95 = 9.348404;

/// Estimation error (estimate - truth, yaw wrapped) over the tracking window (rows with tracking
/// set and trajectory time >= the scenario's transient_s), and its consistency with the estimator's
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

/// Computes EstimationMetrics from recorded steps (the window as compute_metrics' position RMS),
/// trajectory time counted from the node's scripted start_trajectory_at_s.
EstimationMetrics compute_estimation_metrics(const ScenarioConfig& scenario, const NodeConfig& node,
                                             const std::vector<CanRunStep>& steps);
/// The same with trajectory time counted from trajectory_start_s (compute_run_metrics passes the
/// firmware's own start).
EstimationMetrics compute_estimation_metrics_from(const ScenarioConfig& scenario,
                                                  double trajectory_start_s,
                                                  const std::vector<CanRunStep>& steps);

struct CanRunResult {
  bool ok = false;
  std::string error;
  std::vector<CanRunStep> steps;
  std::uint64_t missed_steps = 0;  ///< two-process lock-step: no answer within step_timeout_s
  /// The scores are measured against the reference the firmware tracked: the trajectory started
  /// at firmware_start_s, the first step whose ControllerStatus mode is kTracking (on the wire,
  /// so one-process and two-process runs measure alike), over trajectory time >= transient_s.
  /// NaN when the firmware never tracked.
  double firmware_start_s = std::numeric_limits<double>::quiet_NaN();
  double scripted_start_s = 0.0;  ///< the node's start_trajectory_at_s
  /// The old score: the same window against a reference started at scripted_start_s (wrong by
  /// the delay when arming or the start was late; kept to show the difference).
  double position_rms_scripted_m = 0.0;
  double position_rms_m = 0.0;  ///< 3-D position error RMS, trajectory time >= transient_s
  double position_max_m = 0.0;
  double position_rms_disturbed_m = 0.0;  ///< same after the disturbance starts (NaN if none)
  double position_max_disturbed_m = 0.0;
  double yaw_rms_rad = 0.0;
  EstimationMetrics estimation{};  ///< one-process run; NaN (samples = 0) over SocketCAN
  /// Rows recorded (steps.size(), or the rows streamed to options.csv_path) and those whose
  /// firmware mode was kTracking; the simulated time of the last row.
  std::size_t rows = 0;
  std::size_t tracking_mode_rows = 0;
  double last_row_s = 0.0;
  /// Rows scored in the position window (tracked, trajectory time >= transient_s).
  std::size_t scored_rows = 0;
  bool stopped_by_signal = false;  ///< ended early by SIGINT/SIGTERM (hal::stop_requested)
  std::uint64_t frames_sent = 0;
  std::uint64_t setpoint_frames = 0;
  TimeSyncReport time_sync{};  ///< real time: how the node followed auv-fw's TimeSync
  proto::TimeSyncFollowerCounters time_sync_counters{};
  std::uint64_t unsynchronized_samples = 0;
  std::uint64_t free_running_samples = 0;
  /// One-process run: the firmware's own "key: value" lines at the end (mode, failsafe causes,
  /// navigation health, uncertainty policy); empty over SocketCAN (auv-fw prints them).
  std::string firmware_report;
  /// One-process run: the firmware's own summary lines (its fusion horizon and the samples it
  /// dropped for age, the thruster lag in use) and WARNING lines; empty over SocketCAN (auv-fw
  /// prints its own).
  std::string firmware_lines;
  std::string firmware_warnings;
};

class RowRecorder;

/// Where a run's rows go: into the recorder when set (streamed, none kept), else into steps.
struct RowSink {
  RowRecorder* recorder = nullptr;
  std::vector<CanRunStep> steps;
  void add(CanRunStep& row);
};

/// The real-time plant's work at node time t, one tick of sim.tick_ns(): frames in, due frames
/// out, a row into `sink` when t reaches next_row_ns (then next_row_ns += period_ns), the plant
/// advanced one tick. Does not sleep: run_socketcan() paces it to the monotonic clock.
void realtime_tick(const ScenarioConfig& scenario, const NodeConfig& node, SimCanNode& sim,
                   TimeNs t, TimeNs period_ns, TimeNs& next_row_ns, RowSink& sink);

/// The simulator side only, over SocketCAN; auv-fw runs as another process on the same bus.
/// `geometry` is the thruster layout of the plant (the vehicle description auv-fw reads too).
CanRunResult run_socketcan(const ScenarioConfig& scenario, const NodeConfig& node,
                           const vehicle::AllocationConfig& geometry, const CanRunOptions& options);

/// One row at sim time t_ns: the node's truth, setpoints and last seen firmware mode, and the
/// reference the firmware follows as the simulator knows it (the scenario trajectory started at
/// the scripted start-trajectory instant, zero before) with the error to it.
CanRunStep make_step_row(const ScenarioConfig& scenario, const NodeConfig& node,
                         const SimCanNode& sim, TimeNs t_ns);

/// Fills r's position, yaw and estimation metrics from r.steps (the window as described at
/// CanRunResult): the scripted score first, then re-times the rows to the firmware's start
/// (retime_to_firmware_start) and measures the honest scores on them.
void compute_run_metrics(const ScenarioConfig& scenario, const NodeConfig& node, CanRunResult& r);

/// Simulation time of the first row whose firmware mode (ControllerStatus) is kTracking: the
/// step at which the firmware accepted the start-trajectory command and sampled its reference at
/// trajectory time 0 (VehicleCore restarts its trajectory clock there). NaN when none is.
double firmware_trajectory_start_s(const std::vector<CanRunStep>& steps);

/// Rewrites tracking, trajectory_t_s, reference and error of every row for a trajectory started
/// at start_s (NaN: nothing tracked, every row not tracking) and anchored where the firmware
/// anchors it, at the vehicle's position at the start: the firmware's own first reference minus
/// the trajectory's start when the row has it (one process), else the true position there.
void retime_to_firmware_start(const ScenarioConfig& scenario, double start_s,
                              std::vector<CanRunStep>& steps);

/// Relative difference between the two scores above which they "differ".
inline constexpr double kScoreRelativeTolerance = 0.05;

/// True when the honest and the scripted score differ enough to warn: the firmware started more
/// than one control period after the scripted instant, or the two RMS differ by more than
/// kScoreRelativeTolerance (relative), or one is NaN and the other not. False when the firmware
/// never tracked (that is a failure of its own).
bool scores_differ(const CanRunResult& r, double period_s);

/// The candump log of a run's traffic: after open_traffic_log(), `bus` (when set) is the run's
/// bus, logging everything sent and received through it; without a path nothing is logged and
/// the run uses its bus directly.
struct TrafficLog {
  hal::CandumpWriter writer;
  std::unique_ptr<hal::LoggingCanBus> bus;
};
/// Opens `path` (nothing when empty) and wraps `inner`, naming the interface `iface` in the log
/// with time stamps offset by `epoch_ns`. false with a message naming the path on failure.
bool open_traffic_log(const std::string& path, hal::CanBus& inner, const std::string& iface,
                      TimeNs epoch_ns, TrafficLog& log, std::string& error);

/// Writes the steps as CSV (columns in docs/firmware.md, "can_steps.csv"); estimate and standard
/// deviation fields are empty where unknown. false with a message on an I/O error.
bool write_steps_csv(const std::string& path, const std::vector<CanRunStep>& steps,
                     std::string& error);

/// can_steps.csv written row by row (the format of write_steps_csv), for runs that keep no rows.
/// Its 64 KiB stdio buffer is allocated by open(); write() allocates nothing.
class StepsCsvWriter {
 public:
  StepsCsvWriter() = default;
  ~StepsCsvWriter();
  StepsCsvWriter(const StepsCsvWriter&) = delete;
  StepsCsvWriter& operator=(const StepsCsvWriter&) = delete;
  /// Creates/truncates `path` and writes the header. false with a message naming the path.
  bool open(const std::string& path, std::string& error);
  bool is_open() const { return file_ != nullptr; }
  void write(const CanRunStep& s);
  /// Flushes and closes; false with a message when any write failed.
  bool close(std::string& error);

 private:
  std::FILE* file_ = nullptr;
  std::unique_ptr<char[]> buffer_;
  std::string path_;
};

struct ScoreWindow;  ///< can_run.cpp: the position window of compute_run_metrics()

/// The two-process runs' rows, scored as they come and streamed to can_steps.csv, none kept:
/// the same scores as compute_run_metrics() over the same rows (the firmware's start is the first
/// row in mode kTracking, so every later row is re-timed to it as it arrives; the scripted score
/// from make_step_row()'s own reference). Memory does not grow with the run's length.
class RowRecorder {
 public:
  RowRecorder(const ScenarioConfig& scenario, const NodeConfig& node);
  ~RowRecorder();
  RowRecorder(const RowRecorder&) = delete;
  RowRecorder& operator=(const RowRecorder&) = delete;
  /// Streams the rows to `path` ("" = score only). false with a message naming the path.
  bool open_csv(const std::string& path, std::string& error);
  /// `row` as make_step_row() made it; re-timed in place to the firmware's start.
  void add(CanRunStep& row);
  /// false (the bench plant, run until stopped): rows whose firmware mode is neither tracking
  /// nor failsafe are not scored, so the operator's hold and disarm spans after the start do
  /// not count as tracking errors (a held vehicle is not meant to follow the reference). true
  /// (default): every row from the firmware's start, as compute_run_metrics() scores.
  void score_operator_spans(bool on);
  /// Fills r's scores, rows, tracking_mode_rows and last_row_s and closes the CSV; false with a
  /// message on a CSV write error (the scores are filled anyway).
  bool finish(CanRunResult& r, std::string& error);

 private:
  const ScenarioConfig& scenario_;
  double scripted_start_s_;
  double firmware_start_s_;
  std::size_t rows_ = 0;
  std::size_t tracking_mode_rows_ = 0;
  double last_row_s_ = 0.0;
  Eigen::Vector3d anchor_m_ = Eigen::Vector3d::Zero();  ///< at the firmware's start
  Eigen::Vector3d scripted_anchor_m_ = Eigen::Vector3d::Zero();
  bool scripted_anchored_ = false;
  std::unique_ptr<ScoreWindow> scripted_;
  std::unique_ptr<ScoreWindow> honest_;
  StepsCsvWriter csv_;
};

}  // namespace auv::sim::can_node
