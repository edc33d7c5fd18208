#include "auv/sitl/one_process_run.hpp"

#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "auv/firmware/firmware_loop.hpp"
#include "auv/firmware/lockstep.hpp"
#include "auv/firmware/summary.hpp"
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
                             FirmwareOutcome* outcome) {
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
  vcfg.max_nodes = 2;
  hal::VirtualBus vbus(vcfg);
  hal::VirtualBusNode* sim_port = vbus.attach();
  hal::VirtualBusNode* fw_port = vbus.attach();
  TrafficLog log;
  if (!sim::can_node::open_traffic_log(options.log_path, *sim_port, "vcan0", 0, log, result.error))
    return result;
  // The plant's bus: the logging wrapper when a log is open, else its port itself.
  hal::CanBus* const sim_bus_ptr =
      log.bus ? static_cast<hal::CanBus*>(log.bus.get()) : static_cast<hal::CanBus*>(sim_port);
  hal::CanBus& sim_bus = *sim_bus_ptr;

  SimCanNode sim(scenario, node, fw.allocation, sim_bus, 0);
  firmware::FirmwareLoop loop(fw, *fw_port);
  // Each sensor frame reaches the bus at its release time, as it would on a real bus, so a
  // receive-stamped sensor sees its true reception time (docs/firmware.md, "Time base").
  sim.set_release_clock([&vbus, &log](TimeNs release_ns) {
    vbus.set_time_ns(release_ns);
    if (log.bus)
      log.bus->set_time_ns(release_ns);
  });
  loop.set_lockstep_bus_stamps(true);
  firmware::LockstepDriver driver(loop);  // the one lock-step driver (firmware/lockstep.hpp)

  const std::size_t n = sim::sample_count(scenario.sim);
  result.steps.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const TimeNs t = static_cast<TimeNs>(k) * period_ns;
    vbus.set_time_ns(t);
    if (log.bus)
      log.bus->set_time_ns(t);
    const auto idx = static_cast<std::uint32_t>(k);
    sim.emit(t, true, idx);
    if (!driver.poll_and_step().stepped) {
      ++result.missed_steps;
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
