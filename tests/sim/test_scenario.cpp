// Scenario files: the shipped ones load, every error names its file and key, --set overrides.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "auv/sim/scenario.hpp"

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
    EXPECT_EQ(c.sim.controllers.size(), 4U);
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

// An empty file gives the documented defaults (Table 1 plant, Table 2 gains, all controllers).
TEST(Scenario, EmptyFileGivesDefaults) {
  const ScenarioLoad r = load_text("");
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
  expect_error(load_text("[sim]\nduration_s = 10.0\ntransient_s = 10.0\n"), "sim.transient_s");
  expect_error(load_text("[trajectory]\nkind = \"circle\"\n"), "trajectory.kind");
  expect_error(load_text("[trajectory.spiral]\nheading_mode = \"north\"\n"),
               "trajectory.spiral.heading_mode");
  expect_error(load_text("[sim]\ncontrollers = [\"pid\", \"lqr\"]\n"), "lqr");
  expect_error(load_text("[sim]\ncontrollers = [\"pid\", \"pid\"]\n"), "sim.controllers");
}

// A controller config that control::validate() refuses is an error (e.g. h shorter than Ts).
TEST(Scenario, ControllerConfigIsValidatedByControl) {
  const ScenarioLoad r = load_text("[sim]\nsample_period_s = 0.1\n[gains]\ntde_delay_s = 0.05\n");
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
