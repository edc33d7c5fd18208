// Tracking-error statistics over one time window, shared by every metric the simulator reports:
// the direct loop's (runner.cpp compute_metrics) and the CAN runs' (can_run.cpp
// compute_run_metrics), so both mean the same thing by "position RMS" and "maximum error".
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "auv/control/types.hpp"

namespace auv::sim {

/// Accumulates the error e = reference - truth, [x y z yaw], of samples at t_s >= start_s. A
/// non-finite error marks the window non-finite: every statistic is then NaN, as it is for an
/// empty window (the maxima too).
struct ErrorWindow {
  double start_s = 0.0;
  std::size_t n = 0;
  control::Vec4 sum_sq = control::Vec4::Zero();
  control::Vec4 max_abs = control::Vec4::Zero();
  double pos_sum_sq = 0.0;  ///< sum of |e_xyz|^2
  double pos_max = 0.0;     ///< max of |e_xyz|
  bool nonfinite = false;

  void add(double t_s, const control::Vec4& e) {
    if (t_s < start_s) {
      return;
    }
    if (!e.allFinite()) {
      nonfinite = true;
      return;
    }
    ++n;
    sum_sq += e.cwiseAbs2();
    max_abs = max_abs.cwiseMax(e.cwiseAbs());
    const double p2 = e.head<3>().squaredNorm();
    pos_sum_sq += p2;
    pos_max = std::max(pos_max, std::sqrt(p2));
  }
  /// RMS of one axis (0..3), NaN when empty or non-finite.
  double axis_rms(Eigen::Index i) const { return nonfinite ? kNaN : rms(sum_sq[i], n); }
  double axis_max(Eigen::Index i) const { return nonfinite || n == 0 ? kNaN : max_abs[i]; }
  /// RMS of the 3-D position error.
  double pos_rms() const { return nonfinite ? kNaN : rms(pos_sum_sq, n); }
  double pos_maximum() const { return nonfinite || n == 0 ? kNaN : pos_max; }

  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  static double rms(double sum_squares, std::size_t count) {
    return count == 0 ? kNaN : std::sqrt(sum_squares / static_cast<double>(count));
  }
};

}  // namespace auv::sim
