// The readers of the vehicle description's two tables, for a loader that has already parsed an
// auv-fw configuration (the firmware's parse_config()). Each takes the file's root table and fills
// one struct; on failure it returns false and sets `error` to one line naming the key (the
// "config: <key> <what>" form of description.hpp). Keys, bounds and messages are documented in
// docs/firmware.md ("Configuration bounds"). Callers link toml++ themselves.
#pragma once

#include <toml++/toml.h>

#include <string>

#include "auv/control/types.hpp"
#include "auv/vehicle/allocation.hpp"
#include "auv/vehicle/description.hpp"

namespace auv::vehicle {

/// root's [vehicle] table: every VehicleParams field, masses and inertia in (0, 1e6], damping in
/// [0, 1e6], buoyancy in [-1e5, 1e5] N.
bool read_vehicle(const toml::table& root, control::VehicleParams& out, std::string& error);

/// root's [[thrusters]] array: 1 to kMaxThrusters tables {name, x_m, y_m, direction, max_thrust_n},
/// each position within 100 m of the CG, each direction a unit vector, each limit in
/// (0, the ThrusterSetpoints frame's range], and a geometry that can produce every generalized
/// force (validate() == kOk). Sets out.count and out.thrusters and names[0, count);
/// out.saturation is left as it is.
bool read_thrusters(const toml::table& root, AllocationConfig& out, ThrusterNames& names,
                    std::string& error);

}  // namespace auv::vehicle
