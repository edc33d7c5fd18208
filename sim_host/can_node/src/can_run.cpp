#include "auv/sim/can_node/can_run.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include "auv/control/kinematics.hpp"
#include "auv/control/reference.hpp"
#include "auv/hal/candump_log.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/socketcan_bus.hpp"
#include "auv/hal/stop_signal.hpp"
#include "auv/protocol/messages.hpp"
#include "auv/sim/can_node/sim_can_node.hpp"
#include "auv/sim/error_window.hpp"
#include "auv/sim/runner.hpp"

namespace auv::sim::can_node {
namespace {

using hal::s_to_ns;

/// e' P^-1 e for a symmetric positive definite P; +inf when P is not (never inside a bound).
template <int N>
double nees(const Eigen::Matrix<double, N, 1>& e, const Eigen::Matrix<double, N, N>& p) {
  const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(p);
  if (llt.info() != Eigen::Success || !p.allFinite())
    return std::numeric_limits<double>::infinity();
  return e.dot(llt.solve(e));
}

/// Where the trajectory started at row `start` is anchored (the firmware adds its estimated
/// position at the start to the trajectory's positions): the firmware's own first reference
/// minus the trajectory's start where the row has it (one process), else the true position.
Eigen::Vector3d anchor_at(const ScenarioConfig& sc, const CanRunStep& start) {
  if (start.has_firmware_reference)
    return start.firmware_reference.head<3>() -
           control::sample_trajectory(sc.trajectory, 0.0).pos.head<3>();
  return start.truth.head<3>();
}

/// The re-timing of retime_to_firmware_start() for one row.
void retime_row(const ScenarioConfig& sc, double start_s, const Eigen::Vector3d& anchor_m,
                CanRunStep& s) {
  s.tracking = std::isfinite(start_s) && s.t_s >= start_s;
  s.reference = control::Vec4::Zero();
  s.error = control::Vec4::Zero();
  if (!s.tracking)
    return;
  s.reference = control::sample_trajectory(sc.trajectory, s.t_s - start_s).pos;
  s.reference.head<3>() += anchor_m;
  s.error = s.reference - s.truth;
  s.error(3) = control::wrap_pi(s.error(3));
}

}  // namespace

CanRunStep make_step_row(const ScenarioConfig& sc, const NodeConfig& node, const SimCanNode& sim,
                         TimeNs t_ns) {
  CanRunStep row;
  row.t_s = static_cast<double>(t_ns) * 1e-9;
  row.truth = sim.truth().pose;
  row.truth_body_vel = sim.truth().body_vel;
  row.tracking = node.start_trajectory_at_s >= 0.0 && row.t_s >= node.start_trajectory_at_s;
  if (row.tracking) {
    row.reference =
        control::sample_trajectory(sc.trajectory, row.t_s - node.start_trajectory_at_s).pos;
    row.error = row.reference - row.truth;
    row.error(3) = control::wrap_pi(row.error(3));
  }
  for (std::size_t i = 0; i < 8; ++i)
    row.setpoints_n[i] = sim.setpoints_n()[i];
  row.firmware_mode = sim.firmware_mode();
  return row;
}

double firmware_trajectory_start_s(const std::vector<CanRunStep>& steps) {
  const auto tracking = static_cast<std::uint8_t>(proto::VehicleMode::kTracking);
  for (const CanRunStep& s : steps) {
    if (s.firmware_mode == tracking)
      return s.t_s;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

void retime_to_firmware_start(const ScenarioConfig& sc, double start_s,
                              std::vector<CanRunStep>& steps) {
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();
  for (const CanRunStep& s : steps) {
    if (std::isfinite(start_s) && s.t_s >= start_s) {
      anchor = anchor_at(sc, s);
      break;
    }
  }
  for (CanRunStep& s : steps)
    retime_row(sc, start_s, anchor, s);
}

bool scores_differ(const CanRunResult& r, double period_s) {
  if (!std::isfinite(r.firmware_start_s))
    return false;  // nothing tracked: no score to compare (the caller reports that failure)
  if (r.firmware_start_s - r.scripted_start_s > period_s * (1.0 + 1e-9))
    return true;
  const double a = r.position_rms_m;
  const double b = r.position_rms_scripted_m;
  if (std::isnan(a) != std::isnan(b))
    return true;
  return std::isfinite(a) && std::isfinite(b) &&
         std::abs(a - b) > kScoreRelativeTolerance * std::max(std::abs(a), std::abs(b));
}

/// Position and yaw statistics of the tracked rows whose trajectory time (t_s - start_s) is
/// >= transient_s: the direct loop's statistics (ErrorWindow); the disturbed window also from
/// the disturbance's start (simulation time: the plant's disturbance clock).
struct ScoreWindow {
  ErrorWindow tracked;
  ErrorWindow disturbed;
  explicit ScoreWindow(const ScenarioConfig& sc) {
    tracked.start_s = -std::numeric_limits<double>::infinity();  // add() decides
    disturbed.start_s = sc.disturbance.start_s;
  }
  /// Bench plant (RowRecorder::score_operator_spans(false)): rows in which the operator took the
  /// vehicle off the trajectory (hold: armed_hold; disarm: disarmed) are not scored; a failsafe
  /// is, it is the loop's own failure.
  bool operator_spans = true;
  void add(const ScenarioConfig& sc, double start_s, const CanRunStep& s) {
    if (!s.tracking || s.t_s - start_s < sc.sim.transient_s)
      return;
    using proto::VehicleMode;
    if (!operator_spans && s.firmware_mode != static_cast<std::uint8_t>(VehicleMode::kTracking) &&
        s.firmware_mode != static_cast<std::uint8_t>(VehicleMode::kFailsafe))
      return;
    tracked.add(s.t_s, s.error);
    if (sc.disturbance.enabled)
      disturbed.add(s.t_s, s.error);
  }
  void scores(double& rms_m, double& max_m, double& rms_disturbed_m, double& max_disturbed_m,
              double& yaw_rms_rad) const {
    rms_m = tracked.pos_rms();
    yaw_rms_rad = tracked.axis_rms(control::kDofYaw);
    max_m = tracked.n > 0 ? tracked.pos_maximum() : 0.0;
    rms_disturbed_m = disturbed.pos_rms();
    max_disturbed_m = disturbed.pos_maximum();
  }
};

namespace {

void window_scores(const ScenarioConfig& sc, double start_s, const std::vector<CanRunStep>& steps,
                   double& rms_m, double& max_m, double& rms_disturbed_m, double& max_disturbed_m,
                   double& yaw_rms_rad, std::size_t* scored = nullptr) {
  ScoreWindow w(sc);
  for (const CanRunStep& s : steps)
    w.add(sc, start_s, s);
  w.scores(rms_m, max_m, rms_disturbed_m, max_disturbed_m, yaw_rms_rad);
  if (scored != nullptr)
    *scored = w.tracked.n;
}

}  // namespace

void compute_run_metrics(const ScenarioConfig& sc, const NodeConfig& node, CanRunResult& r) {
  // First the score the old way: against the trajectory started at the scripted instant (and
  // anchored at the true position there).
  r.scripted_start_s = node.start_trajectory_at_s;
  retime_to_firmware_start(
      sc, r.scripted_start_s >= 0.0 ? r.scripted_start_s : std::numeric_limits<double>::quiet_NaN(),
      r.steps);
  double unused_max = 0.0, unused_rms_d = 0.0, unused_max_d = 0.0, unused_yaw = 0.0;
  window_scores(sc, r.scripted_start_s, r.steps, r.position_rms_scripted_m, unused_max,
                unused_rms_d, unused_max_d, unused_yaw);
  // Then the honest one: against the reference the firmware tracked, from its own start.
  r.firmware_start_s = firmware_trajectory_start_s(r.steps);
  retime_to_firmware_start(sc, r.firmware_start_s, r.steps);
  window_scores(sc, r.firmware_start_s, r.steps, r.position_rms_m, r.position_max_m,
                r.position_rms_disturbed_m, r.position_max_disturbed_m, r.yaw_rms_rad,
                &r.scored_rows);
  r.estimation = compute_estimation_metrics_from(sc, r.firmware_start_s, r.steps);
  const auto tracking = static_cast<std::uint8_t>(proto::VehicleMode::kTracking);
  r.rows = r.steps.size();
  r.tracking_mode_rows = 0;
  for (const CanRunStep& st : r.steps)
    r.tracking_mode_rows += st.firmware_mode == tracking ? 1U : 0U;
  r.last_row_s = r.steps.empty() ? 0.0 : r.steps.back().t_s;
}

RowRecorder::RowRecorder(const ScenarioConfig& scenario, const NodeConfig& node)
    : scenario_(scenario),
      scripted_start_s_(node.start_trajectory_at_s),
      firmware_start_s_(std::numeric_limits<double>::quiet_NaN()),
      scripted_(std::make_unique<ScoreWindow>(scenario)),
      honest_(std::make_unique<ScoreWindow>(scenario)) {}

RowRecorder::~RowRecorder() = default;

bool RowRecorder::open_csv(const std::string& path, std::string& error) {
  return path.empty() || csv_.open(path, error);
}

void RowRecorder::add(CanRunStep& row) {
  if (scripted_start_s_ >= 0.0 && row.t_s >= scripted_start_s_) {
    if (!scripted_anchored_) {
      scripted_anchor_m_ = anchor_at(scenario_, row);
      scripted_anchored_ = true;
    }
    CanRunStep scripted = row;
    retime_row(scenario_, scripted_start_s_, scripted_anchor_m_, scripted);
    scripted_->add(scenario_, scripted_start_s_, scripted);
  }
  const auto tracking = static_cast<std::uint8_t>(proto::VehicleMode::kTracking);
  if (row.firmware_mode == tracking) {
    ++tracking_mode_rows_;
    if (!std::isfinite(firmware_start_s_)) {
      firmware_start_s_ = row.t_s;
      anchor_m_ = anchor_at(scenario_, row);
    }
  }
  retime_row(scenario_, firmware_start_s_, anchor_m_, row);
  honest_->add(scenario_, firmware_start_s_, row);
  ++rows_;
  last_row_s_ = row.t_s;
  if (csv_.is_open())
    csv_.write(row);
}

void RowRecorder::score_operator_spans(bool on) {
  scripted_->operator_spans = on;
  honest_->operator_spans = on;
}

bool RowRecorder::finish(CanRunResult& r, std::string& error) {
  r.scripted_start_s = scripted_start_s_;
  double unused_max = 0.0, unused_rms_d = 0.0, unused_max_d = 0.0, unused_yaw = 0.0;
  scripted_->scores(r.position_rms_scripted_m, unused_max, unused_rms_d, unused_max_d, unused_yaw);
  r.firmware_start_s = firmware_start_s_;
  honest_->scores(r.position_rms_m, r.position_max_m, r.position_rms_disturbed_m,
                  r.position_max_disturbed_m, r.yaw_rms_rad);
  r.scored_rows = honest_->tracked.n;
  r.estimation = compute_estimation_metrics_from(scenario_, firmware_start_s_, {});
  r.rows = rows_;
  r.tracking_mode_rows = tracking_mode_rows_;
  r.last_row_s = last_row_s_;
  return !csv_.is_open() || csv_.close(error);
}

bool open_traffic_log(const std::string& path, hal::CanBus& inner, const std::string& iface,
                      TimeNs epoch_ns, TrafficLog& log, std::string& error) {
  if (path.empty())
    return true;
  if (!log.writer.open(path, error)) {
    error = "log " + path + ": " + error;
    return false;
  }
  log.bus = std::make_unique<hal::LoggingCanBus>(inner, log.writer, iface, epoch_ns);
  return true;
}

EstimationMetrics compute_estimation_metrics(const ScenarioConfig& scenario, const NodeConfig& node,
                                             const std::vector<CanRunStep>& steps) {
  return compute_estimation_metrics_from(scenario, node.start_trajectory_at_s, steps);
}

EstimationMetrics compute_estimation_metrics_from(const ScenarioConfig& scenario,
                                                  double trajectory_start_s,
                                                  const std::vector<CanRunStep>& steps) {
  EstimationMetrics m;
  StateVector sum_sq = StateVector::Zero();
  double nees_sum = 0.0;
  std::size_t in_full = 0, in_pos = 0, in_vel = 0;
  for (const CanRunStep& s : steps) {
    if (!s.tracking || !s.has_estimate || s.t_s - trajectory_start_s < scenario.sim.transient_s)
      continue;
    StateVector truth;
    truth << s.truth, s.truth_body_vel;
    StateVector e = s.estimate - truth;
    e(3) = control::wrap_pi(e(3));
    sum_sq += e.cwiseAbs2();
    ++m.samples;
    if (!s.has_covariance)
      continue;
    ++m.nees_samples;
    const double full = nees<8>(e, s.covariance);
    nees_sum += full;
    in_full += full >= kChi2Dof8Lower95 && full <= kChi2Dof8Upper95 ? 1U : 0U;
    const Eigen::Vector3d ep = e.head<3>();
    const Eigen::Vector3d ev = e.segment<3>(4);
    const double pos = nees<3>(ep, s.covariance.topLeftCorner<3, 3>().eval());
    const double vel = nees<3>(ev, s.covariance.block<3, 3>(4, 4).eval());
    in_pos += pos >= kChi2Dof3Lower95 && pos <= kChi2Dof3Upper95 ? 1U : 0U;
    in_vel += vel >= kChi2Dof3Lower95 && vel <= kChi2Dof3Upper95 ? 1U : 0U;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto n = static_cast<double>(m.samples);
  for (std::size_t i = 0; i < 8; ++i)
    m.rms[i] = m.samples > 0 ? std::sqrt(sum_sq(static_cast<Eigen::Index>(i)) / n) : nan;
  m.position_rms_m = m.samples > 0 ? std::sqrt(sum_sq.head<3>().sum() / n) : nan;
  m.velocity_rms_m_s = m.samples > 0 ? std::sqrt(sum_sq.segment<3>(4).sum() / n) : nan;
  const auto nc = static_cast<double>(m.nees_samples);
  const bool cov = m.nees_samples > 0;
  m.nees_mean = cov ? nees_sum / nc : nan;
  m.nees_in_bounds_share = cov ? static_cast<double>(in_full) / nc : nan;
  m.position_nees_in_bounds_share = cov ? static_cast<double>(in_pos) / nc : nan;
  m.velocity_nees_in_bounds_share = cov ? static_cast<double>(in_vel) / nc : nan;
  return m;
}

void realtime_tick(const ScenarioConfig& scenario, const NodeConfig& node, SimCanNode& sim,
                   const TimeNs t, const TimeNs period_ns, TimeNs& next_row_ns, RowSink& sink) {
  sim.receive(t, 0xFFFFFFFFU);
  sim.emit(t, false, 0);
  if (t >= next_row_ns) {
    CanRunStep row = make_step_row(scenario, node, sim, t);
    sink.add(row);
    next_row_ns += period_ns;
  }
  sim.advance_to(t + sim.tick_ns());
}

void RowSink::add(CanRunStep& row) {
  if (recorder != nullptr)
    recorder->add(row);
  else
    steps.push_back(row);
}

namespace {
/// The real-time plant: one node tick every tick_ns on absolute deadlines from epoch, a row
/// every period, until the scenario's last sample (or, when forever, until stop() is true).
void run_realtime_ticks(const ScenarioConfig& scenario, const NodeConfig& node, SimCanNode& sim,
                        TimeNs epoch, TimeNs period_ns, std::size_t n, bool forever,
                        const auto& stamp, const auto& stop, RowSink& sink) {
  const TimeNs tick = sim.tick_ns();
  const TimeNs end = static_cast<TimeNs>(n - 1) * period_ns;
  TimeNs next_row = 0;
  for (TimeNs t = 0; forever || t <= end; t += tick) {
    if (stop())
      break;
    (void)hal::sleep_until_ns(epoch + t);
    stamp();
    realtime_tick(scenario, node, sim, t, period_ns, next_row, sink);
  }
}

/// Waits up to wait_s for auv-fw's boot heartbeat (ID 0x700) on bus, so the first Sync is not
/// lost; true when it came, false on the timeout or when stop() became true.
bool wait_for_firmware(hal::CanBus& bus, const hal::SocketCanBus& sock, double wait_s,
                       const auto& stop) {
  const TimeNs give_up = hal::monotonic_ns() + s_to_ns(wait_s);
  bool firmware_up = false;
  while (!firmware_up && hal::monotonic_ns() < give_up && !stop()) {
    hal::RxFrame rx;
    while (bus.receive(rx)) {
      firmware_up = firmware_up || rx.frame.id == 0x700U;
    }
    if (!firmware_up)
      (void)sock.wait_readable(100);
  }
  return firmware_up;
}

/// The lock-step plant: per sample a Sync, then the firmware's setpoints awaited up to the
/// step timeout (a step without them counted in result.missed_steps), a row, one period of
/// plant; until the last sample (forever: until stop()), or the plant's pose is not finite.
void run_lockstep_steps(const ScenarioConfig& scenario, const NodeConfig& node, SimCanNode& sim,
                        const hal::SocketCanBus& sock, const CanRunOptions& options,
                        TimeNs period_ns, std::size_t n, const auto& stamp, const auto& stop,
                        RowSink& sink, CanRunResult& result) {
  const bool forever = options.until_stopped;
  for (std::size_t k = 0; forever || k < n; ++k) {
    if (stop())
      break;
    const TimeNs t = static_cast<TimeNs>(k) * period_ns;
    const auto idx = static_cast<std::uint32_t>(k);
    stamp();
    sim.emit(t, true, idx);
    const TimeNs deadline = hal::monotonic_ns() + s_to_ns(options.step_timeout_s);
    bool answered = false;
    while (!answered && hal::monotonic_ns() < deadline) {
      stamp();
      answered = sim.receive(t, idx);
      if (!answered)
        (void)sock.wait_readable(20);
    }
    if (!answered)
      ++result.missed_steps;
    CanRunStep row = make_step_row(scenario, node, sim, t);
    sink.add(row);
    if (!sim.truth().pose.allFinite())
      break;
    sim.advance_to(t + period_ns);
  }
}

/// The node's counters and time-sync report into result, then the rows scored (by the
/// streaming recorder, or here from the kept rows); false with result.error set on a failure.
bool finish_run(const ScenarioConfig& scenario, const NodeConfig& node, const SimCanNode& sim,
                RowRecorder* recorder, RowSink& sink, CanRunResult& result) {
  result.frames_sent = sim.counters().frames_sent;
  result.setpoint_frames = sim.counters().setpoint_frames;
  result.time_sync = sim.time_sync_report();
  result.time_sync_counters = sim.time_sync().counters();
  result.unsynchronized_samples = sim.counters().unsynchronized_samples;
  result.free_running_samples = sim.counters().free_running_samples;
  if (recorder != nullptr) {
    return recorder->finish(result, result.error);
  }
  result.steps = std::move(sink.steps);
  compute_run_metrics(scenario, node, result);
  return true;
}
}  // namespace

CanRunResult run_socketcan(const ScenarioConfig& scenario, const NodeConfig& node,
                           const vehicle::AllocationConfig& geometry,
                           const CanRunOptions& options) {
  CanRunResult result;
  hal::SocketCanBus sock;
  hal::SocketCanConfig scfg;
  scfg.interface = options.interface;
  if (!sock.open(scfg, result.error)) {
    result.error = "CAN interface " + options.interface + ": " + result.error;
    return result;
  }
  const TimeNs period_ns = s_to_ns(scenario.sim.sample_period_s);
  const TimeNs epoch = options.realtime ? hal::monotonic_ns() : 0;
  TrafficLog log;
  if (!open_traffic_log(options.log_path, sock, options.interface,
                        hal::realtime_ns() - hal::monotonic_ns(), log, result.error)) {
    return result;
  }
  // Rows streamed (scored and written as they come, none kept) when a CSV path is given.
  std::unique_ptr<RowRecorder> recorder;
  if (!options.csv_path.empty()) {
    recorder = std::make_unique<RowRecorder>(scenario, node);
    // A bench session has the operator's holds and disarms in it: score the loop's tracking.
    recorder->score_operator_spans(!options.until_stopped);
    if (!recorder->open_csv(options.csv_path, result.error))
      return result;
  }
  RowSink sink;
  sink.recorder = recorder.get();
  // The bus the node talks on: the logging wrapper when a log is open, else the socket itself.
  hal::CanBus* const bus_ptr = log.bus ? static_cast<hal::CanBus*>(log.bus.get()) : &sock;
  hal::CanBus& bus = *bus_ptr;
  const auto stamp = [&]() {
    if (log.bus)
      log.bus->set_time_ns(hal::monotonic_ns());
  };
  NodeClock clock;
  clock.own = options.realtime;
  clock.offset_ns = options.realtime ? s_to_ns(options.clock_offset_s) : 0;
  SimCanNode sim(scenario, node, geometry, bus, epoch, clock);
  const std::size_t n = sample_count(scenario.sim);
  if (!recorder)
    sink.steps.reserve(n);
  // The bench plant runs until the operator stops it; a scenario run to its last sample or a
  // stop request, whichever comes first (after hal::install_stop_handler(), Ctrl-C ends either
  // at a step boundary and the caller still writes its summary and CSV).
  const bool forever = options.until_stopped;
  const auto stop = [&]() {
    if (hal::stop_requested()) {
      result.stopped_by_signal = true;
      return true;
    }
    return false;
  };

  if (options.realtime) {
    run_realtime_ticks(scenario, node, sim, epoch, period_ns, n, forever, stamp, stop, sink);
  } else {
    const bool firmware_up = wait_for_firmware(bus, sock, options.wait_firmware_s, stop);
    if (!firmware_up && !result.stopped_by_signal) {
      result.error = "no heartbeat from auv-fw on " + options.interface + " within " +
                     std::to_string(options.wait_firmware_s) + " s (start auv-fw --lockstep first)";
      return result;
    }
    if (firmware_up) {
      run_lockstep_steps(scenario, node, sim, sock, options, period_ns, n, stamp, stop, sink,
                         result);
    }
  }
  log.writer.flush();
  if (!finish_run(scenario, node, sim, recorder.get(), sink, result))
    return result;
  result.ok = true;
  return result;
}

namespace {

void write_header(std::FILE* f) {
  std::fprintf(f,
               "t_s,x_m,y_m,z_m,psi_rad,xd_m,yd_m,zd_m,psid_rad,ex_m,ey_m,ez_m,epsi_rad,"
               "sp0_n,sp1_n,sp2_n,sp3_n,sp4_n,sp5_n,sp6_n,sp7_n,fw_mode,"
               "u_m_s,v_m_s,w_m_s,r_rad_s,"
               "est_x_m,est_y_m,est_z_m,est_psi_rad,est_u_m_s,est_v_m_s,est_w_m_s,est_r_rad_s,"
               "std_x_m,std_y_m,std_z_m,std_psi_rad,std_u_m_s,std_v_m_s,std_w_m_s,std_r_rad_s\n");
}

void write_row(std::FILE* f, const CanRunStep& s) {
  std::fprintf(f, "%.3f", s.t_s);
  for (int i = 0; i < 4; ++i)
    std::fprintf(f, ",%.6f", s.truth(i));
  for (int i = 0; i < 4; ++i)
    std::fprintf(f, ",%.6f", s.reference(i));
  for (int i = 0; i < 4; ++i)
    std::fprintf(f, ",%.6f", s.error(i));
  for (double sp : s.setpoints_n)
    std::fprintf(f, ",%.1f", sp);
  std::fprintf(f, ",%u", static_cast<unsigned>(s.firmware_mode));
  for (int i = 0; i < 4; ++i)
    std::fprintf(f, ",%.9g", s.truth_body_vel(i));
  for (int i = 0; i < 8; ++i) {
    if (s.has_estimate)
      std::fprintf(f, ",%.9g", s.estimate(i));
    else
      std::fputc(',', f);
  }
  for (int i = 0; i < 8; ++i) {
    if (s.has_covariance)
      std::fprintf(f, ",%.9g", std::sqrt(std::max(0.0, s.covariance(i, i))));
    else
      std::fputc(',', f);
  }
  std::fputc('\n', f);
}

}  // namespace

bool write_steps_csv(const std::string& path, const std::vector<CanRunStep>& steps,
                     std::string& error) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    error = "cannot write " + path;
    return false;
  }
  write_header(f);
  for (const CanRunStep& s : steps)
    write_row(f, s);
  const bool ok = std::fclose(f) == 0;
  if (!ok)
    error = "write error on " + path;
  return ok;
}

StepsCsvWriter::~StepsCsvWriter() {
  std::string unused;
  (void)close(unused);
}

bool StepsCsvWriter::open(const std::string& path, std::string& error) {
  std::string unused;
  (void)close(unused);
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    error = "cannot write " + path;
    return false;
  }
  constexpr std::size_t kBufferBytes = std::size_t{64} * 1024U;
  buffer_ = std::make_unique<char[]>(kBufferBytes);
  std::setvbuf(file_, buffer_.get(), _IOFBF, kBufferBytes);
  path_ = path;
  write_header(file_);
  return true;
}

void StepsCsvWriter::write(const CanRunStep& s) {
  if (file_ != nullptr)
    write_row(file_, s);
}

bool StepsCsvWriter::close(std::string& error) {
  if (file_ == nullptr)
    return true;
  const bool ok = std::ferror(file_) == 0 && std::fclose(file_) == 0;
  file_ = nullptr;
  buffer_.reset();
  if (!ok)
    error = "write error on " + path_;
  return ok;
}

}  // namespace auv::sim::can_node
