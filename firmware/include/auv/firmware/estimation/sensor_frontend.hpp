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
// Validity, time and plausibility (docs/firmware.md, "Sample admission"), in this order:
//   1. a sample with a non-finite field is rejected (rejected_non_finite);
//   2. time: once begin_step() gave the front-end its clock, a sample stamped after the step time
//      is rejected (rejected_future), one older than its sensor's timeout is rejected
//      (rejected_too_old: it could never be fresh), one older than the latest admitted sample of
//      its sensor is rejected (rejected_out_of_order). Time rejections only count: they never
//      move the sensor's clock, so one hostile stamp cannot lock the real stream out;
//   3. a sample the sensor flags invalid (a DVL without bottom lock, an AHRS or depth fault) is
//      counted (invalid), marks the sensor degraded and does not replace the held value;
//   4. plausibility (PlausibilityConfig): a value outside its physical envelope, or changing from
//      the latest valid sample faster than the vehicle can (rate limit with a noise margin that
//      grows with the time between them), is rejected (rejected_implausible) and marks the sensor
//      degraded until the next valid sample. Every signal that drives the estimate has a rate
//      limit: DVL velocity, fix, depth, heading, yaw rate and the AhrsMotion acceleration (its
//      reference is the latest admitted sample within the AHRS timeout, else none);
//   5. trust: a sensor without a fresh valid sample (at start-up, or stale) is trusted again only
//      after confirm_samples consecutive samples consistent with one another (rate limits); until
//      then each sample is a candidate (counted in unconfirmed when an inconsistent one replaces
//      it). A single stray frame therefore never makes a missing or stale sensor look fresh.
// A sensor is usable while its latest valid sample is at most its timeout old; its age is never
// negative (a sample time after now is stale, not fresh).
//
// Real-time safety: every member function is allocation-free, exception-free and O(1).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "auv/control/types.hpp"
#include "auv/firmware/estimation/nav_filter.hpp"

namespace auv::firmware {

/// Monotonic time in nanoseconds (the firmware's one time base; zero is arbitrary): hal/time.hpp.
using hal::kNsPerMs;
using hal::kNsPerS;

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
  bool clipped = false;  ///< a component at the signal's range limit: not a measurement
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

/// Physical envelopes and rate limits of the vehicle's sensors (config [plausibility]). Every
/// limit > 0 except depth_min_m (may be negative: above the surface). A rate limit allows
/// max_rate * dt + margin between two samples dt apart.
struct PlausibilityConfig {
  double depth_min_m = -2.0;         ///< shallowest believable depth (waves, sensor offset)
  double depth_max_m = 300.0;        ///< deepest believable depth (the hull's rating)
  double depth_rate_max_m_s = 2.0;   ///< fastest believable vertical speed
  double depth_margin_m = 0.5;       ///< noise allowance of the depth rate limit
  double speed_max_m_s = 6.0;        ///< largest believable |u|, |v|, |w| and horizontal speed
  double accel_max_m_s2 = 20.0;      ///< largest believable |acceleration| per axis
  double velocity_margin_m_s = 0.3;  ///< noise allowance of the DVL's acceleration limit
  /// Rate limit of the acceleration (AhrsMotion, per axis): the fastest believable jerk, at
  /// least what the thrusters can do (twice their acceleration over half the model's lag).
  double jerk_max_m_s3 = 1500.0;
  double accel_margin_m_s2 = 1.0;    ///< noise allowance of the acceleration's rate limit
  double yaw_rate_max_rad_s = 16.0;  ///< largest believable |r|
  /// Rate limit of the yaw rate (Ahrs): the fastest believable yaw acceleration.
  double yaw_accel_max_rad_s2 = 100.0;
  double yaw_rate_margin_rad_s = 0.2;  ///< noise allowance of the yaw rate's rate limit
  double heading_margin_rad = 0.3;     ///< noise allowance of the heading's rate limit
  double position_max_m = 20000.0;     ///< largest believable |x|, |y| from the origin
  double position_margin_m = 5.0;      ///< noise allowance of the position's speed limit
  std::uint32_t confirm_samples = 2;   ///< consistent samples that make a sensor trusted (>= 1)
};

struct FrontEndConfig {
  VelocityPolicy velocity_policy = VelocityPolicy::kFilter;
  NavFilterConfig nav{};   ///< used by VelocityPolicy::kFilter
  double period_s = 0.05;  ///< control period (the filter's acceleration output averages over it)
  control::VehicleParams model{};  ///< nominal model used by VelocityPolicy::kModel
  /// Maximum age of the latest valid sample, per SensorId, ms. All > 0.
  std::array<double, kSensorCount> timeout_ms{1000.0, 5000.0, 250.0, 100.0};
  /// Sensors whose loss must trigger the failsafe, per SensorId.
  std::array<bool, kSensorCount> required{true, true, true, true};
  PlausibilityConfig plausibility{};
};

struct SensorCounters {
  std::uint64_t accepted = 0;
  std::uint64_t rejected_non_finite = 0;
  std::uint64_t rejected_out_of_order = 0;
  std::uint64_t invalid = 0;  ///< samples flagged invalid by the sensor (DVL: no bottom lock)
  std::uint64_t rejected_future = 0;       ///< stamped after the step time
  std::uint64_t rejected_too_old = 0;      ///< older than the sensor's timeout on arrival
  std::uint64_t rejected_implausible = 0;  ///< outside the envelope or over a rate limit
  std::uint64_t unconfirmed = 0;           ///< candidates replaced before the sensor was trusted
  std::uint64_t withdrawn = 0;  ///< samples withdrawn as strays (withdraw_last), any verdict
  /// samples refused because another frame with their counter was the more consistent one
  /// (contest_last)
  std::uint64_t contested = 0;
};

/// Bit of Health::failed_required_mask for the navigation filter (kFilter: health not usable:
/// missing, stale or fault).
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
  /// The step time samples are handed over in: the clock of the time rules above (and of the
  /// filter's). Call before the step's on_*() calls; before the first call there is no clock and
  /// only the order rule applies (unit tests of the estimators).
  void begin_step(TimeNs now_ns) {
    now_ns_ = now_ns;
    clock_set_ = true;
  }

  /// Whether a sample of `id` taken at t_ns (`motion`: an AhrsMotion sample, whose order is its
  /// own) is refused by the time rules above at every step time from earliest_now_ns on, whatever
  /// its values and whatever samples come before it: too old at earliest_now_ns, or behind a
  /// sample already seen (the order only moves forward until reset()). False when either rule
  /// could still admit it. `check_order` false judges the age only (a withdrawal of the
  /// sensor's last sample comes first). For the receiver's counter verdict (docs/protocol.md,
  /// "Counter").
  bool refused_by_time_rules(SensorId id, bool motion, TimeNs t_ns, TimeNs earliest_now_ns,
                             bool check_order = true) const;

  /// Withdraws the last DVL, position or depth sample handed to on_dvl/on_position/on_depth,
  /// whose frame the link showed to be a stray (the sender's next frame continued the one before
  /// it: docs/protocol.md, "Counter"): the sensor's admission state (order, reference value,
  /// trust) and its output state are put back as they were before that call, and a measurement
  /// it gave the navigation filter is taken back unless already fused. Only when that sample's
  /// time is t_ns (the stray's) and it was the sensor's last call that passed the time and order
  /// rules; counted in
  /// SensorCounters::withdrawn. AHRS: not supported (false), its two messages share the
  /// sensor's state.
  bool withdraw_last(SensorId id, TimeNs t_ns);

  /// The link accepted two different frames with one counter of the DVL, position or depth
  /// (docs/protocol.md, "Counter"): one is a stray, and the link cannot tell which. The next
  /// on_dvl/on_position/on_depth call of `id` is the second; the first was the sample taken at
  /// t_ns. When the first was admitted as the sensor's valid value over a trusted reference and
  /// the second is valid and inside the envelope, the one nearer the reference (the valid value
  /// before the first; largest component difference) is kept: the first is withdrawn
  /// (withdraw_last) or the second refused (SensorCounters::contested). Otherwise the second is
  /// judged by the rules alone. Applies to that next call only. AHRS: ignored.
  void contest_last(SensorId id, TimeNs t_ns);

  /// withdraw_last for the AHRS's AhrsMotion stream (its order, rate-limit reference and
  /// admitted value are its own): withdraws the last on_ahrs_motion sample if it was taken at
  /// t_ns, and its accelerometer sample in the filter unless already integrated past
  /// (NavFilter::withdraw_accel). Counted in motion_counters().withdrawn.
  bool withdraw_last_motion(TimeNs t_ns);
  /// contest_last for the AhrsMotion stream: the next on_ahrs_motion call is the second frame,
  /// the first was the sample taken at t_ns; decided as contest_last does, on the acceleration.
  void contest_last_motion(TimeNs t_ns);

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
  /// Forgets every sample (a new time base); the sensor counters run on (the filter's restart).
  void reset();

 private:
  /// Up to three values of one sample, in the sensor's order (DVL u v w; position x y; depth;
  /// AHRS heading).
  struct Values {
    std::array<double, 3> v{};
    std::size_t n = 0;
  };
  /// Rules 1-5 above for one sample; true when it is admitted as the sensor's new valid value.
  bool admit(SensorId id, TimeNs t_ns, bool finite, bool flag_valid, bool in_envelope,
             const Values& values);
  /// The rate limits: can the vehicle go from `a` (at a_ns) to `b` (at b_ns)?
  bool consistent(SensorId id, const Values& a, TimeNs a_ns, const Values& b, TimeNs b_ns) const;
  void mark_valid(SensorId id, TimeNs t_ns);
  /// An untrusted sensor's sample (values at t_ns, already past the order and envelope checks)
  /// becomes the candidate: the run of mutually consistent candidates grows by one, or restarts
  /// at one (counted in unconfirmed when it replaces one). Orders the sensor's later samples
  /// after t_ns. true once the run reaches confirm_samples.
  bool confirm_candidate(SensorId id, TimeNs t_ns, const Values& values);
  void advance_dead_reckoning(TimeNs now_ns, const control::Vec4& body_vel);
  control::Vec4 predicted_velocity(TimeNs now_ns) const;
  bool dvl_fresh(TimeNs now_ns) const;

  FrontEndConfig cfg_;
  NavFilter filter_;
  NavOutput nav_{};
  TimeNs now_ns_ = 0;
  bool clock_set_ = false;
  SensorCounters motion_counters_{};
  TimeNs last_motion_ns_ = 0;
  bool have_motion_ = false;
  /// The latest AhrsMotion sample admitted: the reference of its rate limit.
  AhrsMotionSample motion_valid_{};
  bool have_motion_valid_ = false;
  /// A pending contest_last / contest_last_motion.
  struct Contest {
    bool pending = false;
    TimeNs t_ns = 0;  ///< the contested (first) sample's time
  };
  /// The motion state one on_ahrs_motion call may change, saved before it.
  struct MotionUndo {
    bool armed = false;
    bool in_filter = false;
    TimeNs t_ns = 0;
    TimeNs last_motion_ns = 0;
    bool have_motion = false;
    AhrsMotionSample motion_valid{};
    bool have_motion_valid = false;
  };
  MotionUndo motion_undo_{};
  Contest motion_contest_{};
  /// Settles a pending contest_last_motion before the second sample is judged: false when that
  /// sample is refused.
  bool resolve_motion_contest(const AhrsMotionSample& s, bool usable);
  /// The AhrsMotion rate limit of `s` against the admitted `ref` (none beyond the AHRS timeout).
  bool motion_consistent(const AhrsMotionSample& ref, const AhrsMotionSample& s) const;
  std::array<SensorCounters, kSensorCount> counters_{};
  std::array<TimeNs, kSensorCount> last_valid_ns_{};
  std::array<TimeNs, kSensorCount> last_seen_ns_{};
  std::array<bool, kSensorCount> have_valid_{};
  std::array<bool, kSensorCount> have_seen_{};
  std::array<bool, kSensorCount> latest_invalid_{};
  /// Invalid-flagged or refused samples in a row since the last admitted one.
  std::array<std::uint16_t, kSensorCount> bad_run_{};
  std::array<Values, kSensorCount> valid_values_{};  ///< the latest valid sample's values
  std::array<Values, kSensorCount> candidate_{};     ///< untrusted sensor: the latest candidate
  std::array<TimeNs, kSensorCount> candidate_ns_{};
  std::array<std::uint32_t, kSensorCount> candidate_count_{};  ///< consistent candidates in a row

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

  /// The state one on_dvl/on_position/on_depth call may change, saved by admit() once the
  /// sample passed the rules that change nothing (finite, future, age, order): a sample those
  /// refuse leaves the previous sample withdrawable (withdraw_last).
  struct Undo {
    bool armed = false;
    bool in_filter = false;  ///< the call handed a measurement to the filter
    TimeNs t_ns = 0;         ///< the sample's time
    TimeNs last_valid_ns = 0;
    TimeNs last_seen_ns = 0;
    bool have_valid = false;
    bool have_seen = false;
    bool latest_invalid = false;
    std::uint16_t bad_run = 0;
    Values valid_values{};
    Values candidate{};
    TimeNs candidate_ns = 0;
    std::uint32_t candidate_count = 0;
    DvlSample dvl{};
    DepthSample depth{};
    double depth_rate_m_s = 0.0;
    double x_m = 0.0;
    double y_m = 0.0;
    TimeNs dr_time_ns = 0;
    bool dr_started = false;
  };
  void save_undo(SensorId id, TimeNs t_ns);
  std::array<Undo, kSensorCount> undo_{};

  /// Settles a pending contest_last before the second sample is judged: false when that sample
  /// is refused.
  bool resolve_contest(SensorId id, TimeNs t_ns, bool usable, const Values& values);
  /// What a contest compares with: the filter's estimate of the sensor's quantity (body velocity,
  /// x and y, depth) while it is usable and the filter policy is on, else `before` (the valid
  /// value before the contested sample).
  Values contest_reference(SensorId id, const Values& before) const;
  std::array<Contest, kSensorCount> contest_{};
};

}  // namespace auv::firmware
