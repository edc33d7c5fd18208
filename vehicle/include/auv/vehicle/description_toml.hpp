// The readers of the vehicle description's two tables, for a loader that reads an auv-fw
// configuration with one cfg::Reader (the firmware's parse_config(), parse_vehicle_description()).
// Each reads one table of the file's root into one struct; the first problem is recorded in the
// Reader, naming the key. Keys, bounds and messages are documented in docs/firmware.md
// ("Configuration bounds").
#pragma once

#include <string>
#include <string_view>

#include "auv/config/config_schema.hpp"
#include "auv/control/types.hpp"
#include "auv/vehicle/allocation.hpp"
#include "auv/vehicle/description.hpp"

namespace auv::vehicle {

/// An auv-fw config file's text as TOML (config::parse_document()); false with its error after
/// "config: ". Both readers of the file (the firmware's parse_config(),
/// parse_vehicle_description()) parse through it and word issues with config_file_issue().
bool parse_config_file_text(std::string_view text, toml::table& root, std::string& error);
/// The Reader formatter of an auv-fw config file: an issue as "config: KEY WHAT".
std::string config_file_issue(const auv::config::Issue& i);

/// root's [vehicle] table: every VehicleParams field (vehicle_params_fields(), shared with
/// scenario files' [plant]).
void read_vehicle(auv::config::Reader& r, control::VehicleParams& out);

/// root's [[thrusters]] array: 1 to kMaxThrusters tables {name, x_m, y_m, direction, max_thrust_n},
/// each position within 100 m of the CG, each direction a unit vector, each limit in
/// (0, the ThrusterSetpoints frame's range], and a geometry that can produce every generalized
/// force (validate() == kOk). Sets out.count and out.thrusters and names[0, count);
/// out.saturation is left as it is.
void read_thrusters(auv::config::Reader& r, AllocationConfig& out, ThrusterNames& names);

}  // namespace auv::vehicle
