#include "auv/control/tracking_controller.hpp"

#include <type_traits>

#include "auv/control/model.hpp"

namespace auv::control {

TrackingController::TrackingController(const ControllerConfig& cfg)
    : config_(cfg), config_error_(validate(cfg)) {
  if (config_error_ != ConfigError::kOk) {
    return;
  }
  switch (cfg.kind) {
    case ControllerKind::kFullModelGsta:
      law_.emplace<FullModelGstaController>(cfg);
      break;
    case ControllerKind::kNominalGsta:
      law_.emplace<NominalGstaController>(cfg);
      break;
    case ControllerKind::kGstaTde:
      law_.emplace<GstaTdeController>(cfg);
      break;
    case ControllerKind::kPid:
      law_.emplace<PidController>(cfg);
      break;
    case ControllerKind::kGstaKnownInertia:
      law_.emplace<NominalGstaController>(cfg, mass_diagonal(cfg.model));
      break;
    case ControllerKind::kTdc:
      law_.emplace<TdcController>(cfg);
      break;
  }
}

ControlOutput TrackingController::update(const ReferenceSample& ref, const StateEstimate& x) {
  return std::visit(
      [&](auto& law) -> ControlOutput {
        if constexpr (std::is_same_v<std::decay_t<decltype(law)>, std::monostate>) {
          ++invalid_config_steps_;
          ControlOutput out;
          out.valid = false;
          return out;
        } else {
          return law.update(ref, x);
        }
      },
      law_);
}

void TrackingController::report_delivered(const Vec4& delivered_force) {
  if (auto* tde = std::get_if<GstaTdeController>(&law_)) {
    tde->report_delivered(delivered_force);
  } else if (auto* tdc = std::get_if<TdcController>(&law_)) {
    tdc->report_delivered(delivered_force);
  }
}

void TrackingController::report_applied(const Vec4& applied_force) {
  std::visit(
      [&](auto& law) {
        if constexpr (!std::is_same_v<std::decay_t<decltype(law)>, std::monostate>) {
          law.report_applied(applied_force);
        }
      },
      law_);
}

void TrackingController::reset() {
  std::visit(
      [](auto& law) {
        if constexpr (!std::is_same_v<std::decay_t<decltype(law)>, std::monostate>) {
          law.reset();
        }
      },
      law_);
}

ControllerKind TrackingController::kind() const {
  return config_.kind;
}

const ControllerConfig& TrackingController::config() const {
  return config_;
}

ControllerStats TrackingController::stats() const {
  ControllerStats s = std::visit(
      [](const auto& law) -> ControllerStats {
        using T = std::decay_t<decltype(law)>;
        if constexpr (std::is_same_v<T, std::monostate>) {
          return ControllerStats{};
        } else if constexpr (std::is_same_v<T, PidController> || std::is_same_v<T, TdcController>) {
          return law.stats();
        } else {
          return law.core().stats();
        }
      },
      law_);
  s.invalid_config_steps = invalid_config_steps_;
  return s;
}

Vec4 TrackingController::gsta_lambda() const {
  return std::visit(
      [](const auto& law) -> Vec4 {
        using T = std::decay_t<decltype(law)>;
        if constexpr (std::is_same_v<T, std::monostate> || std::is_same_v<T, PidController> ||
                      std::is_same_v<T, TdcController>) {
          return Vec4::Zero();
        } else {
          return law.core().gsta().lambda();
        }
      },
      law_);
}

Vec4 TrackingController::pid_integral() const {
  if (const auto* pid = std::get_if<PidController>(&law_)) {
    return pid->integral();
  }
  return Vec4::Zero();
}

}  // namespace auv::control
