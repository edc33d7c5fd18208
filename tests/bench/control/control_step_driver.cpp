// control_step_driver KIND STEPS: runs STEPS updates of one law over recorded inputs, for
// instruction counts under callgrind. Prints the kind, the step count and a checksum.
//   valgrind --tool=callgrind --toggle-collect='*TrackingController::update*'
//            control_step_driver gsta_tde 10000
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "auv/control/tracking_controller.hpp"
#include "bench_inputs.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s full_model|nominal_gsta|gsta_tde|pid STEPS\n", argv[0]);
    return 2;
  }
  auv::control::ControllerKind kind{};
  if (!auv::control::parse_controller_kind(argv[1], kind)) {
    std::fprintf(stderr, "unknown controller kind '%s'\n", argv[1]);
    return 2;
  }
  char* end = nullptr;
  const long steps = std::strtol(argv[2], &end, 10);
  if (end == argv[2] || *end != '\0' || steps <= 0) {
    std::fprintf(stderr, "STEPS must be a positive integer, got '%s'\n", argv[2]);
    return 2;
  }
  static auv::bench::RecordedInputs inputs;
  auv::bench::record_inputs(kind, inputs);
  auv::control::TrackingController c(auv::bench::bench_config(kind));
  double checksum = 0.0;
  for (long i = 0; i < steps; ++i) {
    const std::size_t k = static_cast<std::size_t>(i) % auv::bench::kRecordedSteps;
    if (k == 0) {
      c.reset();  // replay the recorded closed loop from its start, integrators included
    }
    checksum += c.update(inputs.ref[k], inputs.state[k]).force.sum();
  }
  std::printf("%s steps=%ld checksum=%.6e\n", argv[1], steps, checksum);
  return 0;
}
