// The simulator as a bench plant (docs/simulator.md, "Free surface"): a free surface the disarmed
// vehicle floats at, arming after ten minutes, the two-process runs' streamed rows scored as the
// stored rows are, and memory that stays flat over an hour of the real-time plant loop.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/messages.hpp"
#include "auv/sim/can_node/can_run.hpp"
#include "auv/sim/can_node/sim_can_node.hpp"
#include "auv/sim/plant.hpp"
#include "auv/sitl/can_case.hpp"

namespace {

namespace can_node = auv::sim::can_node;
using can_node::TimeNs;

const std::string kScenario = std::string(AUV_SIM_SCENARIO_DIR) + "/spiral_disturbed_ts50.toml";
const std::string kFw = AUV_FW_DEFAULT_CONFIG;
const std::string kNode = AUV_SIM_CAN_DEFAULT_NODE_CONFIG;
constexpr TimeNs kS = 1'000'000'000;

auv::sitl::CanCaseSetup load(const std::vector<std::string>& overrides) {
  auv::sitl::CanCaseSetup s;
  std::string err;
  EXPECT_TRUE(auv::sitl::load_can_case(kScenario, kFw, kNode, overrides, s, err)) << err;
  return s;
}

/// Resident set size of this process (bytes), from /proc/self/statm.
long rss_bytes() {
  std::ifstream in("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  in >> pages_total >> pages_resident;
  return pages_resident * sysconf(_SC_PAGESIZE);
}

// The heave force of the free surface: none while the hull is under water (the paper's model
// exactly), the whole weight m g with the hull out of it, linear in between; a positively
// buoyant vehicle's equilibrium is a few millimetres of hull above the water.
TEST(FreeSurface, BuoyancyFallsWithTheSubmergedFraction) {
  auv::sim::FreeSurface fs;
  fs.enabled = true;
  const auv::control::VehicleParams p;  // W = -5 N
  const double mg = fs.dry_mass_kg * fs.gravity_m_s2;
  EXPECT_EQ(auv::sim::surface_heave_force_n(fs, p, fs.z_m + 0.5 * fs.hull_height_m), 0.0);
  EXPECT_EQ(auv::sim::surface_heave_force_n(fs, p, 0.0), 0.0);
  EXPECT_NEAR(auv::sim::surface_heave_force_n(fs, p, fs.z_m), 0.5 * (mg + 5.0), 1e-9);
  EXPECT_NEAR(auv::sim::surface_heave_force_n(fs, p, fs.z_m - 5.0) + p.buoyancy_w_n, mg, 1e-9);
  fs.enabled = false;
  EXPECT_EQ(auv::sim::surface_heave_force_n(fs, p, -100.0), 0.0);
}

// Disarmed (no thrust) for ten minutes the vehicle rises from the start and floats at the
// surface: its depth settles at the equilibrium, never above the firmware's depth envelope
// (auv-fw.toml depth_min_m = -2 m); without the surface it rose 2.85 m in 40 s.
TEST(BenchPlant, DisarmedVehicleFloatsAtTheSurfaceForTenMinutes) {
  auv::sitl::CanCaseSetup s = load({});
  s.node.arm_at_s = -1.0;
  s.node.start_trajectory_at_s = -1.0;
  auv::hal::VirtualBus bus;
  auv::hal::VirtualBusNode* port = bus.attach();
  auv::hal::VirtualBusNode* other = bus.attach();
  can_node::SimCanNode sim(s.scenario, s.node, s.fw.allocation, *port, 0);
  can_node::RowRecorder rec(s.scenario, s.node);
  can_node::RowSink sink;
  sink.recorder = &rec;
  const TimeNs period = static_cast<TimeNs>(std::llround(s.scenario.sim.sample_period_s * 1e9));
  TimeNs next_row = 0;
  double min_z = 0.0;
  for (TimeNs t = 0; t < 600 * kS; t += sim.tick_ns()) {
    can_node::realtime_tick(s.scenario, s.node, sim, t, period, next_row, sink);
    auv::hal::RxFrame rx;
    while (other->receive(rx)) {
    }
    min_z = std::min(min_z, sim.truth().pose[2]);
  }
  const auv::sim::FreeSurface& fs = s.scenario.surface;
  const double full_buoyancy_n = fs.dry_mass_kg * fs.gravity_m_s2 - s.scenario.plant.buoyancy_w_n;
  const double z_eq = fs.z_m + 0.5 * fs.hull_height_m +
                      fs.hull_height_m * s.scenario.plant.buoyancy_w_n / full_buoyancy_n;
  EXPECT_NEAR(sim.truth().pose[2], z_eq, 2e-3);
  EXPECT_GT(min_z, -2.0 + 0.5);  // well inside the depth envelope
  EXPECT_LT(std::abs(sim.truth().body_vel[2]), 1e-3);
}

// The bench session the issue asks for: the vehicle floats for ten minutes, is then armed and
// starts the trajectory, and tracks it with no failsafe and no refused command.
TEST(BenchPlant, ArmsAndTracksAfterTenMinutesAtTheSurface) {
  const auv::sitl::CanCaseSetup s =
      load({"sim.duration_s=630.0", "disturbance.start_s=620.0", "node.topside.arm_at_s=600.0",
            "node.topside.start_trajectory_at_s=601.0"});
  const auv::sitl::CanEvaluation e = auv::sitl::run_can_case(s, can_node::CanRunOptions{});
  ASSERT_TRUE(e.run.ok) << e.run.error;
  EXPECT_FALSE(e.firmware.failsafe) << auv::sitl::failsafe_cause_text(e.firmware.failsafe_causes);
  EXPECT_EQ(e.firmware.commands_rejected, 0U);
  EXPECT_NEAR(e.run.firmware_start_s, 601.0, 0.2);
  EXPECT_GT(e.tracking_steps, 500U);
  ASSERT_TRUE(std::isfinite(e.run.position_rms_m));
  EXPECT_LT(e.run.position_rms_m, 0.2);
}

// The streamed rows (RowRecorder, two-process runs) give the scores compute_run_metrics() gives
// over the same rows kept in memory, here with the firmware starting 2 s after the scripted
// instant the recorder is told (so the honest and the scripted scores differ).
TEST(BenchPlant, StreamedRowsScoreAsStoredRows) {
  const auv::sitl::CanCaseSetup s = load({"sim.duration_s=20.0", "node.topside.arm_at_s=0.5",
                                          "node.topside.start_trajectory_at_s=3.0"});
  const auv::sitl::CanEvaluation e = auv::sitl::run_can_case(s, can_node::CanRunOptions{});
  ASSERT_TRUE(e.run.ok) << e.run.error;
  can_node::NodeConfig scripted = s.node;
  scripted.start_trajectory_at_s = 1.0;
  // The rows as make_step_row() makes them for that scripted start, kept and scored...
  can_node::CanRunResult kept;
  kept.steps = e.run.steps;
  for (can_node::CanRunStep& row : kept.steps) {
    row.has_estimate = false;  // not on the wire
    row.has_covariance = false;
  }
  can_node::retime_to_firmware_start(s.scenario, scripted.start_trajectory_at_s, kept.steps);
  const std::vector<can_node::CanRunStep> rows = kept.steps;
  can_node::compute_run_metrics(s.scenario, scripted, kept);
  // ... and streamed.
  can_node::RowRecorder rec(s.scenario, scripted);
  const std::filesystem::path csv =
      std::filesystem::temp_directory_path() / ("auv_bench_rows_" + std::to_string(getpid()));
  std::string err;
  ASSERT_TRUE(rec.open_csv(csv.string(), err)) << err;
  for (can_node::CanRunStep row : rows)
    rec.add(row);
  can_node::CanRunResult streamed;
  ASSERT_TRUE(rec.finish(streamed, err)) << err;
  EXPECT_NEAR(kept.firmware_start_s, 3.0, 0.06);
  EXPECT_NE(kept.position_rms_m, kept.position_rms_scripted_m);
  EXPECT_TRUE(std::isfinite(kept.position_rms_m));
  EXPECT_EQ(streamed.firmware_start_s, kept.firmware_start_s);
  EXPECT_EQ(streamed.position_rms_m, kept.position_rms_m);
  EXPECT_EQ(streamed.position_rms_scripted_m, kept.position_rms_scripted_m);
  EXPECT_EQ(streamed.position_max_m, kept.position_max_m);
  EXPECT_EQ(streamed.position_rms_disturbed_m, kept.position_rms_disturbed_m);
  EXPECT_EQ(streamed.yaw_rms_rad, kept.yaw_rms_rad);
  EXPECT_EQ(streamed.tracking_mode_rows, kept.tracking_mode_rows);
  EXPECT_EQ(streamed.scored_rows, kept.scored_rows);
  EXPECT_EQ(streamed.rows, rows.size());
  // One CSV line per row after the header.
  std::ifstream in(csv);
  std::size_t lines = 0;
  for (std::string line; std::getline(in, line);)
    ++lines;
  EXPECT_EQ(lines, rows.size() + 1);
  std::filesystem::remove(csv);
}

// The bench plant scores the loop, not the operator: after a hold (armed_hold) the vehicle is
// not meant to follow the reference, so those rows are not scored there (here it is held 2 m
// off for the last 5 s); a recorder that scores every row (the default) counts them.
TEST(BenchPlant, OperatorHoldSpansAreNotScored) {
  const auv::sitl::CanCaseSetup s = load({"sim.duration_s=20.0", "node.topside.arm_at_s=0.5",
                                          "node.topside.start_trajectory_at_s=1.0"});
  const auv::sitl::CanEvaluation e = auv::sitl::run_can_case(s, can_node::CanRunOptions{});
  ASSERT_TRUE(e.run.ok) << e.run.error;
  const auto hold = static_cast<std::uint8_t>(auv::proto::VehicleMode::kArmedHold);
  can_node::RowRecorder all(s.scenario, s.node);
  can_node::RowRecorder loop(s.scenario, s.node);
  can_node::RowRecorder before_hold(s.scenario, s.node);
  loop.score_operator_spans(false);
  for (can_node::CanRunStep row : e.run.steps) {
    row.has_estimate = false;
    row.has_covariance = false;
    if (row.t_s >= 15.0) {
      row.firmware_mode = hold;
      row.truth(0) += 2.0;
    } else {
      can_node::CanRunStep copy = row;
      before_hold.add(copy);
    }
    can_node::CanRunStep a = row;
    all.add(a);
    loop.add(row);
  }
  can_node::CanRunResult r_all, r_loop, r_before;
  std::string err;
  ASSERT_TRUE(all.finish(r_all, err) && loop.finish(r_loop, err) &&
              before_hold.finish(r_before, err));
  ASSERT_TRUE(std::isfinite(r_loop.position_rms_m));
  EXPECT_EQ(r_loop.position_rms_m, r_before.position_rms_m);
  EXPECT_EQ(r_loop.scored_rows, r_before.scored_rows);
  EXPECT_LT(r_loop.position_rms_m, 0.1);
  EXPECT_GT(r_all.position_rms_m, 0.5);
}

// A run that tracked only inside the transient has no score: the summary says why instead of
// printing "nan" (the bench session's "tracks to nan m RMS" with 446 tracking steps).
TEST(BenchPlant, AScoreWithoutScoredRowsSaysWhy) {
  EXPECT_EQ(auv::sitl::score_text(0.01874, 300, 400, 5.0), "0.0187");
  EXPECT_EQ(auv::sitl::score_text(std::nan(""), 0, 0, 5.0), "n/a (the firmware never tracked)");
  EXPECT_EQ(auv::sitl::score_text(std::nan(""), 0, 446, 5.0),
            "n/a (tracked 446 steps, none past the 5.0 s transient the score skips)");
}

// An hour of the real-time plant loop (1 ms ticks, a row every 50 ms streamed to the CSV): no
// allocation per tick once running, and the resident memory does not grow with the run (before,
// every row was kept: about 22 KiB per simulated second, 85 MB at 3600 s).
TEST(BenchPlant, MemoryStaysFlatOverAnHourOfPlantLoop) {
  auv::sitl::CanCaseSetup s = load({});
  s.node.arm_at_s = -1.0;
  s.node.start_trajectory_at_s = -1.0;
  auv::hal::VirtualBus bus;
  auv::hal::VirtualBusNode* port = bus.attach();
  auv::hal::VirtualBusNode* other = bus.attach();
  can_node::SimCanNode sim(s.scenario, s.node, s.fw.allocation, *port, 0);
  can_node::RowRecorder rec(s.scenario, s.node);
  std::string err;
  ASSERT_TRUE(rec.open_csv("/dev/null", err)) << err;
  can_node::RowSink sink;
  sink.recorder = &rec;
  const TimeNs period = static_cast<TimeNs>(std::llround(s.scenario.sim.sample_period_s * 1e9));
  TimeNs next_row = 0;
  TimeNs t = 0;
  const auto run_until = [&](TimeNs end) {
    for (; t < end; t += sim.tick_ns()) {
      can_node::realtime_tick(s.scenario, s.node, sim, t, period, next_row, sink);
      auv::hal::RxFrame rx;
      while (other->receive(rx)) {
      }
    }
  };
  run_until(60 * kS);  // warm-up: every buffer at its working size
  const long rss_before = rss_bytes();
  const auv::test::AllocationScope scope;
  run_until(3600 * kS);
  const std::uint64_t allocations = scope.allocations();
  const long growth = rss_bytes() - rss_before;
  std::printf("3540 simulated s: %llu allocations, RSS growth %ld KiB\n",
              static_cast<unsigned long long>(allocations), growth / 1024);
  RecordProperty("allocations", static_cast<int>(allocations));
  RecordProperty("rss_growth_kib", static_cast<int>(growth / 1024));
  // 3.5 million ticks and 70,800 rows: a generous bound far below one allocation per row.
  EXPECT_LT(allocations, 1000U);
  EXPECT_LT(growth, 4L * 1024 * 1024);
  can_node::CanRunResult r;
  ASSERT_TRUE(rec.finish(r, err)) << err;
  EXPECT_EQ(r.rows, 72'000U);
}

}  // namespace
