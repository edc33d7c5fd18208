// validate(): the defaults pass; every bad field is refused with its own reason.
#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "auv/control/controller.hpp"
#include "auv/control/tde.hpp"

namespace auv::control {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The shipped defaults (paper Table 2, chosen mu, Table 1 model) are a usable config, for each
// kind and both sampling periods of the paper.
TEST(Config, DefaultsAreValid) {
  for (const ControllerKind kind : kAllControllerKinds) {
    for (const double ts : {0.05, 0.1}) {
      ControllerConfig cfg;
      cfg.kind = kind;
      cfg.dt_s = ts;
      cfg.tde_delay_s = 0.4;
      EXPECT_EQ(validate(cfg), ConfigError::kOk) << to_string(kind) << " " << ts;
    }
  }
}

struct BadCase {
  std::string name;
  std::function<void(ControllerConfig&)> mutate;
  ConfigError expected;
};

// Each bad field is refused with the matching ConfigError (one mutation at a time).
TEST(Config, EachBadFieldIsRefused) {
  const std::vector<BadCase> cases = {
      {"kind",
       [](ControllerConfig& c) {
         // NOLINTNEXTLINE(clang-analyzer-optin.core.EnumCastOutOfRange): the bad kind is the case
         c.kind = static_cast<ControllerKind>(9);
       },
       ConfigError::kBadKind},
      {"dt zero", [](ControllerConfig& c) { c.dt_s = 0.0; }, ConfigError::kBadPeriod},
      {"dt negative", [](ControllerConfig& c) { c.dt_s = -0.05; }, ConfigError::kBadPeriod},
      {"dt nan", [](ControllerConfig& c) { c.dt_s = kNan; }, ConfigError::kBadPeriod},
      {"dt inf", [](ControllerConfig& c) { c.dt_s = kInf; }, ConfigError::kBadPeriod},
      {"delay below period", [](ControllerConfig& c) { c.tde_delay_s = 0.6 * c.dt_s; },
       ConfigError::kBadDelay},
      {"delay zero", [](ControllerConfig& c) { c.tde_delay_s = 0.0; }, ConfigError::kBadDelay},
      {"delay nan", [](ControllerConfig& c) { c.tde_delay_s = kNan; }, ConfigError::kBadDelay},
      {"delay beyond history",
       [](ControllerConfig& c) { c.tde_delay_s = (kTdeMaxDelayPeriods + 1) * c.dt_s; },
       ConfigError::kBadDelay},
      {"gamma zero", [](ControllerConfig& c) { c.gamma(1) = 0.0; }, ConfigError::kBadGain},
      {"gamma nan", [](ControllerConfig& c) { c.gamma(3) = kNan; }, ConfigError::kBadGain},
      {"k1 zero", [](ControllerConfig& c) { c.gsta.k1(0) = 0.0; }, ConfigError::kBadGain},
      {"k2 negative", [](ControllerConfig& c) { c.gsta.k2(2) = -5.0; }, ConfigError::kBadGain},
      {"k2 inf", [](ControllerConfig& c) { c.gsta.k2(2) = kInf; }, ConfigError::kBadGain},
      {"mu1 negative", [](ControllerConfig& c) { c.gsta.mu1(1) = -0.1; }, ConfigError::kBadGain},
      {"mu2 nan", [](ControllerConfig& c) { c.gsta.mu2(0) = kNan; }, ConfigError::kBadGain},
      {"mu1 and mu2 zero",
       [](ControllerConfig& c) {
         c.gsta.mu1(3) = 0.0;
         c.gsta.mu2(3) = 0.0;
       },
       ConfigError::kBadGain},
      {"delta negative", [](ControllerConfig& c) { c.delta(0) = -0.1; }, ConfigError::kBadGain},
      {"delta above one", [](ControllerConfig& c) { c.delta(2) = 1.5; }, ConfigError::kBadGain},
      {"pid kp negative", [](ControllerConfig& c) { c.pid.kp(0) = -1.0; }, ConfigError::kBadGain},
      {"tdc kp zero", [](ControllerConfig& c) { c.tdc.kp(1) = 0.0; }, ConfigError::kBadGain},
      {"tdc kd nan", [](ControllerConfig& c) { c.tdc.kd(3) = kNan; }, ConfigError::kBadGain},
      {"pid ki nan", [](ControllerConfig& c) { c.pid.ki(1) = kNan; }, ConfigError::kBadGain},
      {"pid kd inf", [](ControllerConfig& c) { c.pid.kd(2) = kInf; }, ConfigError::kBadGain},
      {"pid feedforward negative", [](ControllerConfig& c) { c.pid.feedforward_mass_kg(1) = -1.0; },
       ConfigError::kBadGain},
      {"pid integral limit zero", [](ControllerConfig& c) { c.pid.integral_limit(3) = 0.0; },
       ConfigError::kBadGain},
      {"pid integral limit nan", [](ControllerConfig& c) { c.pid.integral_limit(0) = kNan; },
       ConfigError::kBadGain},
      {"mbar zero", [](ControllerConfig& c) { c.mbar(3) = 0.0; }, ConfigError::kBadMass},
      {"mbar nan", [](ControllerConfig& c) { c.mbar(0) = kNan; }, ConfigError::kBadMass},
      {"mhat partly zero", [](ControllerConfig& c) { c.mhat << 300.0, 0.0, 300.0, 100.0; },
       ConfigError::kBadMass},
      {"mhat negative", [](ControllerConfig& c) { c.mhat = Vec4::Constant(-1.0); },
       ConfigError::kBadMass},
      {"model m_u zero", [](ControllerConfig& c) { c.model.m_u_kg = 0.0; }, ConfigError::kBadMass},
      {"model i_r nan", [](ControllerConfig& c) { c.model.i_r_kgm2 = kNan; },
       ConfigError::kBadMass},
      {"model k_vv negative", [](ControllerConfig& c) { c.model.k_vv = -1.0; },
       ConfigError::kBadModel},
      {"model k_r nan", [](ControllerConfig& c) { c.model.k_r = kNan; }, ConfigError::kBadModel},
      {"model buoyancy inf", [](ControllerConfig& c) { c.model.buoyancy_w_n = kInf; },
       ConfigError::kBadModel},
      {"force limit negative", [](ControllerConfig& c) { c.force_limit(1) = -10.0; },
       ConfigError::kBadLimit},
      {"force limit nan", [](ControllerConfig& c) { c.force_limit(2) = kNan; },
       ConfigError::kBadLimit},
      {"windup tolerance negative", [](ControllerConfig& c) { c.windup_tolerance_n = -0.1; },
       ConfigError::kBadLimit},
  };
  for (const BadCase& bc : cases) {
    ControllerConfig cfg;
    bc.mutate(cfg);
    EXPECT_EQ(validate(cfg), bc.expected) << bc.name << ": " << to_string(validate(cfg));
  }
}

// Values at the edges of the valid ranges are accepted.
TEST(Config, EdgeValuesAreAccepted) {
  ControllerConfig cfg;
  cfg.tde_delay_s = cfg.dt_s;  // h = Ts
  EXPECT_EQ(validate(cfg), ConfigError::kOk);
  cfg.tde_delay_s = kTdeMaxDelayPeriods * cfg.dt_s;
  EXPECT_EQ(validate(cfg), ConfigError::kOk);
  EXPECT_EQ(tde_delay_periods(cfg), kTdeMaxDelayPeriods);
  cfg.tde_delay_s = 0.4;
  cfg.dt_s = 0.1;
  EXPECT_EQ(tde_delay_periods(cfg), 4);  // 0.4 / 0.1 is 4.000000000000001 in binary
  cfg.delta = Vec4::Ones();
  cfg.gsta.mu1 = Vec4::Zero();  // pure linear GSTA
  cfg.force_limit = Vec4::Constant(kInf);
  cfg.pid.kp = Vec4::Zero();
  cfg.pid.integral_limit = Vec4::Constant(kInf);
  cfg.mhat = Vec4::Constant(400.0);
  cfg.windup_tolerance_n = 0.0;
  EXPECT_EQ(validate(cfg), ConfigError::kOk);
}

// Every ConfigError has a distinct human-readable text for logs.
TEST(Config, ErrorsHaveDistinctTexts) {
  std::vector<std::string_view> seen;
  for (int e = 0; e <= static_cast<int>(ConfigError::kBadModel); ++e) {
    const std::string_view text = to_string(static_cast<ConfigError>(e));
    EXPECT_FALSE(text.empty());
    for (const std::string_view other : seen) {
      EXPECT_NE(text, other);
    }
    seen.push_back(text);
  }
}

}  // namespace
}  // namespace auv::control
