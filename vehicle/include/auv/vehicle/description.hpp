// The vehicle description every program reads from the same file: the 4-DOF physical model
// ([vehicle]) and the thruster geometry ([[thrusters]]) of an auv-fw configuration
// (firmware/config/auv-fw.toml documents every key). The firmware's loader reads these two tables
// through the same functions (description_toml.hpp) and the rest of the file itself; the
// simulator reads only the description, so its plant pushes through the thrusters the firmware
// allocates to.
//
// Every key is required and checked, unknown keys inside [vehicle] and [[thrusters]] are refused;
// the file's other tables belong to the firmware and are not looked at here. The first problem
// found is one message naming the key, e.g.  config: thrusters[3].max_thrust_n must be > 0, got -5
//
// Start-up only: reading allocates and uses toml++ (which may throw internally; nothing escapes).
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "auv/control/types.hpp"
#include "auv/vehicle/allocation.hpp"

namespace auv::vehicle {

/// [[thrusters]] name of each thruster, in allocation order; thruster_names[count, kMaxThrusters)
/// are empty.
using ThrusterNames = std::array<std::string, kMaxThrusters>;

struct VehicleDescription {
  control::VehicleParams model{};  ///< [vehicle]: masses with added mass, damping, buoyancy
  /// [[thrusters]]: count and geometry. `saturation` keeps its default here: the saturation
  /// strategy is the firmware's choice ([allocation] saturation, read by the firmware's loader).
  AllocationConfig allocation{};
  ThrusterNames thruster_names{};
};

/// Parses TOML text and reads its [vehicle] and [[thrusters]]. On failure returns false and sets
/// `error` to one line naming the key; `out` is then unspecified.
bool parse_vehicle_description(std::string_view toml_text, VehicleDescription& out,
                               std::string& error);
/// Reads `path` (UTF-8 checked) and calls parse_vehicle_description(); a missing or unreadable
/// file is an error too.
bool load_vehicle_description(const std::string& path, VehicleDescription& out, std::string& error);

}  // namespace auv::vehicle
