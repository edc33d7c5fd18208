#include "auv/sitl/one_process_run.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <random>
#include <string>
#include <utility>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/drivers/lockstep.hpp"
#include "auv/firmware/report/summary.hpp"
#include "auv/hal/virtual_bus.hpp"
#include "auv/sim/can_node/sim_can_node.hpp"
#include "auv/sim/runner.hpp"

namespace auv::sitl {
namespace {

using sim::ScenarioConfig;
using sim::can_node::CanRunOptions;
using sim::can_node::CanRunResult;
using sim::can_node::CanRunStep;
using sim::can_node::NodeConfig;
using sim::can_node::SimCanNode;
using sim::can_node::TimeNs;
using sim::can_node::TrafficLog;

using hal::s_to_ns;

/// The firmware's estimate of one step, recorded beside the truth.
void add_estimate(const firmware::StepReport& report, CanRunStep& row) {
  row.has_estimate = true;
  row.estimate << report.estimate.pose, report.estimate.body_vel;
  row.has_firmware_reference = report.tracking;
  if (report.tracking)
    row.firmware_reference = report.reference.pos;
  row.has_covariance = report.estimate_has_covariance;
  if (row.has_covariance)
    row.covariance = report.estimate_covariance;
}

/// The simulator's bus with a random flood woven into its traffic: before each of the simulator's
/// frames a random share of the step's flood quota goes out on the flood node's port.
class FloodingBus final : public hal::CanBus {
 public:
  FloodingBus(hal::CanBus& inner, hal::CanBus& flood_port, hal::CanBus& mirror, RandomFlood& flood)
      : inner_(inner), port_(flood_port), mirror_(mirror), flood_(flood), rng_(flood.seed) {}
  /// The quota of the step about to be emitted.
  void begin_step(std::uint64_t quota, std::size_t step) {
    quota_ = quota;
    step_ = step;
    sends_ = 0;
  }
  /// What is left of the step's quota goes out after the simulator's last frame.
  void end_step() {
    last_step_sends_ = std::max<std::uint64_t>(sends_, 1);
    burst(quota_);
  }
  hal::SendResult send(const proto::CanFrame& frame) override {
    // About quota / (frames the simulator sent last step) before each frame, at random.
    const std::uint64_t mean = quota_ / last_step_sends_;
    burst(std::min<std::uint64_t>(quota_, rng_() % (2 * mean + 1)));
    ++sends_;
    if (flood_.on_sim_frame)
      flood_.on_sim_frame(step_, frame);
    (void)mirror_.send(frame);  // the shadow's bus: the simulator's frames only
    return inner_.send(frame);
  }
  bool receive(hal::RxFrame& out) override { return inner_.receive(out); }
  hal::BusStats stats() const override { return inner_.stats(); }

 private:
  void burst(std::uint64_t n) {
    for (std::uint64_t i = 0; i < n; ++i) {
      proto::CanFrame f;
      f.id = flood_.ids[static_cast<std::size_t>(rng_() % flood_.ids.size())];
      f.len = 8;
      const std::uint64_t bits = rng_();
      for (std::size_t b = 0; b < 8; ++b)
        f.data[b] = static_cast<std::uint8_t>(bits >> (8U * b));
      if (port_.send(f) == hal::SendResult::kSent) {
        ++flood_.sent;
        if (flood_.on_frame)
          flood_.on_frame(step_, f);
      }
    }
    quota_ -= n;
  }
  hal::CanBus& inner_;
  hal::CanBus& port_;
  hal::CanBus& mirror_;
  RandomFlood& flood_;
  std::mt19937_64 rng_;
  std::uint64_t quota_ = 0;
  std::uint64_t sends_ = 0;
  std::uint64_t last_step_sends_ = 16;
  std::size_t step_ = 0;
};

}  // namespace

std::string failsafe_cause_text(std::uint8_t causes) {
  std::string out;
  for (const auto& [bit, name] : firmware::kFailsafeCauseNames) {
    if ((causes & bit) != 0)
      out += (out.empty() ? "" : "+") + std::string(name);
  }
  return out;
}

namespace {
/// Empty when the scenario's sample period equals the firmware's loop period and is a whole
/// number of node ticks; else the error.
std::string period_mismatch(const ScenarioConfig& scenario, const NodeConfig& node,
                            const firmware::FirmwareConfig& fw, TimeNs period_ns) {
  if (std::llround(fw.loop.period_ms * 1e6) != period_ns) {
    return "firmware loop.period_ms (" + std::to_string(fw.loop.period_ms) +
           ") differs from the scenario's sample period (" +
           std::to_string(scenario.sim.sample_period_s * 1e3) + " ms)";
  }
  if (period_ns % s_to_ns(node.tick_ms * 1e-3) != 0) {
    return "the scenario's sample period is not a whole number of clock.tick_ms";
  }
  return {};
}

/// One step of the random flood's comparison: the shadow firmware (the simulator's frames only)
/// steps, its mirror queue is drained, and its mode, tracking, arming and setpoints are set beside
/// the flooded firmware's.
RandomFlood::Step compare_with_shadow(bool stepped, firmware::LockstepDriver& shadow_driver,
                                      hal::VirtualBusNode& mirror_port,
                                      const firmware::CanAdapter& loop,
                                      const firmware::CanAdapter& shadow) {
  RandomFlood::Step fs;
  fs.stepped = stepped;
  fs.shadow_stepped = shadow_driver.poll_and_step().stepped;
  hal::RxFrame discard;
  while (mirror_port.receive(discard)) {
  }
  const firmware::StepReport& a = loop.last();
  const firmware::StepReport& b = shadow.last();
  fs.mode = static_cast<std::uint8_t>(a.mode);
  fs.shadow_mode = static_cast<std::uint8_t>(b.mode);
  fs.tracking = a.tracking;
  fs.shadow_tracking = b.tracking;
  fs.armed = a.setpoints_armed;
  fs.shadow_armed = b.setpoints_armed;
  const Eigen::Index nt = std::min(a.allocation.thrust_n.size(), b.allocation.thrust_n.size());
  for (Eigen::Index i = 0; i < nt; ++i) {
    const double ta = a.setpoints_armed ? a.allocation.thrust_n[i] : 0.0;
    const double tb = b.setpoints_armed ? b.allocation.thrust_n[i] : 0.0;
    fs.setpoint_diff_n = std::max(fs.setpoint_diff_n, std::abs(ta - tb));
  }
  return fs;
}

/// The firmware's first failsafe entry (time and causes) into outcome, once.
void note_first_failsafe(const firmware::CanAdapter& loop, TimeNs t, FirmwareOutcome* outcome) {
  if (outcome != nullptr && !outcome->failsafe &&
      loop.modes().mode() == firmware::Mode::kFailsafe) {
    outcome->failsafe = true;
    outcome->failsafe_at_s = static_cast<double>(t) * 1e-9;
    outcome->failsafe_causes = loop.modes().failsafe_causes();
  }
}

/// The firmware's end-of-run counters into outcome: failsafes, policy triggers, refusals, the
/// authority's honoured commands and Sync checks, receive rejections, late and gated samples.
void fill_outcome(const firmware::CanAdapter& loop, FirmwareOutcome& outcome) {
  outcome.failsafe_entries = loop.modes().counters().failsafe_entries;
  outcome.policy_triggers = loop.core().counters().uncertainty_triggers;
  outcome.policy_first_s = loop.core().counters().uncertainty_first_s;
  outcome.commands_rejected = loop.modes().counters().commands_rejected;
  const firmware::AuthorityCounters& ac = loop.core().authority().counters();
  outcome.disarms_honoured = ac.disarms_honoured;
  outcome.holds_honoured = ac.holds_honoured;
  outcome.sync_authenticated = ac.sync_authenticated;
  outcome.sync_bad_mac = ac.sync_bad_mac;
  outcome.sync_unauthenticated = ac.sync_unauthenticated;
  outcome.rx_rejected = loop.receiver().rejected_total();
  outcome.rx_reserved_bits = loop.receiver().rejected(proto::RejectReason::kReservedBits);
  outcome.rx_counter_retracted = loop.receiver().retracted();
  const firmware::NavCounters& nav = loop.front_end().nav_filter().counters();
  for (std::size_t i = 0; i < firmware::kNavAidCount; ++i) {
    outcome.late_drops += nav.rejected_late[i];
    outcome.gate_rejects += nav.rejected_gate[i];
  }
}
}  // namespace

namespace {
/// The random flood's share per step and the virtual bus it needs: a step's flood waits in the
/// receivers' queues until they read it, so the queues hold two steps' share and the usual 512.
struct FloodPlan {
  bool flooding = false;
  std::size_t first_step = 0;  ///< the first step that carries flood frames
  std::uint64_t per_step = 0;  ///< flood frames per step (the total spread over the steps left)
  hal::VirtualBusConfig bus;
};

FloodPlan plan_flood(const ScenarioConfig& scenario, std::size_t n, const RandomFlood* flood) {
  FloodPlan p;
  p.flooding = flood != nullptr && flood->frames > 0 && !flood->ids.empty();
  p.first_step = static_cast<std::size_t>(
      p.flooding ? std::max(0.0, std::ceil(flood->start_s / scenario.sim.sample_period_s)) : 0.0);
  const std::uint64_t flood_steps = p.first_step < n ? n - p.first_step : 0;
  p.per_step = p.flooding && flood_steps > 0 ? (flood->frames + flood_steps - 1) / flood_steps : 0;
  p.bus.max_nodes = p.flooding ? 3 : 2;
  if (p.flooding) {
    const auto flood_queue = static_cast<std::size_t>(2 * p.per_step + 512);
    p.bus.rx_queue_capacity = std::max(p.bus.rx_queue_capacity, flood_queue);
    p.bus.tx_queue_capacity = std::max(p.bus.tx_queue_capacity, flood_queue);
  }
  return p;
}

/// Sets the lock-step time on both virtual buses and the traffic log.
void set_bus_time(hal::VirtualBus& vbus, hal::VirtualBus& shadow_bus, TrafficLog& log, TimeNs t) {
  vbus.set_time_ns(t);
  shadow_bus.set_time_ns(t);
  if (log.bus)
    log.bus->set_time_ns(t);
}

/// What the lock-step loop drives: the buses and the log (their time), the plant node, the
/// firmware and its driver; with a flood, the flooding bus and the shadow firmware (else null).
struct StepRig {
  hal::VirtualBus& vbus;
  hal::VirtualBus& shadow_bus;
  TrafficLog& log;
  SimCanNode& sim;
  firmware::CanAdapter& loop;
  firmware::LockstepDriver& driver;
  FloodingBus* flooding_bus = nullptr;
  firmware::CanAdapter* shadow = nullptr;
  firmware::LockstepDriver* shadow_driver = nullptr;
  hal::VirtualBusNode* mirror_port = nullptr;
};

/// The n lock-step steps: per step the node's frames and Sync (with the step's flood share),
/// the firmware's step (a missed one counted), the shadow's comparison, the node's receive of the
/// setpoints, a row with the firmware's estimate; ends early when the plant's pose is not finite.
void run_steps(const ScenarioConfig& scenario, const NodeConfig& node, TimeNs period_ns,
               std::size_t n, const FloodPlan& plan, StepRig& rig, RandomFlood* flood,
               FirmwareOutcome* outcome, CanRunResult& result) {
  SimCanNode& sim = rig.sim;
  firmware::CanAdapter& loop = rig.loop;
  for (std::size_t k = 0; k < n; ++k) {
    const TimeNs t = static_cast<TimeNs>(k) * period_ns;
    set_bus_time(rig.vbus, rig.shadow_bus, rig.log, t);
    const auto idx = static_cast<std::uint32_t>(k);
    if (rig.flooding_bus != nullptr) {
      const std::uint64_t left = flood->frames > flood->sent ? flood->frames - flood->sent : 0;
      rig.flooding_bus->begin_step(k >= plan.first_step ? std::min(left, plan.per_step) : 0, k);
    }
    sim.emit(t, true, idx);
    if (rig.flooding_bus != nullptr)
      rig.flooding_bus->end_step();
    const bool stepped = rig.driver.poll_and_step().stepped;
    if (!stepped) {
      ++result.missed_steps;
    }
    if (rig.shadow != nullptr && rig.shadow_driver != nullptr && rig.mirror_port != nullptr) {
      flood->steps.push_back(
          compare_with_shadow(stepped, *rig.shadow_driver, *rig.mirror_port, loop, *rig.shadow));
      if (flood->observe)
        flood->observe(k, loop, *rig.shadow);
    }
    if (!sim.receive(t, idx))
      ++result.missed_steps;
    result.steps.push_back(sim::can_node::make_step_row(scenario, node, sim, t));
    add_estimate(loop.last(), result.steps.back());
    note_first_failsafe(loop, t, outcome);
    if (!sim.truth().pose.allFinite())
      break;
    sim.advance_to(t + period_ns);
  }
}

/// The run's end: the node's frame counters, the firmware's outcome counters, the run's metrics
/// and the firmware's summary, fusion, lag and bus-trust lines into result.
void finish_one_process(const ScenarioConfig& scenario, const NodeConfig& node,
                        const SimCanNode& sim, const firmware::CanAdapter& loop,
                        FirmwareOutcome* outcome, CanRunResult& result) {
  result.frames_sent = sim.counters().frames_sent;
  result.setpoint_frames = sim.counters().setpoint_frames;
  result.free_running_samples = sim.counters().free_running_samples;
  if (outcome != nullptr) {
    fill_outcome(loop, *outcome);
  }
  sim::can_node::compute_run_metrics(scenario, node, result);
  result.firmware_report = firmware::navigation_summary(loop.core());
  result.firmware_lines = firmware::fusion_summary_lines(loop) +
                          firmware::thruster_lag_summary(loop.thruster_model()) +
                          firmware::bus_trust_summary(loop);
  result.firmware_warnings = firmware::fusion_warning_lines(loop);
}
}  // namespace

CanRunResult run_one_process(const ScenarioConfig& scenario, const NodeConfig& node,
                             firmware::FirmwareConfig fw, const CanRunOptions& options,
                             FirmwareOutcome* outcome, RandomFlood* flood) {
  CanRunResult result;
  const TimeNs period_ns = s_to_ns(scenario.sim.sample_period_s);
  if (std::string error = period_mismatch(scenario, node, fw, period_ns); !error.empty()) {
    result.error = std::move(error);
    return result;
  }
  fw.trajectory = scenario.trajectory;

  const std::size_t n = sim::sample_count(scenario.sim);
  const FloodPlan plan = plan_flood(scenario, n, flood);
  const bool flooding = plan.flooding;
  const hal::VirtualBusConfig& vcfg = plan.bus;
  hal::VirtualBus vbus(vcfg);
  hal::VirtualBusNode* sim_port = vbus.attach();
  hal::VirtualBusNode* fw_port = vbus.attach();
  hal::VirtualBusNode* flood_port = flooding ? vbus.attach() : nullptr;
  TrafficLog log;
  if (!sim::can_node::open_traffic_log(options.log_path, *sim_port, "vcan0", 0, log, result.error))
    return result;
  // The plant's bus: the logging wrapper when a log is open, else its port itself.
  hal::CanBus* const sim_bus_ptr =
      log.bus ? static_cast<hal::CanBus*>(log.bus.get()) : static_cast<hal::CanBus*>(sim_port);
  // The shadow firmware (RandomFlood): the same configuration on a bus that carries the
  // simulator's frames only.
  hal::VirtualBusConfig shadow_cfg;
  shadow_cfg.max_nodes = 2;
  shadow_cfg.rx_queue_capacity = vcfg.rx_queue_capacity;
  shadow_cfg.tx_queue_capacity = vcfg.tx_queue_capacity;
  hal::VirtualBus shadow_bus(shadow_cfg);
  hal::VirtualBusNode* mirror_port = flooding ? shadow_bus.attach() : nullptr;
  hal::VirtualBusNode* shadow_port = flooding ? shadow_bus.attach() : nullptr;
  std::optional<firmware::CanAdapter> shadow;
  std::optional<firmware::LockstepDriver> shadow_driver;
  std::optional<FloodingBus> flooding_bus;
  if (flooding) {
    flood->sent = 0;
    flood->steps.clear();
    flood->steps.reserve(n);
    flooding_bus.emplace(*sim_bus_ptr, *flood_port, *mirror_port, *flood);
    shadow.emplace(fw, *shadow_port);
    shadow->set_lockstep_bus_stamps(true);
    shadow_driver.emplace(*shadow);
  }
  hal::CanBus& sim_bus = flooding_bus ? static_cast<hal::CanBus&>(*flooding_bus) : *sim_bus_ptr;

  SimCanNode sim(scenario, node, fw.allocation, sim_bus, 0);
  firmware::CanAdapter loop(fw, *fw_port);
  // Each sensor frame reaches the bus at its release time, as it would on a real bus, so a
  // receive-stamped sensor sees its true reception time (docs/firmware.md, "Time base").
  sim.set_release_clock([&vbus, &log, &shadow_bus](TimeNs release_ns) {
    set_bus_time(vbus, shadow_bus, log, release_ns);
  });
  loop.set_lockstep_bus_stamps(true);
  firmware::LockstepDriver driver(loop);  // the one lock-step driver (firmware/lockstep.hpp)

  result.steps.reserve(n);
  StepRig rig{vbus,
              shadow_bus,
              log,
              sim,
              loop,
              driver,
              flooding_bus ? &*flooding_bus : nullptr,
              shadow ? &*shadow : nullptr,
              shadow_driver ? &*shadow_driver : nullptr,
              mirror_port};
  run_steps(scenario, node, period_ns, n, plan, rig, flood, outcome, result);
  log.writer.flush();
  finish_one_process(scenario, node, sim, loop, outcome, result);
  result.ok = true;
  return result;
}

}  // namespace auv::sitl
