// The one-process software-in-the-loop run: the simulator's CAN node (sim_host/can_node) and the
// firmware's CanAdapter on one in-process virtual bus, in lock-step. Only frames cross between
// them, as on the vehicle; the firmware's state estimate of each step is recorded beside the truth
// (it is not on the wire). Host code.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "auv/firmware/core/config.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/node_config.hpp"
#include "auv/sim/scenario.hpp"

namespace auv::firmware {
class CanAdapter;
}
namespace auv::proto {
struct CanFrame;
}

namespace auv::sitl {

/// What the firmware itself reports about a one-process run (not on the wire): whether and why
/// it entered the failsafe, the commands it refused and the measurements its navigation filter
/// dropped.
struct FirmwareOutcome {
  bool failsafe = false;             ///< entered the failsafe at least once
  double failsafe_at_s = -1.0;       ///< simulation time of the first step in failsafe (< 0: never)
  std::uint8_t failsafe_causes = 0;  ///< ModeManager::failsafe_causes() at that step (bits)
  std::uint32_t failsafe_entries = 0;
  std::uint32_t commands_rejected = 0;  ///< ModeManager: refused commands (arm while unhealthy...)
  std::uint64_t late_drops = 0;         ///< NavCounters::rejected_late, every aid
  std::uint64_t gate_rejects = 0;       ///< NavCounters::rejected_gate, every aid
  std::uint64_t policy_triggers = 0;    ///< CoreCounters::uncertainty_triggers
  double policy_first_s = -1.0;         ///< CoreCounters::uncertainty_first_s (< 0: never)
  std::uint64_t disarms_honoured = 0;   ///< AuthorityCounters: disarm Commands applied
  std::uint64_t holds_honoured = 0;     ///< AuthorityCounters: hold Commands applied
  std::uint64_t rx_rejected = 0;        ///< the firmware's receiver: frames refused, any reason
  std::uint64_t rx_reserved_bits = 0;   ///< of those, refused for a reserved bit set
  std::uint64_t rx_counter_retracted = 0;  ///< counter verdicts withdrawn (LinkReceiver::retract)
  std::uint64_t sync_authenticated = 0;    ///< AuthorityCounters (authenticated mode)
  std::uint64_t sync_bad_mac = 0;
  std::uint64_t sync_unauthenticated = 0;
};

/// A random flood on the virtual bus (docs/testing.md, "The in-process random flood"): a third
/// node sends `frames` frames of 8 random bytes on `ids` (each frame one of them at random), from
/// the first step at or after start_s to the end, spread evenly over the steps and interleaved
/// with the simulator's own frames (a random count before each of its frames, so that flood
/// frames fall between a Sync and its SyncAuth too). Deterministic for a given seed.
///
/// Beside the flooded firmware runs a shadow: a second CanAdapter with the same configuration
/// that receives the simulator's frames only (on a bus of its own, its transmissions go nowhere).
/// Both see the same plant, so the step-by-step difference between their outputs is exactly what
/// the flood did (forged frames accepted, genuine ones lost), free of the closed loop's own
/// sensitivity (a run that lost one genuine sample differs from the clean run by hundreds of N
/// at some steps later on, the vehicle a few mm off). Needs a fixed authority.nonce_seed (both
/// must issue the same arm challenge).
struct RandomFlood {
  std::uint64_t frames = 0;
  std::uint64_t seed = 1;
  double start_s = 0.0;
  std::vector<std::uint32_t> ids;
  std::uint64_t sent = 0;  ///< out: flood frames the bus carried
  /// out, per simulation step: the flooded firmware's and the shadow's latest step.
  struct Step {
    bool stepped = false;         ///< the flooded firmware stepped (on its Sync)
    bool shadow_stepped = false;  ///< the shadow stepped
    std::uint8_t mode = 0;        ///< firmware::Mode of the flooded firmware
    std::uint8_t shadow_mode = 0;
    bool tracking = false;
    bool shadow_tracking = false;
    bool armed = false;  ///< setpoints_armed
    bool shadow_armed = false;
    double setpoint_diff_n = 0.0;  ///< largest |thrust - shadow thrust| over the thrusters
  };
  std::vector<Step> steps;
  /// Optional diagnostics: after every step, the flooded firmware and its shadow.
  std::function<void(std::size_t step, const firmware::CanAdapter& flooded,
                     const firmware::CanAdapter& shadow)>
      observe;
  /// Optional diagnostics: every flood frame the bus carried, with the step it went out in.
  std::function<void(std::size_t step, const proto::CanFrame& frame)> on_frame;
  /// Optional diagnostics: every frame of the simulator's, with the step it went out in.
  std::function<void(std::size_t step, const proto::CanFrame& frame)> on_sim_frame;
};

/// "sensor", "topside_heartbeat+sensor", "" for no cause (firmware::kFailsafeCauseNames, in bit
/// order).
std::string failsafe_cause_text(std::uint8_t causes);

/// Runs `scenario` with the firmware inside this process on the virtual bus, in lock-step; the
/// plant's thrusters are fw.allocation (the vehicle description the firmware read). The
/// firmware's period must equal the scenario's Ts; its trajectory is replaced by the scenario's.
/// options.interface and options.realtime are not used (always virtual, lock-step).
sim::can_node::CanRunResult run_one_process(const sim::ScenarioConfig& scenario,
                                            const sim::can_node::NodeConfig& node,
                                            firmware::FirmwareConfig fw,
                                            const sim::can_node::CanRunOptions& options,
                                            FirmwareOutcome* outcome = nullptr,
                                            RandomFlood* flood = nullptr);

}  // namespace auv::sitl
