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

CanRunResult run_one_process(const ScenarioConfig& scenario, const NodeConfig& node,
                             firmware::FirmwareConfig fw, const CanRunOptions& options,
                             FirmwareOutcome* outcome, RandomFlood* flood) {
  CanRunResult result;
  const TimeNs period_ns = s_to_ns(scenario.sim.sample_period_s);
  if (std::llround(fw.loop.period_ms * 1e6) != period_ns) {
    result.error = "firmware loop.period_ms (" + std::to_string(fw.loop.period_ms) +
                   ") differs from the scenario's sample period (" +
                   std::to_string(scenario.sim.sample_period_s * 1e3) + " ms)";
    return result;
  }
  if (period_ns % s_to_ns(node.tick_ms * 1e-3) != 0) {
    result.error = "the scenario's sample period is not a whole number of clock.tick_ms";
    return result;
  }
  fw.trajectory = scenario.trajectory;

  hal::VirtualBusConfig vcfg;
  const bool flooding = flood != nullptr && flood->frames > 0 && !flood->ids.empty();
  const std::size_t n = sim::sample_count(scenario.sim);
  const auto flood_first = static_cast<std::size_t>(
      flooding ? std::max(0.0, std::ceil(flood->start_s / scenario.sim.sample_period_s)) : 0.0);
  const std::uint64_t flood_steps = flood_first < n ? n - flood_first : 0;
  const std::uint64_t flood_per_step =
      flooding && flood_steps > 0 ? (flood->frames + flood_steps - 1) / flood_steps : 0;
  vcfg.max_nodes = flooding ? 3 : 2;
  if (flooding) {  // a step's flood waits in the receivers' queues until they read it
    const auto flood_queue = static_cast<std::size_t>(2 * flood_per_step + 512);
    vcfg.rx_queue_capacity = std::max(vcfg.rx_queue_capacity, flood_queue);
    vcfg.tx_queue_capacity = std::max(vcfg.tx_queue_capacity, flood_queue);
  }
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
    vbus.set_time_ns(release_ns);
    shadow_bus.set_time_ns(release_ns);
    if (log.bus)
      log.bus->set_time_ns(release_ns);
  });
  loop.set_lockstep_bus_stamps(true);
  firmware::LockstepDriver driver(loop);  // the one lock-step driver (firmware/lockstep.hpp)

  result.steps.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const TimeNs t = static_cast<TimeNs>(k) * period_ns;
    vbus.set_time_ns(t);
    shadow_bus.set_time_ns(t);
    if (log.bus)
      log.bus->set_time_ns(t);
    const auto idx = static_cast<std::uint32_t>(k);
    if (flooding_bus) {
      const std::uint64_t left = flood->frames > flood->sent ? flood->frames - flood->sent : 0;
      flooding_bus->begin_step(k >= flood_first ? std::min(left, flood_per_step) : 0, k);
    }
    sim.emit(t, true, idx);
    if (flooding_bus)
      flooding_bus->end_step();
    const bool stepped = driver.poll_and_step().stepped;
    if (!stepped) {
      ++result.missed_steps;
    }
    if (shadow && shadow_driver && mirror_port != nullptr) {
      RandomFlood::Step fs;
      fs.stepped = stepped;
      fs.shadow_stepped = shadow_driver->poll_and_step().stepped;
      hal::RxFrame discard;
      while (mirror_port->receive(discard)) {
      }
      const firmware::StepReport& a = loop.last();
      const firmware::StepReport& b = shadow->last();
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
      flood->steps.push_back(fs);
      if (flood->observe)
        flood->observe(k, loop, *shadow);
    }
    if (!sim.receive(t, idx))
      ++result.missed_steps;
    result.steps.push_back(sim::can_node::make_step_row(scenario, node, sim, t));
    add_estimate(loop.last(), result.steps.back());
    if (outcome != nullptr && !outcome->failsafe &&
        loop.modes().mode() == firmware::Mode::kFailsafe) {
      outcome->failsafe = true;
      outcome->failsafe_at_s = static_cast<double>(t) * 1e-9;
      outcome->failsafe_causes = loop.modes().failsafe_causes();
    }
    if (!sim.truth().pose.allFinite())
      break;
    sim.advance_to(t + period_ns);
  }
  log.writer.flush();
  result.frames_sent = sim.counters().frames_sent;
  result.setpoint_frames = sim.counters().setpoint_frames;
  result.free_running_samples = sim.counters().free_running_samples;
  if (outcome != nullptr) {
    outcome->failsafe_entries = loop.modes().counters().failsafe_entries;
    outcome->policy_triggers = loop.core().counters().uncertainty_triggers;
    outcome->policy_first_s = loop.core().counters().uncertainty_first_s;
    outcome->commands_rejected = loop.modes().counters().commands_rejected;
    const firmware::AuthorityCounters& ac = loop.core().authority().counters();
    outcome->disarms_honoured = ac.disarms_honoured;
    outcome->holds_honoured = ac.holds_honoured;
    outcome->sync_authenticated = ac.sync_authenticated;
    outcome->sync_bad_mac = ac.sync_bad_mac;
    outcome->sync_unauthenticated = ac.sync_unauthenticated;
    outcome->rx_rejected = loop.receiver().rejected_total();
    const firmware::NavCounters& nav = loop.front_end().nav_filter().counters();
    for (std::size_t i = 0; i < firmware::kNavAidCount; ++i) {
      outcome->late_drops += nav.rejected_late[i];
      outcome->gate_rejects += nav.rejected_gate[i];
    }
  }
  sim::can_node::compute_run_metrics(scenario, node, result);
  result.firmware_report = firmware::navigation_summary(loop.core());
  result.firmware_lines = firmware::fusion_summary_lines(loop) +
                          firmware::thruster_lag_summary(loop.thruster_model()) +
                          firmware::bus_trust_summary(loop);
  result.firmware_warnings = firmware::fusion_warning_lines(loop);
  result.ok = true;
  return result;
}

}  // namespace auv::sitl
