#include "auv/vehicle/allocation.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace auv::vehicle {
namespace {

constexpr double kUnitTolerance = 1e-6;
/// Smallest eigenvalue of B W^-1 B^T, relative to the largest, accepted as full rank.
constexpr double kRankTolerance = 1e-9;

AllocMatrix build_matrix(const AllocationConfig& cfg) {
  AllocMatrix b(4, static_cast<Eigen::Index>(cfg.count));
  for (std::size_t i = 0; i < cfg.count; ++i) {
    const ThrusterSpec& t = cfg.thrusters[i];
    const auto col = static_cast<Eigen::Index>(i);
    b(0, col) = t.direction[0];
    b(1, col) = t.direction[1];
    b(2, col) = t.direction[2];
    b(3, col) = t.x_m * t.direction[1] - t.y_m * t.direction[0];
  }
  return b;
}

ThrustVec max_thrusts(const AllocationConfig& cfg) {
  ThrustVec m(static_cast<Eigen::Index>(cfg.count));
  for (std::size_t i = 0; i < cfg.count; ++i) {
    m(static_cast<Eigen::Index>(i)) = cfg.thrusters[i].max_thrust_n;
  }
  return m;
}

/// B W^-1 B^T with W^-1 = diag(max_i).
control::Mat4 weighted_gram(const AllocMatrix& b, const ThrustVec& max_n) {
  return b * max_n.asDiagonal() * b.transpose();
}

/// |B(a, i)| at or below this is "thruster i does not act on axis a" (B's entries are direction
/// components and lever arms in m: exact zeros in a layout, rounding noise at most).
constexpr double kCouplingTolerance = 1e-9;

}  // namespace

AllocationError validate(const AllocationConfig& cfg) {
  if (cfg.count == 0 || cfg.count > kMaxThrusters) {
    return AllocationError::kBadCount;
  }
  for (std::size_t i = 0; i < cfg.count; ++i) {
    const ThrusterSpec& t = cfg.thrusters[i];
    const double norm =
        std::sqrt(t.direction[0] * t.direction[0] + t.direction[1] * t.direction[1] +
                  t.direction[2] * t.direction[2]);
    if (!std::isfinite(t.x_m) || !std::isfinite(t.y_m) || !std::isfinite(norm) ||
        std::abs(norm - 1.0) > kUnitTolerance || !std::isfinite(t.max_thrust_n) ||
        t.max_thrust_n <= 0.0) {
      return AllocationError::kBadThruster;
    }
  }
  const control::Mat4 gram = weighted_gram(build_matrix(cfg), max_thrusts(cfg));
  const Eigen::SelfAdjointEigenSolver<control::Mat4> eig(gram, Eigen::EigenvaluesOnly);
  const double max_ev = eig.eigenvalues().maxCoeff();
  const double min_ev = eig.eigenvalues().minCoeff();
  if (!(max_ev > 0.0) || min_ev < kRankTolerance * max_ev) {
    return AllocationError::kRankDeficient;
  }
  return AllocationError::kOk;
}

AllocationConfig cyclops_default_allocation(double max_thrust_n) {
  AllocationConfig cfg;
  cfg.count = 8;
  cfg.saturation = SaturationStrategy::kScale;
  const std::array<ThrusterSpec, kMaxThrusters> layout{{
      {0.0, -0.30, {0, 0, 1}, max_thrust_n},
      {0.0, 0.30, {0, 0, 1}, max_thrust_n},
      {-0.40, -0.30, {1, 0, 0}, max_thrust_n},
      {-0.40, 0.30, {1, 0, 0}, max_thrust_n},
      {0.53, -0.20, {0, 1, 0}, max_thrust_n},
      {0.53, 0.20, {0, 1, 0}, max_thrust_n},
      {-0.53, -0.20, {0, 1, 0}, max_thrust_n},
      {-0.53, 0.20, {0, 1, 0}, max_thrust_n},
  }};
  cfg.thrusters = layout;
  return cfg;
}

ThrustAllocator::ThrustAllocator(const AllocationConfig& cfg)
    : cfg_(cfg), b_(build_matrix(cfg)), max_n_(max_thrusts(cfg)) {
  const control::Mat4 gram = weighted_gram(b_, max_n_);
  const Eigen::LDLT<control::Mat4> ldlt(gram);
  const control::Mat4 gram_inv = ldlt.solve(control::Mat4::Identity());
  p_ = max_n_.asDiagonal() * b_.transpose() * gram_inv;
  // Axis groups: union of the axes each thruster acts on, to a fixed point (4 axes: at most 3
  // merges), then numbered by their lowest axis.
  std::array<std::uint8_t, 4> root{0, 1, 2, 3};
  const auto find = [&root](std::uint8_t a) {
    while (root[a] != a) {
      a = root[a];
    }
    return a;
  };
  for (Eigen::Index i = 0; i < b_.cols(); ++i) {
    int first = -1;
    for (std::uint8_t a = 0; a < 4; ++a) {
      if (std::abs(b_(a, i)) <= kCouplingTolerance) {
        continue;
      }
      if (first < 0) {
        first = a;
        continue;
      }
      const std::uint8_t ra = find(a);
      const std::uint8_t rf = find(static_cast<std::uint8_t>(first));
      root[std::max(ra, rf)] = std::min(ra, rf);
    }
  }
  std::array<std::uint8_t, 4> number{};
  number.fill(0xFF);
  group_count_ = 0;
  for (std::uint8_t a = 0; a < 4; ++a) {
    const std::uint8_t r = find(a);
    if (number[r] == 0xFF) {
      number[r] = static_cast<std::uint8_t>(group_count_++);
    }
    axis_group_[a] = number[r];
  }
  for (Eigen::Index i = 0; i < b_.cols(); ++i) {
    std::uint8_t g = 0;
    for (std::uint8_t a = 0; a < 4; ++a) {
      if (std::abs(b_(a, i)) > kCouplingTolerance) {
        g = axis_group_[a];
        break;
      }
    }
    thruster_group_[static_cast<std::size_t>(i)] = g;
  }
}

void ThrustAllocator::desaturate(AllocationResult& out) const {
  const auto n = static_cast<Eigen::Index>(cfg_.count);
  if (cfg_.saturation == SaturationStrategy::kScale) {
    double scale = 1.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double mag = std::abs(out.thrust_n(i));
      if (mag > max_n_(i)) {
        scale = std::min(scale, max_n_(i) / mag);
      }
    }
    out.thrust_n *= scale;
    out.scale = scale;
  } else if (cfg_.saturation == SaturationStrategy::kGroupScale) {
    std::array<double, 4> group_scale{1.0, 1.0, 1.0, 1.0};
    for (Eigen::Index i = 0; i < n; ++i) {
      const double mag = std::abs(out.thrust_n(i));
      double& s = group_scale[thruster_group_[static_cast<std::size_t>(i)]];
      if (mag > max_n_(i)) {
        s = std::min(s, max_n_(i) / mag);
      }
    }
    for (Eigen::Index i = 0; i < n; ++i) {
      out.thrust_n(i) *= group_scale[thruster_group_[static_cast<std::size_t>(i)]];
    }
    out.scale = *std::min_element(group_scale.begin(), group_scale.end());
  } else {
    for (Eigen::Index i = 0; i < n; ++i) {
      out.thrust_n(i) = std::clamp(out.thrust_n(i), -max_n_(i), max_n_(i));
    }
  }
}

AllocationResult ThrustAllocator::allocate(const control::Vec4& force) const {
  AllocationResult out;
  const auto n = static_cast<Eigen::Index>(cfg_.count);
  out.thrust_n.setZero(n);
  if (!force.allFinite()) {
    out.valid = false;
    return out;
  }
  out.thrust_n.noalias() = p_ * force;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (std::abs(out.thrust_n(i)) > max_n_(i)) {
      out.saturated_mask = static_cast<std::uint8_t>(out.saturated_mask | (1U << i));
    }
  }
  if (out.saturated_mask != 0) {
    desaturate(out);
  }
  out.achieved.noalias() = b_ * out.thrust_n;
  return out;
}

}  // namespace auv::vehicle
