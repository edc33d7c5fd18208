#include "auv/protocol/time_sync.hpp"

#include <cmath>

namespace auv::proto {
namespace {

std::int64_t magnitude(std::int64_t v) {
  return v < 0 ? -v : v;
}

}  // namespace

TimeSyncVerdict TimeSyncFollower::on_time_sync(const proto::TimeSync& msg,
                                               std::int64_t local_rx_ns) {
  ++counters_.received;
  const auto expected_sequence =
      static_cast<std::uint8_t>((previous_sequence_ + 1U) % proto::kTimeSyncSequenceModulo);
  const bool paired = have_previous_ && msg.previous_valid &&
                      msg.sequence % proto::kTimeSyncSequenceModulo == expected_sequence &&
                      local_rx_ns - previous_rx_ns_ <= cfg_.max_pair_gap_ns;
  const std::int64_t previous_rx_ns = previous_rx_ns_;
  have_previous_ = true;
  previous_sequence_ = static_cast<std::uint8_t>(msg.sequence % proto::kTimeSyncSequenceModulo);
  previous_rx_ns_ = local_rx_ns;
  if (!paired) {
    return TimeSyncVerdict::kNoPair;
  }

  ++counters_.measurements;
  const std::int64_t measurement =
      static_cast<std::int64_t>(msg.previous_time_us) * 1000 - previous_rx_ns;
  if (!locked_) {
    if (have_candidate_ && magnitude(measurement - candidate_ns_) <= cfg_.outlier_ns) {
      locked_ = true;
      have_candidate_ = false;
      offset_ns_ = measurement;
      last_update_ns_ = local_rx_ns;
      consecutive_outliers_ = 0;
      ++counters_.accepted;
      return TimeSyncVerdict::kLocked;
    }
    have_candidate_ = true;
    candidate_ns_ = measurement;
    return TimeSyncVerdict::kCandidate;
  }
  const std::int64_t residual = measurement - offset_ns_;
  if (magnitude(residual) <= cfg_.outlier_ns) {
    offset_ns_ +=
        static_cast<std::int64_t>(std::llround(cfg_.gain * static_cast<double>(residual)));
    last_update_ns_ = local_rx_ns;
    consecutive_outliers_ = 0;
    ++counters_.accepted;
    return TimeSyncVerdict::kAccepted;
  }
  ++counters_.outliers;
  ++consecutive_outliers_;
  if (consecutive_outliers_ >= cfg_.reset_after_outliers) {
    locked_ = false;
    have_candidate_ = true;
    candidate_ns_ = measurement;
    consecutive_outliers_ = 0;
    ++counters_.relocks;
    return TimeSyncVerdict::kUnlocked;
  }
  return TimeSyncVerdict::kOutlier;
}

bool TimeSyncFollower::synchronized(std::int64_t local_now_ns) const {
  return locked_ && local_now_ns - last_update_ns_ <= cfg_.holdover_ns;
}

}  // namespace auv::proto
