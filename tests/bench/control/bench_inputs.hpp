// Recorded (reference, state) inputs for benchmarking controller steps on realistic data.
#pragma once

#include <array>
#include <cstddef>

#include "auv/control/controller.hpp"

namespace auv::bench {

inline constexpr std::size_t kRecordedSteps = 1024;

struct RecordedInputs {
  std::array<control::ReferenceSample, kRecordedSteps> ref{};
  std::array<control::StateEstimate, kRecordedSteps> state{};
};

/// Closed loop of `kind` on the paper's spiral at dt_s = 50 ms with the paper's disturbances
/// (a small RK4 plant), recorded step by step. Not real-time: builds the data once.
void record_inputs(control::ControllerKind kind, RecordedInputs& out);

/// Default config of `kind` at 50 ms with h = 200 ms (what the benchmarks time).
control::ControllerConfig bench_config(control::ControllerKind kind);

}  // namespace auv::bench
