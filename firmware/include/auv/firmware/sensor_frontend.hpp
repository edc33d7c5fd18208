// Sensor front-end: keeps the latest valid sample of each sensor with its sample time and turns
// them into the control::StateEstimate the controller is given, plus a health verdict.
//
// Sensors (body frame x forward, y starboard, z down; inertial NED; see control/types.hpp):
//   DVL       body velocity u, v, w and a bottom-lock flag (no lock: velocity not usable)
//   position  an inertial x, y fix (from the DVL's navigation or an acoustic system)
//   depth     pressure depth z, positive down
//   AHRS      heading psi and yaw rate r
//
// Policy between slow updates (docs/firmware.md, "Sensor front-end"):
//   - psi, r, z: the latest valid sample is held (AHRS and depth are fast).
//   - body velocity u, v, w (FrontEndConfig::velocity_policy):
//       kHold:  the latest valid DVL sample is held;
//       kModel: the latest valid DVL sample is propagated from its sample time to now through the
//               firmware's nominal model M dxi2 = G(xi2) + F, with F the generalized force the
//               thrusters were commanded to apply over that interval (record_applied_force) and r
//               from the AHRS. This compensates the DVL's latency and its slow rate; the TDE still
//               sees only these estimates, never simulator truth. The propagation covers at most
//               the last 320 ms (64 steps of 5 ms): bounded cost whatever the sample's age.
//   - x, y: dead reckoning. A position fix resets the estimate to the fix, advanced from the fix's
//     sample time to the current time with the held DVL velocity; every estimate() then integrates
//     J(psi) [u v]^T over the time since the previous call, with the latest AHRS heading and the
//     held DVL velocity. Without a valid DVL velocity the position is held.
//   The estimate is built from measurements only: nothing here reads simulator truth.
//
// Validity and freshness: a sample with a non-finite field, or a sample time older than the
// latest accepted one, is rejected and counted. A sample the sensor flags invalid (a DVL without
// bottom lock, an AHRS or depth sensor reporting a fault) is counted, marks the sensor degraded,
// and does not replace the held value. A sensor is usable while its latest valid sample is at most
// its timeout old.
//
// Real-time safety: every member function is allocation-free, exception-free and O(1).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "auv/control/types.hpp"
#include "auv/firmware/nav_filter.hpp"

namespace auv::firmware {

/// Monotonic time in nanoseconds (the firmware's one time base; zero is arbitrary).
inline constexpr TimeNs kNsPerMs = 1'000'000;
inline constexpr TimeNs kNsPerS = 1'000'000'000;

enum class SensorId : std::uint8_t { kDvl = 0, kPosition = 1, kDepth = 2, kAhrs = 3 };
inline constexpr std::size_t kSensorCount = 4;
std::string_view to_string(SensorId id);

enum class SensorStatus : std::uint8_t {
  kMissing = 0,   ///< no valid sample yet
  kOk = 1,        ///< latest valid sample within the timeout
  kDegraded = 2,  ///< within the timeout, but the latest sample was invalid (DVL lost lock)
  kStale = 3,     ///< latest valid sample older than the timeout
};
std::string_view to_string(SensorStatus status);
/// kOk and kDegraded are usable by the controller; kMissing and kStale are not.
constexpr bool usable(SensorStatus s) {
  return s == SensorStatus::kOk || s == SensorStatus::kDegraded;
}

struct DvlSample {
  TimeNs time_ns = 0;  ///< instant the velocity was measured (not when it arrived)
  double u_m_s = 0.0;
  double v_m_s = 0.0;
  double w_m_s = 0.0;
  bool bottom_lock = false;
};

struct PositionFix {
  TimeNs time_ns = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  bool valid = true;  ///< the source's own validity flag
};

struct DepthSample {
  TimeNs time_ns = 0;
  double depth_m = 0.0;
  bool valid = true;
};

struct AhrsSample {
  TimeNs time_ns = 0;
  double heading_rad = 0.0;
  double yaw_rate_rad_s = 0.0;
  bool valid = true;
};

/// AhrsMotion: body-frame free acceleration from the AHRS, same sample instant as its Ahrs.
struct AhrsMotionSample {
  TimeNs time_ns = 0;
  double accel_x_m_s2 = 0.0;
  double accel_y_m_s2 = 0.0;
  double accel_z_m_s2 = 0.0;
  bool valid = true;
};

/// kFilter: the navigation filter (nav_filter.hpp) gives pose, velocity and acceleration;
/// kHold and kModel are the earlier estimators, kept for comparison.
enum class VelocityPolicy : std::uint8_t { kHold = 0, kModel = 1, kFilter = 2 };
std::string_view to_string(VelocityPolicy policy);
bool parse_velocity_policy(std::string_view name, VelocityPolicy& out);

/// Forces remembered for the kModel prediction (one per control step): covers DVL age up to
/// kForceHistory control periods.
inline constexpr std::size_t kForceHistory = 64;

struct FrontEndConfig {
  VelocityPolicy velocity_policy = VelocityPolicy::kFilter;
  NavFilterConfig nav{};   ///< used by VelocityPolicy::kFilter
  double period_s = 0.05;  ///< control period (the filter's acceleration output averages over it)
  control::VehicleParams model{};  ///< nominal model used by VelocityPolicy::kModel
  /// Maximum age of the latest valid sample, per SensorId, ms. All > 0.
  std::array<double, kSensorCount> timeout_ms{1000.0, 5000.0, 250.0, 100.0};
  /// Sensors whose loss must trigger the failsafe, per SensorId.
  std::array<bool, kSensorCount> required{true, true, true, true};
};

struct SensorCounters {
  std::uint32_t accepted = 0;
  std::uint32_t rejected_non_finite = 0;
  std::uint32_t rejected_out_of_order = 0;
  std::uint32_t invalid = 0;  ///< samples flagged invalid by the sensor (DVL: no bottom lock)
};

/// Bit of Health::failed_required_mask for the navigation filter (kFilter: health stale or
/// missing).
inline constexpr std::uint8_t kNavFailedBit = 1U << kSensorCount;

struct Health {
  std::array<SensorStatus, kSensorCount> status{};
  std::array<double, kSensorCount> age_s{};  ///< age of the latest valid sample (inf if none)
  NavHealth nav = NavHealth::kMissing;       ///< the filter's verdict (kFilter only)
  /// Bit i (SensorId) set: required sensor i is not usable; kNavFailedBit: the navigation
  /// filter is not usable (kFilter). Zero = healthy.
  std::uint8_t failed_required_mask = 0;
  bool healthy() const { return failed_required_mask == 0; }
};

class SensorFrontEnd {
 public:
  explicit SensorFrontEnd(const FrontEndConfig& cfg);

  /// Each returns true when the sample was accepted (flagged invalid: false, but counted).
  bool on_dvl(const DvlSample& s);
  bool on_position(const PositionFix& s);
  bool on_depth(const DepthSample& s);
  bool on_ahrs(const AhrsSample& s);
  /// Counted with the AHRS (SensorId::kAhrs counters are for Ahrs frames; these have their own).
  bool on_ahrs_motion(const AhrsMotionSample& s);
  /// The step time samples are handed over in (the filter rejects samples stamped after it).
  /// Call before the step's on_*() calls.
  void begin_step(TimeNs now_ns) { now_ns_ = now_ns; }

  /// Advances the dead reckoning to now_ns and returns the estimate. Call once per control step
  /// with non-decreasing times. Fields of sensors never received are zero.
  control::StateEstimate estimate(TimeNs now_ns);
  /// Freshness and validity of every sensor at now_ns. Does not change the state.
  Health health(TimeNs now_ns) const;

  /// The generalized force applied from t_ns until the next call (body frame). Call once per
  /// control step, with non-decreasing times, after the allocation.
  void record_applied_force(TimeNs t_ns, const control::Vec4& force);

  /// The navigation filter's latest output (kFilter; estimate() computes it).
  const NavOutput& nav_output() const { return nav_; }
  const NavFilter& nav_filter() const { return filter_; }
  const SensorCounters& motion_counters() const { return motion_counters_; }
  /// Rate of change of depth from the last two depth samples, m/s (0 until two exist).
  double depth_rate_m_s() const { return depth_rate_m_s_; }
  const SensorCounters& counters(SensorId id) const {
    return counters_[static_cast<std::size_t>(id)];
  }
  /// Forgets every sample and counter (start-up).
  void reset();

 private:
  bool accept_time(SensorId id, TimeNs t_ns, bool finite);
  /// Counts a sample flagged invalid; returns true when the sample is valid.
  bool check_flag(SensorId id, bool valid);
  void mark_valid(SensorId id, TimeNs t_ns);
  void advance_dead_reckoning(TimeNs now_ns, const control::Vec4& body_vel);
  control::Vec4 predicted_velocity(TimeNs now_ns) const;
  bool dvl_fresh(TimeNs now_ns) const;

  FrontEndConfig cfg_;
  NavFilter filter_;
  NavOutput nav_{};
  TimeNs now_ns_ = 0;
  SensorCounters motion_counters_{};
  TimeNs last_motion_ns_ = 0;
  bool have_motion_ = false;
  std::array<SensorCounters, kSensorCount> counters_{};
  std::array<TimeNs, kSensorCount> last_valid_ns_{};
  std::array<TimeNs, kSensorCount> last_seen_ns_{};
  std::array<bool, kSensorCount> have_valid_{};
  std::array<bool, kSensorCount> have_seen_{};
  std::array<bool, kSensorCount> latest_invalid_{};

  DvlSample dvl_{};
  DepthSample depth_{};
  AhrsSample ahrs_{};
  double depth_rate_m_s_ = 0.0;

  struct AppliedForce {
    TimeNs time_ns = 0;
    control::Vec4 force = control::Vec4::Zero();
  };
  std::array<AppliedForce, kForceHistory> forces_{};
  std::size_t force_head_ = 0;  ///< index of the newest entry
  std::size_t force_count_ = 0;

  double x_m_ = 0.0;
  double y_m_ = 0.0;
  TimeNs dr_time_ns_ = 0;
  bool dr_started_ = false;
};

}  // namespace auv::firmware
