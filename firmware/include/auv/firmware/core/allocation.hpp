// The thrust allocation the firmware runs, under the names the firmware's code uses. The
// allocation is part of the vehicle description shared with the simulator's plant and lives in
// vehicle/ (auv/vehicle/allocation.hpp documents the model, the inverse and the saturation).
#pragma once

#include "auv/vehicle/allocation.hpp"

namespace auv::firmware {

using vehicle::AllocationConfig;
using vehicle::AllocationError;
using vehicle::AllocationResult;
using vehicle::AllocMatrix;
using vehicle::cyclops_default_allocation;
using vehicle::kMaxThrusters;
using vehicle::PinvMatrix;
using vehicle::SaturationStrategy;
using vehicle::ThrustAllocator;
using vehicle::ThrusterSpec;
using vehicle::ThrustVec;
using vehicle::validate;

}  // namespace auv::firmware
