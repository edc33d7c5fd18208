// Thrust allocation: generalized body force [F_u F_v F_w T_r] -> per-thruster thrust, through a
// configurable geometry. Part of the vehicle description (vehicle/): the firmware allocates with it
// and the simulator's plant applies thrust through the same geometry.
//
// Model (body frame, x forward, y starboard, z down, as control/types.hpp): thruster i at
// horizontal position (x_i, y_i) pushing with thrust t_i along the unit vector d_i produces
//   F_u = d_x t,  F_v = d_y t,  F_w = d_z t,  T_r = (x d_y - y d_x) t
// so F = B t with B a 4 x N matrix. Roll and pitch moments are outside the 4-DOF model and ignored.
//
// Inverse: the weighted minimum-norm right inverse P = W^-1 B^T (B W^-1 B^T)^-1, W = diag(1/max_i),
// i.e. the solution minimising sum t_i^2 / max_i: thrusters sharing an axis carry loads in
// proportion to their capacity and so reach their limits together (equal thrusters: the plain
// pseudo-inverse). P is computed once, at construction (start-up); allocate() is allocation-free.
//
// Saturation strategies (AllocationConfig::saturation):
//   kScale: if any |t_i| > max_i the whole vector is scaled by min_i(max_i / |t_i|). The achieved
//           force keeps the commanded direction, with every axis shortened by the same factor.
//   kClip:  each t_i is clipped to [-max_i, max_i] independently. Axes served by unsaturated
//           thrusters keep their full value; the achieved force may change direction.
//   kGroupScale: kScale within each independent axis group, by the group's own factor. Axes a and
//           b share a group when some thruster acts on both (B's sparsity, closed transitively).
//           Thrusters then serve one group only and P is block-diagonal by group, so scaling a
//           group's thrusters scales that group's generalized forces and no others. Cyclops: heave
//           {F_w} (thrusters 0-1) and horizontal {F_u, F_v, T_r} (2-7): saturating the 400 N heave
//           thrusters no longer shortens the horizontal force. With one group it is kScale.
// In both cases allocate() returns the achieved force B t_sat, which the firmware hands to
// TrackingController::report_applied() so the controller's anti-windup and TDE history see what the
// thrusters were really asked to produce.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>

#include "auv/control/types.hpp"
#include "auv/protocol/messages.hpp"

namespace auv::vehicle {

/// Fixed capacity: the vehicle computer's thruster bus carries at most this many thrusters.
inline constexpr std::size_t kMaxThrusters = 8;

/// ThrusterSetpoints frames per control step: enough groups of the wire's
/// kThrustersPerSetpointFrame for kMaxThrusters.
inline constexpr std::uint8_t kSetpointFrames = static_cast<std::uint8_t>(
    (kMaxThrusters + proto::kThrustersPerSetpointFrame - 1) / proto::kThrustersPerSetpointFrame);

using ThrustVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, static_cast<int>(kMaxThrusters), 1>;
using AllocMatrix = Eigen::Matrix<double, 4, Eigen::Dynamic, 0, 4, static_cast<int>(kMaxThrusters)>;
using PinvMatrix = Eigen::Matrix<double, Eigen::Dynamic, 4, 0, static_cast<int>(kMaxThrusters), 4>;

struct ThrusterSpec {
  double x_m = 0.0;                          ///< position along body x (forward) from the CG
  double y_m = 0.0;                          ///< position along body y (starboard) from the CG
  std::array<double, 3> direction{1, 0, 0};  ///< unit thrust direction [x, y, z] for t > 0
  double max_thrust_n = 0.0;                 ///< |t| limit, same both ways, > 0
};

enum class SaturationStrategy : std::uint8_t { kScale = 0, kClip = 1, kGroupScale = 2 };

struct AllocationConfig {
  std::array<ThrusterSpec, kMaxThrusters> thrusters{};
  std::size_t count = 0;  ///< thrusters[0, count) are used
  SaturationStrategy saturation = SaturationStrategy::kScale;
};

/// Why a geometry was refused; kOk when usable.
enum class AllocationError : std::uint8_t {
  kOk = 0,
  kBadCount,       ///< count == 0 or > kMaxThrusters
  kBadThruster,    ///< a non-finite position, a non-unit direction or max thrust <= 0
  kRankDeficient,  ///< the thrusters cannot produce every one of the 4 generalized forces
};
AllocationError validate(const AllocationConfig& cfg);

/// The Cyclops 8-thruster layout assumed by this project (docs/firmware.md gives the reasons):
/// 0-1 vertical heave at (0, -/+0.30 m); 2-3 surge along +x at (-0.40 m, -/+0.30 m);
/// 4-7 lateral along +y at x = +/-0.53 m, y = -/+0.20 m (fore pair 4-5, aft pair 6-7).
AllocationConfig cyclops_default_allocation(double max_thrust_n);

struct AllocationResult {
  ThrustVec thrust_n;                              ///< saturated per-thruster thrust, size = count
  control::Vec4 achieved = control::Vec4::Zero();  ///< B * thrust_n: what is really applied
  std::uint8_t saturated_mask = 0;                 ///< bit i: thruster i was limited this step
  double scale =
      1.0;  ///< kScale: factor applied (1 = none); kGroupScale: the smallest group's; kClip: 1
  bool valid = true;  ///< false when the requested force was non-finite; thrust is then zero
};

class ThrustAllocator {
 public:
  /// Precondition: validate(cfg) == AllocationError::kOk. Computes B and P (start-up only).
  explicit ThrustAllocator(const AllocationConfig& cfg);

  /// Maps a requested generalized force to saturated thrusts. Allocation-free, never throws.
  /// A non-finite request yields zero thrust, achieved = 0 and valid = false.
  AllocationResult allocate(const control::Vec4& force) const;

  const AllocMatrix& matrix() const { return b_; }
  const PinvMatrix& pseudo_inverse() const { return p_; }
  std::size_t count() const { return cfg_.count; }
  const AllocationConfig& config() const { return cfg_; }
  /// Independent axis groups (kGroupScale), 1..4; group_of_axis(a) and group_of_thruster(i) are
  /// in [0, group_count()), groups numbered by their lowest axis.
  std::size_t group_count() const { return group_count_; }
  std::uint8_t group_of_axis(std::size_t axis) const { return axis_group_[axis]; }
  std::uint8_t group_of_thruster(std::size_t i) const { return thruster_group_[i]; }

 private:
  /// Brings out.thrust_n (P force, some thruster beyond its max_thrust_n) within the limits by
  /// cfg_.saturation: kScale scales all by the smallest limit ratio, kGroupScale each axis group
  /// by its own (out.scale: the smallest), kClip clips each thruster.
  void desaturate(AllocationResult& out) const;

  AllocationConfig cfg_;
  AllocMatrix b_;
  PinvMatrix p_;
  ThrustVec max_n_;
  std::array<std::uint8_t, 4> axis_group_{};
  std::array<std::uint8_t, kMaxThrusters> thruster_group_{};
  std::size_t group_count_ = 1;
};

}  // namespace auv::vehicle
