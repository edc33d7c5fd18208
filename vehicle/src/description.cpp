#include "auv/vehicle/description.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <sstream>

#include "auv/hal/text_file.hpp"
#include "auv/protocol/messages.hpp"
#include "auv/vehicle/controller_schema.hpp"
#include "auv/vehicle/description_toml.hpp"

namespace auv::vehicle {
namespace cfg = auv::config;
namespace {

using cfg::closed;
using cfg::one;
using cfg::open_lo;

std::string fmt_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

/// Largest thrust a ThrusterSetpoints frame carries.
constexpr double kSetpointRangeN = proto::tables::kSetpoints0[1].max;
constexpr double kMaxLeverArmM = 100.0;  ///< thruster position from the CG

using ThF = cfg::Field<ThrusterSpec>;
constexpr std::array<ThF, 4> kThruster{
    ThF::number("x_m", "", closed(-kMaxLeverArmM, kMaxLeverArmM),
                [](auto& t) { return one(t.x_m); }),
    ThF::number("y_m", "", closed(-kMaxLeverArmM, kMaxLeverArmM),
                [](auto& t) { return one(t.y_m); }),
    ThF::array(
        "direction", "", closed(-1.0, 1.0), [](auto& t) { return std::span<double>(t.direction); },
        false),
    ThF::number("max_thrust_n", "", open_lo(0.0, cfg::kNoBound),
                [](auto& t) { return one(t.max_thrust_n); }),
};
using NameF = cfg::Field<std::string>;
constexpr std::array<NameF, 1> kThrusterName{
    NameF::text("name", [](std::string& s) -> std::string& { return s; })};

void read_thruster_tables(cfg::Reader& r, AllocationConfig& allocation, ThrusterNames& names) {
  if (!r.ok()) {
    return;
  }
  const toml::node* n = r.node("thrusters");
  if (n == nullptr) {
    r.fail("thrusters", cfg::Problem::kMissing, "is missing");
    return;
  }
  const auto* arr = n->as_array();
  if (arr == nullptr || !arr->is_array_of_tables()) {
    r.fail("thrusters", cfg::Problem::kWrongType, "must be an array of tables ([[thrusters]])");
    return;
  }
  if (arr->empty() || arr->size() > kMaxThrusters) {
    r.fail("thrusters", cfg::Problem::kOutOfRange,
           "must list 1 to " + std::to_string(kMaxThrusters) + " thrusters, got " +
               std::to_string(arr->size()));
    return;
  }
  allocation.count = arr->size();
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::table* t = (*arr)[i].as_table();
    const std::string path = "thrusters[" + std::to_string(i) + "]";
    ThrusterSpec& spec = allocation.thrusters[i];
    r.read_table(t, path, names[i], {kThrusterName}, {"x_m", "y_m", "direction", "max_thrust_n"});
    r.read_table(t, path, spec, {kThruster}, {"name"});
    if (!r.ok()) {
      return;
    }
    if (spec.max_thrust_n > kSetpointRangeN) {
      r.fail(path + ".max_thrust_n", cfg::Problem::kOutOfRange,
             "must be <= " + fmt_number(kSetpointRangeN) + " (the setpoint frame's range), got " +
                 cfg::format_number(spec.max_thrust_n));
      return;
    }
    const double norm =
        std::sqrt(spec.direction[0] * spec.direction[0] + spec.direction[1] * spec.direction[1] +
                  spec.direction[2] * spec.direction[2]);
    if (std::abs(norm - 1.0) > 1e-6) {
      r.fail(path + ".direction", "must be a unit vector, got length " + fmt_number(norm));
      return;
    }
  }
  switch (validate(allocation)) {
    case AllocationError::kOk:
      break;
    case AllocationError::kRankDeficient:
      r.fail("thrusters",
             "cannot produce every generalized force F_u, F_v, F_w, T_r (allocation matrix "
             "has rank < 4)");
      break;
    case AllocationError::kBadCount:
    case AllocationError::kBadThruster:
      r.fail("thrusters", "geometry refused");
      break;
  }
}

}  // namespace

void read_vehicle(cfg::Reader& r, control::VehicleParams& p) {
  r.read("vehicle", p, {vehicle_params_fields()});
}

void read_thrusters(cfg::Reader& r, AllocationConfig& allocation, ThrusterNames& names) {
  read_thruster_tables(r, allocation, names);
}

bool parse_config_file_text(std::string_view text, toml::table& root, std::string& error) {
  if (!cfg::parse_document(text, root, error)) {
    error = "config: " + error;
    return false;
  }
  return true;
}

std::string config_file_issue(const cfg::Issue& i) {
  return "config: " + i.key + " " + i.what;
}

bool parse_vehicle_description(std::string_view toml_text, VehicleDescription& out,
                               std::string& error) {
  error.clear();
  toml::table root;
  if (!parse_config_file_text(toml_text, root, error)) {
    return false;
  }
  VehicleDescription d;
  // The same Reader, messages and order as the firmware's parse_config(); the file's other
  // tables belong to the firmware and are not looked at.
  cfg::Reader r(root, cfg::Presence::kAll, config_file_issue);
  read_vehicle(r, d.model);
  read_thrusters(r, d.allocation, d.thruster_names);
  if (!r.ok()) {
    error = r.error();
    return false;
  }
  out = std::move(d);
  return true;
}

bool load_vehicle_description(const std::string& path, VehicleDescription& out,
                              std::string& error) {
  std::string text;
  if (!hal::read_text_file(path, text, error)) {
    error = "config: " + error;
    return false;
  }
  return parse_vehicle_description(text, out, error);
}

}  // namespace auv::vehicle
