// Runs of the simulator over CAN: the one-process run (simulator node and FirmwareLoop on the
// in-process virtual bus, lock-step) and the simulator side of two-process runs over SocketCAN
// (lock-step Sync master, or its own real-time clock). Host code.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "auv/firmware/config.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::sim::can_node {

struct CanRunOptions {
  std::string interface = "virtual";  ///< "virtual" = one process; else SocketCAN name
  bool realtime = false;              ///< SocketCAN only: own real-time clock, no Sync
  std::string log_path;               ///< candump log of all traffic ("" = none)
  std::string csv_path;               ///< per-step truth, reference, error, setpoints ("" = none)
  double wait_firmware_s = 10.0;      ///< two-process lock-step: wait for auv-fw's heartbeat
  double step_timeout_s = 2.0;        ///< two-process lock-step: wait for each step's answer
};

/// One row per control period.
struct CanRunStep {
  double t_s = 0.0;
  control::Vec4 truth = control::Vec4::Zero();
  control::Vec4 reference = control::Vec4::Zero();  ///< zeta1_d (zero before trajectory start)
  control::Vec4 error = control::Vec4::Zero();      ///< reference - truth, yaw wrapped
  std::array<double, 8> setpoints_n{};
  std::uint8_t firmware_mode = 0;  ///< ControllerStatus mode on the wire
  bool tracking = false;           ///< trajectory running (t >= start)
};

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
  std::uint64_t frames_sent = 0;
  std::uint64_t setpoint_frames = 0;
};

/// The firmware runs inside this process on the virtual bus, in lock-step. The firmware's
/// period must equal the scenario's Ts; its trajectory is replaced by the scenario's.
CanRunResult run_one_process(const ScenarioConfig& scenario, const NodeConfig& node,
                             firmware::FirmwareConfig fw, const CanRunOptions& options);

/// The simulator side only, over SocketCAN; auv-fw runs as another process on the same bus.
CanRunResult run_socketcan(const ScenarioConfig& scenario, const NodeConfig& node,
                           const firmware::AllocationConfig& geometry,
                           const CanRunOptions& options);

/// Writes the steps as CSV. false with a message on an I/O error.
bool write_steps_csv(const std::string& path, const std::vector<CanRunStep>& steps,
                     std::string& error);

}  // namespace auv::sim::can_node
