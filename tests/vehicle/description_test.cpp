// The vehicle description reader (auv/vehicle/description.hpp): the shipped auv-fw configs read
// to the very model and geometry the firmware's loader reads, refusals name the key, and the
// file's firmware tables are not looked at.
#include "auv/vehicle/description.hpp"

#include <gtest/gtest.h>

#include <string>

#include "auv/firmware/core/config.hpp"
#include "auv/hal/text_file.hpp"

namespace {

using auv::vehicle::VehicleDescription;

const std::string kFwDir = AUV_FW_CONFIG_DIR;

std::string shipped_text(const std::string& file) {
  std::string text;
  std::string error;
  EXPECT_TRUE(auv::hal::read_text_file(kFwDir + "/" + file, text, error)) << error;
  return text;
}

/// `text` with the first `from` replaced by `to` (the test fails when `from` is absent).
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) {
    text.replace(at, from.size(), to);
  }
  return text;
}

/// parse_vehicle_description's error for `text`, "" when it is accepted.
std::string refusal(const std::string& text) {
  VehicleDescription d;
  std::string error;
  const bool ok = auv::vehicle::parse_vehicle_description(text, d, error);
  EXPECT_EQ(ok, error.empty()) << error;
  return error;
}

TEST(VehicleDescription, ShippedConfigsReadAsTheFirmwareReadsThem) {
  for (const char* file : {"auv-fw.toml", "auv-fw-realistic.toml"}) {
    SCOPED_TRACE(file);
    VehicleDescription d;
    std::string error;
    ASSERT_TRUE(auv::vehicle::load_vehicle_description(kFwDir + "/" + file, d, error)) << error;
    auv::firmware::FirmwareConfig fw;
    ASSERT_TRUE(auv::firmware::load_config(kFwDir + "/" + file, fw, error)) << error;

    const auv::control::VehicleParams& a = d.model;
    const auv::control::VehicleParams& b = fw.controller.model;
    EXPECT_EQ(a.m_u_kg, b.m_u_kg);
    EXPECT_EQ(a.m_v_kg, b.m_v_kg);
    EXPECT_EQ(a.m_w_kg, b.m_w_kg);
    EXPECT_EQ(a.i_r_kgm2, b.i_r_kgm2);
    EXPECT_EQ(a.k_u, b.k_u);
    EXPECT_EQ(a.k_uu, b.k_uu);
    EXPECT_EQ(a.k_v, b.k_v);
    EXPECT_EQ(a.k_vv, b.k_vv);
    EXPECT_EQ(a.k_w, b.k_w);
    EXPECT_EQ(a.k_ww, b.k_ww);
    EXPECT_EQ(a.k_r, b.k_r);
    EXPECT_EQ(a.k_rr, b.k_rr);
    EXPECT_EQ(a.buoyancy_w_n, b.buoyancy_w_n);

    ASSERT_EQ(d.allocation.count, fw.allocation.count);
    EXPECT_GT(d.allocation.count, 0U);
    EXPECT_EQ(auv::vehicle::validate(d.allocation), auv::vehicle::AllocationError::kOk);
    for (std::size_t i = 0; i < d.allocation.count; ++i) {
      const auv::vehicle::ThrusterSpec& s = d.allocation.thrusters[i];
      const auv::vehicle::ThrusterSpec& t = fw.allocation.thrusters[i];
      EXPECT_EQ(s.x_m, t.x_m) << i;
      EXPECT_EQ(s.y_m, t.y_m) << i;
      EXPECT_EQ(s.direction, t.direction) << i;
      EXPECT_EQ(s.max_thrust_n, t.max_thrust_n) << i;
      EXPECT_EQ(d.thruster_names[i], fw.thruster_names[i]) << i;
      EXPECT_FALSE(d.thruster_names[i].empty()) << i;
    }
    // Same geometry, same allocation matrix.
    const auv::vehicle::ThrustAllocator mine(d.allocation);
    const auv::vehicle::ThrustAllocator theirs(fw.allocation);
    EXPECT_EQ(mine.matrix(), theirs.matrix());
  }
}

TEST(VehicleDescription, RefusalsNameTheKey) {
  const std::string text = shipped_text("auv-fw.toml");
  ASSERT_EQ(refusal(text), "");
  EXPECT_EQ(refusal(replaced(text, "m_u_kg = 391.5", "m_u_kg = -1.0")),
            "config: vehicle.m_u_kg must be in (0, 1e+06], got -1");
  EXPECT_EQ(refusal(replaced(text, "k_rr = 16.53", "k_rr = \"x\"")),
            "config: vehicle.k_rr must be a number");
  EXPECT_EQ(refusal(replaced(text, "buoyancy_w_n = -5.0", "buoyancy_w_n = -5.0\nbuoyancy = 1")),
            "config: vehicle.buoyancy is not a known field");
  EXPECT_EQ(refusal(replaced(text, "\n[vehicle]", "\n[vehicle_typo]")),
            "config: vehicle is missing");
  EXPECT_EQ(refusal(replaced(text, "max_thrust_n = 400.0", "max_thrust_n = -5")),
            "config: thrusters[0].max_thrust_n must be > 0, got -5");
  EXPECT_EQ(refusal(replaced(text, "direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.6, 0.6]")),
            "config: thrusters[0].direction must be a unit vector, got length 0.848528");
  EXPECT_EQ(refusal(replaced(text, "name = \"heave_port\"", "name = \"heave_port\"\nrpm = 3")),
            "config: thrusters[0].rpm is not a known field");
  std::string no_thrusters = text;
  for (std::size_t at = no_thrusters.find("\n[[thrusters]]"); at != std::string::npos;
       at = no_thrusters.find("\n[[thrusters]]")) {
    no_thrusters.replace(at, 14, "\n[[thruster]]");
  }
  EXPECT_EQ(refusal(no_thrusters), "config: thrusters is missing");
  EXPECT_EQ(refusal("[vehicle\n").rfind("config: TOML syntax error at line 1", 0), 0U);
}

// Every thruster vertical: no surge, sway or yaw can be produced.
TEST(VehicleDescription, RefusesAGeometryThatCannotProduceEveryForce) {
  std::string text = shipped_text("auv-fw.toml");
  for (const char* d : {"direction = [1.0, 0.0, 0.0]", "direction = [0.0, 1.0, 0.0]"}) {
    for (std::size_t at = text.find(d); at != std::string::npos; at = text.find(d)) {
      text.replace(at, std::string(d).size(), "direction = [0.0, 0.0, 1.0]");
    }
  }
  EXPECT_EQ(refusal(text),
            "config: thrusters cannot produce every generalized force F_u, F_v, F_w, T_r "
            "(allocation matrix has rank < 4)");
}

// The file's other tables are the firmware's: a firmware key out of range does not concern the
// vehicle description.
TEST(VehicleDescription, IgnoresTheFirmwaresTables) {
  const std::string text =
      replaced(shipped_text("auv-fw.toml"), "\n[vehicle]", "\n[made_up]\nx = 1\n\n[vehicle]");
  VehicleDescription d;
  std::string error;
  EXPECT_TRUE(auv::vehicle::parse_vehicle_description(text, d, error)) << error;
  auv::firmware::FirmwareConfig fw;
  EXPECT_FALSE(auv::firmware::parse_config(text, fw, error));
  EXPECT_EQ(error, "config: made_up is not a known field");
}

TEST(VehicleDescription, MissingFileIsAnError) {
  VehicleDescription d;
  std::string error;
  EXPECT_FALSE(auv::vehicle::load_vehicle_description("/nonexistent/auv-fw.toml", d, error));
  EXPECT_EQ(error.rfind("config: ", 0), 0U) << error;
  EXPECT_NE(error.find("/nonexistent/auv-fw.toml"), std::string::npos) << error;
}

}  // namespace
