// Scenario files: the shipped ones load, every error names its file and key, --set overrides.
#include "auv/sim/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "auv/sim/runner.hpp"

namespace {

using auv::control::ControllerKind;
using auv::control::Vec4;
using auv::sim::load_scenario_file;
using auv::sim::load_scenario_text;
using auv::sim::ScenarioLoad;

const std::string kDir = AUV_SIM_SCENARIO_DIR;

std::string scenario_path(const std::string& name) {
  return kDir + "/" + name + ".toml";
}

ScenarioLoad load_text(const std::string& text, const std::vector<std::string>& sets = {}) {
  return load_scenario_text(text, "inline.toml", sets);
}

void expect_error(const ScenarioLoad& r, const std::string& key) {
  ASSERT_FALSE(r.config.has_value()) << "expected an error naming " << key;
  EXPECT_NE(r.error.find("inline.toml"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find(key), std::string::npos) << r.error;
}

// Every shipped scenario loads, and carries the Ts, h and disturbance of its paper run.
TEST(Scenario, ShippedScenariosLoadWithTheirPaperSettings) {
  struct Expect {
    const char* name;
    double ts, h;
    bool disturbed;
    auv::control::TrajectoryKind kind;
  };
  const auv::control::TrajectoryKind spiral = auv::control::TrajectoryKind::kSpiral;
  for (const Expect& e :
       {Expect{"spiral_undisturbed_ts50", 0.05, 0.2, false, spiral},
        Expect{"spiral_disturbed_ts50", 0.05, 0.2, true, spiral},
        Expect{"spiral_disturbed_ts100_h400", 0.1, 0.4, true, spiral},
        Expect{"spiral_disturbed_ts100_h200", 0.1, 0.2, true, spiral},
        Expect{"spiral_disturbed_ts100_h800", 0.1, 0.8, true, spiral},
        Expect{"depth_yaw_ts100_h400", 0.1, 0.4, true, auv::control::TrajectoryKind::kDepthYaw}}) {
    const ScenarioLoad r = load_scenario_file(scenario_path(e.name), {});
    ASSERT_TRUE(r.config.has_value()) << r.error;
    const auv::sim::ScenarioConfig& c = *r.config;
    EXPECT_EQ(c.name, e.name);
    EXPECT_DOUBLE_EQ(c.sim.sample_period_s, e.ts) << e.name;
    EXPECT_DOUBLE_EQ(c.controller.tde_delay_s, e.h) << e.name;
    EXPECT_EQ(c.disturbance.enabled, e.disturbed) << e.name;
    EXPECT_EQ(c.trajectory.kind, e.kind) << e.name;
    EXPECT_LE(c.sim.inner_step_max_s, 1e-3);
    EXPECT_EQ(c.sim.controllers.size(), std::size(auv::control::kAllControllerKinds));
    EXPECT_DOUBLE_EQ(c.disturbance.start_s, 15.0);
    EXPECT_DOUBLE_EQ(c.disturbance.frequency_hz, 10.0);
    EXPECT_DOUBLE_EQ(c.plant.m_v_kg, 693.6);
    EXPECT_EQ(c.controller.mbar, Vec4(200.0, 200.0, 200.0, 50.0));
    EXPECT_EQ(c.controller.delta, Vec4(0.2, 0.1, 0.1, 0.1));
  }
}

// The shipped files carry control's default gains and vehicle parameters (only Ts, h, the
// trajectory and the disturbance differ between runs), so a change of a default in control/
// is noticed here instead of silently diverging from the scenarios.
TEST(Scenario, ShippedScenariosUseControlDefaults) {
  const auv::control::ControllerConfig d{};
  const auv::control::VehicleParams p{};
  for (const char* name :
       {"spiral_undisturbed_ts50", "spiral_disturbed_ts50", "spiral_disturbed_ts100_h400",
        "spiral_disturbed_ts100_h200", "spiral_disturbed_ts100_h800", "depth_yaw_ts100_h400"}) {
    SCOPED_TRACE(name);
    const ScenarioLoad r = load_scenario_file(scenario_path(name), {});
    ASSERT_TRUE(r.config.has_value()) << r.error;
    const auv::control::ControllerConfig& g = r.config->controller;
    EXPECT_EQ(g.gamma, d.gamma);
    EXPECT_EQ(g.gsta.k1, d.gsta.k1);
    EXPECT_EQ(g.gsta.k2, d.gsta.k2);
    EXPECT_EQ(g.gsta.mu1, d.gsta.mu1);
    EXPECT_EQ(g.gsta.mu2, d.gsta.mu2);
    EXPECT_EQ(g.mbar, d.mbar);
    EXPECT_EQ(g.delta, d.delta);
    EXPECT_EQ(g.mhat, d.mhat);
    EXPECT_EQ(g.force_limit, d.force_limit);
    EXPECT_EQ(g.windup_tolerance_n, d.windup_tolerance_n);
    EXPECT_EQ(g.pid.kp, d.pid.kp);
    EXPECT_EQ(g.pid.ki, d.pid.ki);
    EXPECT_EQ(g.pid.kd, d.pid.kd);
    EXPECT_EQ(g.pid.integral_limit, d.pid.integral_limit);
    // TDC's pole follows the sampling period (w = 0.75 / Ts); the default is for Ts = 50 ms.
    const double w = 0.75 / r.config->sim.sample_period_s;
    EXPECT_DOUBLE_EQ(g.tdc.kp(0), w * w);
    EXPECT_DOUBLE_EQ(g.tdc.kd(0), 2.0 * w);
    if (r.config->sim.sample_period_s == 0.05) {
      EXPECT_EQ(g.tdc.kp, d.tdc.kp);
      EXPECT_EQ(g.tdc.kd, d.tdc.kd);
    }
    const auv::control::VehicleParams& v = r.config->plant;
    for (const auto& [got, want] : {std::pair{v.m_u_kg, p.m_u_kg},
                                    {v.m_v_kg, p.m_v_kg},
                                    {v.m_w_kg, p.m_w_kg},
                                    {v.i_r_kgm2, p.i_r_kgm2},
                                    {v.k_u, p.k_u},
                                    {v.k_uu, p.k_uu},
                                    {v.k_v, p.k_v},
                                    {v.k_vv, p.k_vv},
                                    {v.k_w, p.k_w},
                                    {v.k_ww, p.k_ww},
                                    {v.k_r, p.k_r},
                                    {v.k_rr, p.k_rr},
                                    {v.buoyancy_w_n, p.buoyancy_w_n}}) {
      EXPECT_EQ(got, want);
    }
  }
}

// The keys that define the experiment.
const std::string kMinimal =
    "[sim]\nduration_s = 40.0\nsample_period_s = 0.05\n[trajectory]\nkind = \"spiral\"\n";

// An empty file is refused (it used to run the defaults and exit 0), and so is one without
// the keys that define the experiment, from the file or a --set.
TEST(Scenario, EmptyOrIncompleteFileIsRefused) {
  const ScenarioLoad empty = load_text("");
  expect_error(empty, "sim.duration_s");
  EXPECT_NE(empty.error.find("missing"), std::string::npos) << empty.error;
  expect_error(load_text("description = \"only words\"\n"), "sim.duration_s");
  expect_error(load_text("[sim]\nduration_s = 10.0\n[trajectory]\nkind = \"spiral\"\n"),
               "sim.sample_period_s");
  expect_error(load_text("[sim]\nduration_s = 10.0\nsample_period_s = 0.05\n"), "trajectory.kind");
  EXPECT_TRUE(
      load_text("", {"sim.duration_s=10", "sim.sample_period_s=0.05", "trajectory.kind=spiral"})
          .config.has_value());
}

// A file with only the required keys gives the documented defaults (Table 1 plant, Table 2
// gains, all controllers).
TEST(Scenario, MinimalFileGivesDefaults) {
  const ScenarioLoad r = load_text(kMinimal);
  ASSERT_TRUE(r.config.has_value()) << r.error;
  EXPECT_DOUBLE_EQ(r.config->plant.m_u_kg, 391.5);
  EXPECT_DOUBLE_EQ(r.config->sim.sample_period_s, 0.05);
  EXPECT_EQ(r.config->name, "inline");
  EXPECT_FALSE(r.config->disturbance.enabled);
}

// A key the schema does not know is an error naming it, at top level and inside tables.
TEST(Scenario, UnknownKeyIsAnErrorNamingIt) {
  expect_error(load_text("[plant]\nm_u_kgg = 3.0\n"), "plant.m_u_kgg");
  expect_error(load_text("colour = \"red\"\n"), "colour");
  expect_error(load_text("[gains.pidd]\nkp = 1.0\n"), "gains.pidd");
  expect_error(load_text("[sim]\n[sim.extra]\nx = 1\n"), "sim.extra");
}

// A value of the wrong type is an error naming the key and what was expected.
TEST(Scenario, WrongTypeIsAnErrorNamingTheKey) {
  const ScenarioLoad r = load_text("[sim]\nduration_s = \"long\"\n");
  expect_error(r, "sim.duration_s");
  EXPECT_NE(r.error.find("number"), std::string::npos) << r.error;
  expect_error(load_text("[disturbance]\nenabled = 1\n"), "disturbance.enabled");
  expect_error(load_text("[gains]\nk1 = [1.0, 2.0]\n"), "gains.k1");
  expect_error(load_text("[gains]\nk1 = [1.0, 2.0, \"x\", 4.0]\n"), "gains.k1");
  expect_error(load_text("[sim]\ncontrollers = \"pid\"\n"), "sim.controllers");
  expect_error(load_text("plant = 3\n"), "plant");
}

// Values outside their range are errors naming the key.
TEST(Scenario, OutOfRangeValueIsAnError) {
  expect_error(load_text("[sim]\nsample_period_s = -0.05\n"), "sim.sample_period_s");
  expect_error(load_text("[sim]\ninner_step_max_s = 0.002\n"), "sim.inner_step_max_s");
  expect_error(load_text("[plant]\nm_w_kg = 0\n"), "plant.m_w_kg");
  expect_error(load_text("[plant]\nk_uu = -1.0\n"), "plant.k_uu");
  expect_error(load_text("[plant]\nk_u = nan\n"), "plant.k_u");
  expect_error(load_text("[gains]\nk2 = [5.0, 5.0, 0.0, 5.0]\n"), "gains.k2");
  expect_error(load_text("[gains]\ndelta = 1.5\n"), "gains.delta");
  expect_error(load_text("[sim]\nduration_s = 10.0\nsample_period_s = 0.05\ntransient_s = 10.0\n"
                         "[trajectory]\nkind = \"spiral\"\n"),
               "sim.transient_s");
  expect_error(load_text("[trajectory]\nkind = \"circle\"\n"), "trajectory.kind");
  expect_error(load_text("[trajectory.spiral]\nheading_mode = \"north\"\n"),
               "trajectory.spiral.heading_mode");
  expect_error(load_text("[sim]\ncontrollers = [\"pid\", \"lqr\"]\n"), "lqr");
  expect_error(load_text("[sim]\ncontrollers = [\"pid\", \"pid\"]\n"), "sim.controllers");
}

// A controller config that control::validate() refuses is an error (e.g. h shorter than Ts).
TEST(Scenario, ControllerConfigIsValidatedByControl) {
  const ScenarioLoad r = load_text(
      "[sim]\nduration_s = 40.0\nsample_period_s = 0.1\n[trajectory]\nkind = \"spiral\"\n"
      "[gains]\ntde_delay_s = 0.05\n");
  ASSERT_FALSE(r.config.has_value());
  EXPECT_NE(r.error.find("validate"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("inline.toml"), std::string::npos) << r.error;
}

// A missing file is an error naming the file; a syntax error names file and line.
TEST(Scenario, MissingFileAndSyntaxErrorsNameTheFile) {
  const ScenarioLoad missing = load_scenario_file(kDir + "/no_such_scenario.toml", {});
  ASSERT_FALSE(missing.config.has_value());
  EXPECT_NE(missing.error.find("no_such_scenario.toml"), std::string::npos) << missing.error;
  const ScenarioLoad bad = load_text("[sim]\nduration_s = = 3\n");
  ASSERT_FALSE(bad.config.has_value());
  EXPECT_NE(bad.error.find("inline.toml:2"), std::string::npos) << bad.error;
}

// --set replaces file values: a scalar fills a 4-vector, arrays, bools and bare words work.
TEST(Scenario, SetOverridesFileValues) {
  const ScenarioLoad r = load_scenario_file(
      scenario_path("spiral_disturbed_ts50"),
      {"gains.mu1=1.5", "plant.i_r_kgm2=90", "gains.mu2=[0.5, 0.6, 0.7, 0.8]",
       "disturbance.enabled=false", "trajectory.kind=depth_yaw", "sim.duration_s=12"});
  ASSERT_TRUE(r.config.has_value()) << r.error;
  const auv::sim::ScenarioConfig& c = *r.config;
  EXPECT_EQ(c.controller.gsta.mu1, Vec4::Constant(1.5));
  EXPECT_DOUBLE_EQ(c.plant.i_r_kgm2, 90.0);
  EXPECT_EQ(c.controller.gsta.mu2, Vec4(0.5, 0.6, 0.7, 0.8));
  EXPECT_FALSE(c.disturbance.enabled);
  EXPECT_EQ(c.trajectory.kind, auv::control::TrajectoryKind::kDepthYaw);
  EXPECT_DOUBLE_EQ(c.sim.duration_s, 12.0);
  // the oracle's model is the (overridden) plant
  EXPECT_DOUBLE_EQ(auv::sim::controller_config(c, ControllerKind::kFullModelGsta).model.i_r_kgm2,
                   90.0);
}

// --set of an unknown key, a bad value or a malformed assignment is an error saying so.
TEST(Scenario, BadSetIsAnError) {
  const ScenarioLoad unknown = load_text("", {"gains.mu3=1"});
  expect_error(unknown, "gains.mu3");
  EXPECT_NE(unknown.error.find("--set"), std::string::npos) << unknown.error;
  const ScenarioLoad range = load_text("", {"plant.m_u_kg=-4"});
  expect_error(range, "plant.m_u_kg");
  EXPECT_NE(range.error.find("--set"), std::string::npos) << range.error;
  expect_error(load_text("", {"no_equals_sign"}), "no_equals_sign");
  expect_error(load_text("", {"plant.m_u_kg.x=1"}), "plant.m_u_kg");
  expect_error(load_text("", {"sim.duration_s=long"}), "sim.duration_s");
}

// to_toml() writes every key: loading its output gives the same scenario back, overrides included.
TEST(Scenario, ResolvedTomlRoundTripsExactly) {
  const ScenarioLoad a = load_scenario_file(
      scenario_path("depth_yaw_ts100_h400"),
      {"gains.mu1=[0.3, 1.0000000000000002, 2.5, 1e-7]", "plant.i_r_kgm2=90.125",
       "gains.force_limit=inf", "sim.controllers=[\"pid\", \"gsta_tde\"]",
       "trajectory.spiral.heading_mode=tangent", "description=\"quote \\\" inside\""});
  ASSERT_TRUE(a.config.has_value()) << a.error;
  const std::string text = auv::sim::to_toml(*a.config);
  const ScenarioLoad b = load_scenario_text(text, "depth_yaw_ts100_h400.toml", {});
  ASSERT_TRUE(b.config.has_value()) << b.error << "\n" << text;
  EXPECT_EQ(auv::sim::to_toml(*b.config), text);
  EXPECT_EQ(b.config->controller.gsta.mu1, a.config->controller.gsta.mu1);
  EXPECT_EQ(b.config->controller.force_limit, a.config->controller.force_limit);
  EXPECT_EQ(b.config->sim.controllers, a.config->sim.controllers);
  EXPECT_EQ(b.config->description, "quote \" inside");
  EXPECT_EQ(b.config->trajectory.spiral.heading_mode, auv::control::HeadingMode::kTangent);
  EXPECT_DOUBLE_EQ(b.config->plant.i_r_kgm2, 90.125);
}

// Every shipped scenario, written by to_toml() (the writer is the same field tables as the
// reader), reads back to the same struct, key by key.
TEST(Scenario, EveryShippedScenarioRoundTripsThroughTheWriter) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(AUV_SIM_SCENARIO_DIR)) {
    if (entry.path().extension() != ".toml") {
      continue;
    }
    ++count;
    const ScenarioLoad a = load_scenario_file(entry.path().string(), {});
    ASSERT_TRUE(a.config.has_value()) << a.error;
    const std::string text = auv::sim::to_toml(*a.config);
    const ScenarioLoad b = load_scenario_text(text, entry.path().filename().string(), {});
    ASSERT_TRUE(b.config.has_value()) << b.error << "\n" << text;
    const auv::sim::ScenarioConfig& x = *a.config;
    const auv::sim::ScenarioConfig& y = *b.config;
    const std::string n = x.name;
    EXPECT_EQ(y.name, n);
    EXPECT_EQ(y.description, x.description) << n;
    EXPECT_EQ(y.sim.duration_s, x.sim.duration_s) << n;
    EXPECT_EQ(y.sim.sample_period_s, x.sim.sample_period_s) << n;
    EXPECT_EQ(y.sim.inner_step_max_s, x.sim.inner_step_max_s) << n;
    EXPECT_EQ(y.sim.transient_s, x.sim.transient_s) << n;
    EXPECT_EQ(y.sim.controllers, x.sim.controllers) << n;
    EXPECT_EQ(auv::sim::to_toml(y), text) << n;
    // The struct as a whole: every field the writer prints goes through one of the tables, so
    // equal text of two independently loaded configs means equal values; spot-check the rest.
    EXPECT_EQ(y.model.k_rr, x.model.k_rr) << n;
    EXPECT_EQ(y.plant.m_w_kg, x.plant.m_w_kg) << n;
    EXPECT_EQ(y.model_error.mass, x.model_error.mass) << n;
    EXPECT_EQ(y.initial.pose, x.initial.pose) << n;
    EXPECT_EQ(y.disturbance.enabled, x.disturbance.enabled) << n;
    EXPECT_EQ(y.disturbance.frequency_hz, x.disturbance.frequency_hz) << n;
    EXPECT_EQ(y.trajectory.kind, x.trajectory.kind) << n;
    EXPECT_EQ(y.trajectory.depth_yaw.ramp_end_s, x.trajectory.depth_yaw.ramp_end_s) << n;
    EXPECT_EQ(y.controller.tde_delay_s, x.controller.tde_delay_s) << n;
    EXPECT_EQ(y.controller.delta, x.controller.delta) << n;
    EXPECT_EQ(y.controller.tdc.kd, x.controller.tdc.kd) << n;
    EXPECT_EQ(y.controller.pid.integral_limit, x.controller.pid.integral_limit) << n;
  }
  EXPECT_GE(count, 10);
}

// A scenario names the TDE delay in seconds, as auv-fw's [controller] does; the old ms key is
// refused with the new name wherever it appears.
TEST(Scenario, OldDelayKeyIsRefusedWithItsNewName) {
  const ScenarioLoad r = load_text(kMinimal + "[gains]\ntde_delay_ms = 200.0\n");
  expect_error(r, "gains.tde_delay_ms");
  EXPECT_NE(r.error.find("renamed to tde_delay_s"), std::string::npos) << r.error;
}

// Hostile durations (docs/simulator.md, "Scenario files"): 4.4e53 s (an out-of-range size_t
// conversion, then a reserve of 4.4e54 samples), 1e300 s (NaN RMS, exit 0) and 1e7 s
// (std::bad_alloc) are refused where they are parsed, and so is any duration / Ts above kMaxSamples
// samples.
TEST(Scenario, DurationAndSampleCountAreBounded) {
  for (const char* d : {"4.4e53", "1e300", "1e7", "3600.5"}) {
    const ScenarioLoad r = load_text(kMinimal, {std::string("sim.duration_s=") + d});
    expect_error(r, "sim.duration_s");
    EXPECT_NE(r.error.find("must be in (0, 3600]"), std::string::npos) << r.error;
  }
  expect_error(load_text(kMinimal, {"sim.sample_period_s=1e-300"}), "sim.sample_period_s");
  expect_error(load_text(kMinimal, {"sim.sample_period_s=2.0"}), "sim.sample_period_s");
  // 3600 s at 1 ms would be 3.6e6 samples.
  const ScenarioLoad many = load_text(
      kMinimal, {"sim.duration_s=3600", "sim.sample_period_s=0.001", "gains.tde_delay_s=0.002"});
  expect_error(many, "sim.duration_s");
  EXPECT_NE(many.error.find("at most 200000"), std::string::npos) << many.error;
  EXPECT_TRUE(load_text(kMinimal, {"sim.duration_s=3600"}).config.has_value());
  // Behind the loader, sample_count() never converts an out-of-range ratio.
  auv::sim::SimSettings sim;
  sim.duration_s = 4.4e53;
  EXPECT_EQ(auv::sim::sample_count(sim), auv::sim::kMaxSamples);
  sim.duration_s = std::nan("");
  EXPECT_EQ(auv::sim::sample_count(sim), 1U);
  sim.duration_s = 40.0;
  EXPECT_EQ(auv::sim::sample_count(sim), 801U);
}

// Every other number has physical bounds too, with the key in the message.
TEST(Scenario, PhysicalValuesAreBounded) {
  expect_error(load_text(kMinimal, {"plant.m_u_kg=1e300"}), "plant.m_u_kg");
  expect_error(load_text(kMinimal, {"plant.buoyancy_w_n=-1e300"}), "plant.buoyancy_w_n");
  expect_error(load_text(kMinimal, {"plant.initial_pose=[0.0, 0.0, 1e300, 0.0]"}),
               "plant.initial_pose");
  expect_error(load_text(kMinimal, {"disturbance.surge_n=1e300"}), "disturbance.surge_n");
  expect_error(load_text(kMinimal, {"disturbance.frequency_hz=1e300"}), "disturbance.frequency_hz");
  expect_error(load_text(kMinimal, {"trajectory.spiral.omega_rad_s=1e300"}),
               "trajectory.spiral.omega_rad_s");
  expect_error(load_text(kMinimal, {"trajectory.depth_yaw.ramp_end_s=1e300"}),
               "trajectory.depth_yaw.ramp_end_s");
  expect_error(load_text(kMinimal, {"gains.k1=1e300"}), "gains.k1");
  expect_error(load_text(kMinimal, {"gains.tde_delay_s=1e300"}), "gains.tde_delay_s");
  expect_error(load_text(kMinimal, {"gains.pid.kp=1e300"}), "gains.pid.kp");
  // inf stays the documented "no limit" where it was one.
  EXPECT_TRUE(load_text(kMinimal, {"gains.force_limit=inf"}).config.has_value());
}

// toml++ never sees invalid UTF-8: in the text or in a --set value; the message gives the
// offset. A directory or a binary file given as a scenario says what it is.
TEST(Scenario, InvalidUtf8DirectoryAndBinaryAreRefused) {
  const ScenarioLoad text = load_text(kMinimal + "description = \"\xC0\xAF\"\n");
  ASSERT_FALSE(text.config.has_value());
  EXPECT_NE(text.error.find("invalid UTF-8 at byte offset"), std::string::npos) << text.error;
  const ScenarioLoad set = load_text(kMinimal, {"description=\xF5\x80\x80\x80"});
  ASSERT_FALSE(set.config.has_value());
  EXPECT_NE(set.error.find("--set: invalid UTF-8 at byte offset 12"), std::string::npos)
      << set.error;
  const ScenarioLoad dir = load_scenario_file(kDir, {});
  ASSERT_FALSE(dir.config.has_value());
  EXPECT_NE(dir.error.find("is a directory"), std::string::npos) << dir.error;
}

// to_toml() of a config whose string holds invalid UTF-8 or control characters (built in code:
// files and --set are checked) writes a file the loader accepts: control characters escaped
// exactly, each invalid byte as U+FFFD.
TEST(Scenario, ResolvedTomlWithOddStringsLoadsBack) {
  ScenarioLoad a = load_text(kMinimal);
  ASSERT_TRUE(a.config.has_value()) << a.error;
  a.config->description = std::string("bad \xFF\xC3 ctl \x01\x1F\x7F tab\t nl\n ok \xC3\xA9", 29);
  const std::string text = auv::sim::to_toml(*a.config);
  const ScenarioLoad b = load_scenario_text(text, "inline.toml", {});
  ASSERT_TRUE(b.config.has_value()) << b.error << "\n" << text;
  EXPECT_EQ(b.config->description,
            "bad \xEF\xBF\xBD\xEF\xBF\xBD ctl \x01\x1F\x7F tab\t nl\n ok \xC3\xA9");
  // From then on the text is a fixed point (U+FFFD is now real UTF-8, written as such).
  const std::string text_b = auv::sim::to_toml(*b.config);
  const ScenarioLoad c = load_scenario_text(text_b, "inline.toml", {});
  ASSERT_TRUE(c.config.has_value()) << c.error;
  EXPECT_EQ(auv::sim::to_toml(*c.config), text_b);
}

// The controller list parser accepts known names in order and refuses others.
TEST(Scenario, ControllerListParsing) {
  std::string err;
  const auto ok = auv::sim::parse_controller_list("gsta_tde,pid", err);
  ASSERT_TRUE(ok.has_value()) << err;
  EXPECT_EQ(*ok, (std::vector<ControllerKind>{ControllerKind::kGstaTde, ControllerKind::kPid}));
  EXPECT_FALSE(auv::sim::parse_controller_list("gsta_tde,", err).has_value());
  EXPECT_FALSE(auv::sim::parse_controller_list("smc", err).has_value());
  EXPECT_NE(err.find("smc"), std::string::npos);
}

}  // namespace

namespace {

// [model_error]: the simulated vehicle is [plant] times the factors; the controllers' model
// (controller_config().model) keeps the [plant] values. mass / damping multiply the
// per-parameter factors.
TEST(Scenario, ModelErrorScalesThePlantNotTheControllersModel) {
  const ScenarioLoad r =
      load_scenario_file(scenario_path("spiral_disturbed_ts50"),
                         {"model_error.mass=1.3", "model_error.m_v=0.5", "model_error.damping=0.7",
                          "model_error.k_rr=2", "model_error.buoyancy_w=-1"});
  ASSERT_TRUE(r.config.has_value()) << r.error;
  const auv::sim::ScenarioConfig& c = *r.config;
  EXPECT_DOUBLE_EQ(c.plant.m_u_kg, 391.5 * 1.3);
  EXPECT_DOUBLE_EQ(c.plant.m_v_kg, 693.6 * 1.3 * 0.5);
  EXPECT_DOUBLE_EQ(c.plant.k_uu, 229.4 * 0.7);
  EXPECT_DOUBLE_EQ(c.plant.k_rr, 16.53 * 0.7 * 2.0);
  EXPECT_DOUBLE_EQ(c.plant.buoyancy_w_n, 5.0);
  EXPECT_DOUBLE_EQ(c.model.m_u_kg, 391.5);
  for (const ControllerKind k : auv::control::kAllControllerKinds) {
    EXPECT_DOUBLE_EQ(auv::sim::controller_config(c, k).model.m_v_kg, 693.6);
  }
  // The resolved file keeps [plant] and the factors apart and reads back to the same plant.
  const ScenarioLoad back = load_text(auv::sim::to_toml(c));
  ASSERT_TRUE(back.config.has_value()) << back.error;
  EXPECT_EQ(back.config->plant.m_v_kg, c.plant.m_v_kg);
  EXPECT_EQ(back.config->model.m_v_kg, c.model.m_v_kg);
  EXPECT_EQ(back.config->model_error.mass, 1.3);
}

// Bad factors are refused with the key in the message (exit code 2 at the command line).
TEST(Scenario, ModelErrorOutOfRangeNamesTheKey) {
  expect_error(load_text(kMinimal + "[model_error]\nm_v = 0.0\n"), "model_error.m_v");
  expect_error(load_text(kMinimal + "[model_error]\ndamping = -0.1\n"), "model_error.damping");
  expect_error(load_text(kMinimal + "[model_error]\nk_u = \"x\"\n"), "model_error.k_u");
  expect_error(load_text(kMinimal + "[model_error]\nmass = 11.0\n"), "model_error.mass");
  expect_error(load_text(kMinimal + "[model_error]\nmass = 5.0\nm_u = 3.0\n"), "model_error.mass");
  expect_error(load_text(kMinimal + "[model_error]\nfoo = 1.0\n"), "model_error.foo");
  expect_error(load_text(kMinimal, {"model_error.i_r=nan"}), "model_error.i_r");
  expect_error(load_text(kMinimal + "[gains.tdc]\nkp = 0.0\n"), "gains.tdc.kp");
}

// The shipped +-30 % model-error cases: every mass and drag coefficient of the vehicle 1.3 or
// 0.7 times what the controllers are given, at Ts = 50 and 100 ms.
TEST(Scenario, ShippedModelErrorCases) {
  for (const auto& [name, factor] : {std::pair{"spiral_disturbed_ts50_mass130", 1.3},
                                     {"spiral_disturbed_ts50_mass070", 0.7},
                                     {"spiral_disturbed_ts100_h400_mass130", 1.3},
                                     {"spiral_disturbed_ts100_h400_mass070", 0.7}}) {
    const ScenarioLoad r = load_scenario_file(scenario_path(name), {});
    ASSERT_TRUE(r.config.has_value()) << r.error;
    EXPECT_DOUBLE_EQ(r.config->plant.m_w_kg, 639.6 * factor) << name;
    EXPECT_DOUBLE_EQ(r.config->plant.k_vv, 328.3 * factor) << name;
    EXPECT_DOUBLE_EQ(r.config->model.m_w_kg, 639.6) << name;
  }
}

// [measurement]: ideal by default (every shipped scenario), the sensor noise keys read, written
// and bounded, errors naming the key.
TEST(Scenario, MeasurementNoiseKeys) {
  const ScenarioLoad d = load_text(kMinimal);
  ASSERT_TRUE(d.config.has_value()) << d.error;
  const auv::sim::MeasurementConfig& m0 = d.config->measurement;
  EXPECT_FALSE(m0.noise);
  EXPECT_EQ(m0.noise_seed, 1U);
  EXPECT_DOUBLE_EQ(m0.position_std_m, 0.02);  // sensors_default.toml's figures
  EXPECT_DOUBLE_EQ(m0.depth_std_m, 0.005);
  EXPECT_DOUBLE_EQ(m0.heading_std_rad, 0.003);
  EXPECT_DOUBLE_EQ(m0.velocity_std_m_s, 0.003);
  EXPECT_DOUBLE_EQ(m0.yaw_rate_std_rad_s, 0.002);
  for (const char* name : {"spiral_disturbed_ts50", "spiral_undisturbed_ts50",
                           "depth_yaw_ts100_h400", "spiral_disturbed_ts100_h400_mass130"}) {
    const ScenarioLoad r = load_scenario_file(scenario_path(name), {});
    ASSERT_TRUE(r.config.has_value()) << r.error;
    EXPECT_FALSE(r.config->measurement.noise) << name;
  }
  const ScenarioLoad n =
      load_text(kMinimal +
                "[measurement]\nnoise = true\nnoise_seed = 9007199254740992\n"
                "position_std_m = 0.1\ndepth_std_m = 0.0\nheading_std_rad = 0.01\n"
                "velocity_std_m_s = 0.02\nyaw_rate_std_rad_s = 0.004\n");
  ASSERT_TRUE(n.config.has_value()) << n.error;
  const auv::sim::MeasurementConfig& m = n.config->measurement;
  EXPECT_TRUE(m.noise);
  EXPECT_EQ(m.noise_seed, auv::sim::kMaxNoiseSeed);
  EXPECT_DOUBLE_EQ(m.position_std_m, 0.1);
  EXPECT_DOUBLE_EQ(m.depth_std_m, 0.0);
  EXPECT_DOUBLE_EQ(m.yaw_rate_std_rad_s, 0.004);
  const std::string text = auv::sim::to_toml(*n.config);
  EXPECT_NE(text.find("[measurement]\nnoise = true\nnoise_seed = 9007199254740992\n"),
            std::string::npos)
      << text;
  const ScenarioLoad back = load_text(text);
  ASSERT_TRUE(back.config.has_value()) << back.error;
  EXPECT_EQ(auv::sim::to_toml(*back.config), text);
  EXPECT_EQ(back.config->measurement.noise_seed, m.noise_seed);
  EXPECT_EQ(back.config->measurement.velocity_std_m_s, 0.02);
  const ScenarioLoad s =
      load_text(kMinimal, {"measurement.noise=true", "measurement.noise_seed=42"});
  ASSERT_TRUE(s.config.has_value()) << s.error;
  EXPECT_EQ(s.config->measurement.noise_seed, 42U);

  expect_error(load_text(kMinimal + "[measurement]\nnoise = 1\n"), "measurement.noise");
  expect_error(load_text(kMinimal + "[measurement]\nnoise_seed = -1\n"), "measurement.noise_seed");
  expect_error(load_text(kMinimal + "[measurement]\nnoise_seed = 2.5\n"), "measurement.noise_seed");
  expect_error(load_text(kMinimal + "[measurement]\nnoise_seed = 9007199254740994\n"),
               "measurement.noise_seed");
  expect_error(load_text(kMinimal + "[measurement]\nnoise_seed = \"7\"\n"),
               "measurement.noise_seed");
  expect_error(load_text(kMinimal + "[measurement]\nposition_std_m = -0.01\n"),
               "measurement.position_std_m");
  expect_error(load_text(kMinimal + "[measurement]\ndepth_std_m = 101.0\n"),
               "measurement.depth_std_m");
  expect_error(load_text(kMinimal + "[measurement]\nheading_std_rad = 4.0\n"),
               "measurement.heading_std_rad");
  expect_error(load_text(kMinimal, {"measurement.velocity_std_m_s=nan"}),
               "measurement.velocity_std_m_s");
  expect_error(load_text(kMinimal, {"measurement.yaw_rate_std_rad_s=inf"}),
               "measurement.yaw_rate_std_rad_s");
  expect_error(load_text(kMinimal + "[measurement]\nseed = 1\n"), "measurement.seed");
}

}  // namespace
