// Running CanAdapter in real time (run_realtime) on a host without CAN: a two-node in-process
// link made of two hal::SpscRing (one per direction), and a sensor feeder thread on the other
// node that sends, once per period and on the real clock, the frames LoopBench sends in
// lock-step (AHRS, AHRS motion, depth, DVL, position fix, simulator heartbeat; a vehicle at rest
// at 1 m depth), stamped with the firmware's clock (CLOCK_MONOTONIC ms, as a node following
// auv-fw's TimeSync would), then arms and starts the trajectory. Used by the allocation test of
// run_realtime and by bench_realtime (tests/bench/firmware). Neither side allocates after
// start-up: the link is two fixed rings, the feeder encodes into stack frames.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>
#include <variant>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/hal/can_bus.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/spsc_ring.hpp"
#include "auv/protocol/codec.hpp"
#include "frame_encoder.hpp"

namespace auv::firmware::test {

namespace proto = auv::proto;

/// One direction of the link: 1024 frames (about 20 periods of the feeder's traffic).
using FrameRing = hal::SpscRing<hal::RxFrame, 1024>;

/// One end of the link; each end is used by exactly one thread. A sent frame is stamped with the
/// sender's CLOCK_MONOTONIC (RxFrame::timestamp_ns, as SocketCAN's receive time; no wall time).
class RingBusPort final : public hal::CanBus {
 public:
  RingBusPort(FrameRing& tx, FrameRing& rx) : tx_(tx), rx_(rx) {}
  hal::SendResult send(const proto::CanFrame& frame) override {
    hal::RxFrame r{};
    r.frame = frame;
    r.timestamp_ns = hal::monotonic_ns();
    if (!tx_.try_push(r)) {
      ++stats_.tx_no_space;
      return hal::SendResult::kNoSpace;
    }
    ++stats_.tx_frames;
    return hal::SendResult::kSent;
  }
  bool receive(hal::RxFrame& out) override {
    if (!rx_.try_pop(out)) {
      return false;
    }
    ++stats_.rx_frames;
    return true;
  }
  hal::BusStats stats() const override { return stats_; }

 private:
  FrameRing& tx_;
  FrameRing& rx_;
  hal::BusStats stats_{};
};

/// Both rings and both ends.
struct RingLink {
  FrameRing to_firmware;
  FrameRing to_vehicle;
  RingBusPort firmware{to_vehicle, to_firmware};
  RingBusPort vehicle{to_firmware, to_vehicle};
};

/// The vehicle side on its own thread: each period (the first `phase_ns` after start(); default
/// half a period, so frames arrive between the loop's deadlines) it reads what the firmware sent
/// (counting setpoint frames), then sends every sensor and the simulator heartbeat; after
/// `arm_after` periods an Arm command, one period later a StartTrajectory.
class SensorFeeder {
 public:
  SensorFeeder(hal::CanBus& port, TimeNs period_ns, int arm_after = 3, TimeNs phase_ns = -1)
      : port_(port),
        period_ns_(period_ns),
        phase_ns_(phase_ns >= 0 ? phase_ns : period_ns / 2),
        arm_after_(arm_after) {}
  ~SensorFeeder() { stop(); }
  SensorFeeder(const SensorFeeder&) = delete;
  SensorFeeder& operator=(const SensorFeeder&) = delete;

  void start() {
    stop_.store(false);
    thread_ = std::thread([this] { run(); });
  }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) {
      thread_.join();
    }
  }
  std::uint64_t periods() const { return periods_.load(); }
  std::uint64_t setpoint_frames() const { return setpoint_frames_.load(); }
  /// Setpoint frames received with the armed flag set.
  std::uint64_t armed_setpoint_frames() const { return armed_setpoint_frames_.load(); }
  std::uint64_t frames_received() const { return frames_received_.load(); }
  std::uint64_t send_failures() const { return send_failures_.load(); }

 private:
  template <typename M>
  void send(const M& msg) {
    if (encoder_.send(port_, msg) != hal::SendResult::kSent) {
      send_failures_.fetch_add(1);
    }
  }

  void run() {
    TimeNs next = hal::monotonic_ns() + phase_ns_;
    std::int64_t k = 0;
    while (!stop_.load(std::memory_order_relaxed)) {
      (void)hal::sleep_until_ns(next);
      hal::RxFrame rx{};
      while (port_.receive(rx)) {
        frames_received_.fetch_add(1, std::memory_order_relaxed);
        if (const proto::AnyDecoded r = proto::decode_any(rx.frame);
            std::holds_alternative<proto::CommandReply>(r.msg)) {
          // The arm handshake: answer a challenge with its nonce (docs/protocol.md).
          const auto& reply = std::get<proto::CommandReply>(r.msg);
          if (reply.outcome == proto::CommandOutcome::kChallenge) {
            send(proto::Command{proto::CommandCode::kArmConfirm, 0, 0, reply.nonce, 0});
          }
        }
        if (rx.frame.id >= 0x100U && rx.frame.id <= 0x102U) {
          setpoint_frames_.fetch_add(1, std::memory_order_relaxed);
          const proto::AnyDecoded d = proto::decode_any(rx.frame);
          if (const auto* sp = std::get_if<proto::ThrusterSetpoints>(&d.msg)) {
            armed_ = sp->armed;
            armed_setpoint_frames_.fetch_add(sp->armed ? 1U : 0U, std::memory_order_relaxed);
          }
        }
      }
      const TimeNs now = hal::monotonic_ns();
      const auto st = static_cast<std::uint16_t>((now / 1'000'000) % proto::kSampleTimeModulo_ms);
      send(proto::Ahrs{true, st, 0.1, 0.0});
      send(proto::AhrsMotion{true, st, {0.0, 0.0, 0.0}});
      send(proto::PressureDepth{true, st, 1.0});
      send(proto::DvlVelocity{true, st, 0.0, 0.0, 0.0});
      send(proto::PositionFix{true, st, 0.0, 0.0});
      proto::Heartbeat hb;
      hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kSimulator);
      hb.state = proto::NodeState::kOperational;
      send(hb);
      if (k >= arm_after_ && (k - arm_after_) % 10 == 0 && !armed_) {
        send(proto::Command{proto::CommandCode::kArm, 0, 0});
      } else if (k > arm_after_ && (k - arm_after_) % 10 == 1) {
        send(proto::Command{proto::CommandCode::kStartTrajectory, 0, 0});
      }
      ++k;
      periods_.fetch_add(1, std::memory_order_relaxed);
      next += period_ns_;
    }
  }

  hal::CanBus& port_;
  TimeNs period_ns_;
  TimeNs phase_ns_;
  int arm_after_;
  FrameEncoder encoder_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> periods_{0};
  std::atomic<std::uint64_t> setpoint_frames_{0};
  std::atomic<std::uint64_t> armed_setpoint_frames_{0};
  bool armed_ = false;  ///< the latest setpoint frame's flag (feeder thread only)
  std::atomic<std::uint64_t> frames_received_{0};
  std::atomic<std::uint64_t> send_failures_{0};
};

}  // namespace auv::firmware::test
