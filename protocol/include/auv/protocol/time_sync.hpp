// TimeSync follower: how a node that does not own the bus's time (a sensor, the simulator's
// sensor node) learns the offset from its own clock to the firmware's, the bus's time master
// (docs/protocol.md, "Time base").
//
// Two-step, as DroneCAN's GlobalTimeSync: TimeSync number n carries the master's time of the
// transmission of TimeSync n - 1. The follower keeps its own reception stamp of every TimeSync;
// when TimeSync n arrives it pairs the carried time with its stamp of n - 1 (same master run:
// previous_valid, sequence consecutive, at most max_pair_gap_ns apart) and gets one measurement
//   offset = master_time(n - 1) - local_rx_time(n - 1)     (master = local + offset)
// which is short of the true offset by the frame's transmission and reception latency (one frame
// time on a real bus, tens of us on vcan) plus the master's delay between its stamp and the send.
//
// Filter: the first two measurements that agree within outlier_ns lock it (a single measurement
// is never trusted: one stalled transmission would otherwise set the offset); once locked each
// measurement within outlier_ns of the estimate moves it by gain * residual; a measurement
// farther is rejected and counted, and reset_after_outliers consecutive rejections unlock it (the
// master restarted or its clock stepped), so the next agreeing pair locks the new offset.
// synchronized(now) holds while locked and the latest accepted measurement is at most
// holdover_ns old.
//
// Pure: no clock, no I/O; allocation-free, exception-free, O(1).
#pragma once

#include <cstdint>

#include "auv/protocol/messages.hpp"

namespace auv::proto {

struct TimeSyncFollowerConfig {
  std::int64_t max_pair_gap_ns = 1'500'000'000;  ///< consecutive TimeSyncs farther apart: no pair
  std::int64_t outlier_ns = 2'000'000;           ///< |measurement - estimate| above: rejected
  std::uint32_t reset_after_outliers = 3;        ///< consecutive rejections that unlock
  double gain = 0.25;                            ///< 0 < gain <= 1
  std::int64_t holdover_ns = 5'000'000'000;      ///< synchronized this long after an update
};

/// What one TimeSync did to the follower.
enum class TimeSyncVerdict : std::uint8_t {
  kNoPair = 0,  ///< nothing to pair it with (first frame, gap, sequence jump, previous invalid)
  kCandidate,   ///< unlocked: kept as the candidate the next measurement must agree with
  kLocked,      ///< unlocked -> locked by two agreeing measurements
  kAccepted,    ///< locked: the estimate moved towards the measurement
  kOutlier,     ///< locked: rejected
  kUnlocked,    ///< locked: rejected, and the reset_after_outliers-th in a row: unlocked
};

struct TimeSyncFollowerCounters {
  std::uint64_t received = 0;
  std::uint64_t measurements = 0;  ///< paired frames
  std::uint64_t accepted = 0;      ///< measurements that locked or moved the estimate
  std::uint64_t outliers = 0;
  std::uint64_t relocks = 0;  ///< unlocks after consecutive outliers
};

class TimeSyncFollower {
 public:
  explicit TimeSyncFollower(const TimeSyncFollowerConfig& cfg = {}) : cfg_(cfg) {}

  /// One received TimeSync and its reception time on the follower's clock (ns), non-decreasing.
  TimeSyncVerdict on_time_sync(const proto::TimeSync& msg, std::int64_t local_rx_ns);

  /// Locked, and the latest accepted measurement at most holdover_ns before local_now_ns.
  bool synchronized(std::int64_t local_now_ns) const;
  bool locked() const { return locked_; }
  /// master time = local time + offset_ns(); meaningful once locked.
  std::int64_t offset_ns() const { return offset_ns_; }
  std::int64_t to_master_ns(std::int64_t local_ns) const { return local_ns + offset_ns_; }
  const TimeSyncFollowerCounters& counters() const { return counters_; }

 private:
  TimeSyncFollowerConfig cfg_;
  bool have_previous_ = false;
  std::uint8_t previous_sequence_ = 0;
  std::int64_t previous_rx_ns_ = 0;
  bool locked_ = false;
  bool have_candidate_ = false;
  std::int64_t candidate_ns_ = 0;
  std::int64_t offset_ns_ = 0;
  std::int64_t last_update_ns_ = 0;
  std::uint32_t consecutive_outliers_ = 0;
  TimeSyncFollowerCounters counters_{};
};

}  // namespace auv::proto
