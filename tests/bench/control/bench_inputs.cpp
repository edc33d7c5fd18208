#include "bench_inputs.hpp"

#include <cmath>
#include <numbers>

#include "auv/control/reference.hpp"
#include "auv/control/tracking_controller.hpp"
#include "plant4dof.hpp"

namespace auv::bench {

using control::Vec4;

control::ControllerConfig bench_config(control::ControllerKind kind) {
  control::ControllerConfig cfg;
  cfg.kind = kind;
  cfg.dt_s = 0.05;
  cfg.tde_delay_s = 0.2;
  return cfg;
}

void record_inputs(control::ControllerKind kind, RecordedInputs& out) {
  const control::ControllerConfig cfg = bench_config(kind);
  control::TrackingController c(cfg);
  test::Plant4Dof plant(cfg.model);
  const control::TrajectoryConfig traj;
  for (std::size_t k = 0; k < kRecordedSteps; ++k) {
    const double t = static_cast<double>(k) * cfg.dt_s;
    out.ref[k] = control::sample_trajectory(traj, t);
    out.state[k] = plant.state();
    const control::ControlOutput u = c.update(out.ref[k], out.state[k]);
    const double w = 2.0 * std::numbers::pi * 10.0;
    const Vec4 rho =
        (Vec4() << -3.0, 2.0 * std::cos(w * t), -5.0, 3.0 * std::sin(w * t)).finished();
    plant.step(u.force, rho, cfg.dt_s);
  }
}

}  // namespace auv::bench
