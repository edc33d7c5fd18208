// libFuzzer harness: frames through the firmware's receive path. A CanAdapter on a
// hal::VirtualBus node is fed a sequence of frames built from the input (typed in-range messages,
// frames with a valid CRC and arbitrary payload, raw frames) interleaved with lock-step steps
// (Sync, poll, step). After every step it checks the loop's invariants:
//   - no setpoint is non-finite (the allocation the loop computed and every frame it sent);
//   - disarmed means zero thrust and the armed flag clear on every setpoint frame;
//   - only Sync frames advance the step count: poll() reports no more Syncs than Sync-ID frames
//     were sent, and the loop's step counter equals the step() calls made.
//
// Input format (enum Op below; tests/fuzz/make_seeds.py writes seeds in it): byte 0 picks the
// configuration (configs()), then a list of operations, each an opcode byte (mod 8) followed by
// its operands (little-endian; reads past the end are 0), at most kMaxStepsPerInput steps. At
// the end the loop is shut down (the clean stop) and must be disarmed with zero setpoints.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <variant>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/codec.hpp"
#include "fuzz_common.hpp"

namespace {

namespace fw = auv::firmware;
namespace hal = auv::hal;
namespace proto = auv::proto;
using auv::fuzz::Reader;

/// The configurations byte 0 selects from: 0 the shipped config (navigation filter), 1 the hold
/// estimator with every sensor required, 2 the same with the failsafe at zero thrust, 3 the model
/// estimator (velocity_policy = "model", bounded propagation) with every sensor required.
const std::array<fw::FirmwareConfig, 4>& configs() {
  static const std::array<fw::FirmwareConfig, 4> all = [] {
    fw::FirmwareConfig shipped;
    std::string err;
    if (!fw::load_config(AUV_FW_DEFAULT_CONFIG, shipped, err)) {
      std::fprintf(stderr, "fuzz_firmware_rx: %s\n", err.c_str());
      std::abort();
    }
    fw::FirmwareConfig hold = shipped;
    hold.sensors.velocity_policy = fw::VelocityPolicy::kHold;
    hold.sensors.required.fill(true);
    fw::FirmwareConfig zero = hold;
    zero.failsafe.action = fw::FailsafeAction::kZeroThrust;
    fw::FirmwareConfig model = hold;
    model.sensors.velocity_policy = fw::VelocityPolicy::kModel;
    return std::array<fw::FirmwareConfig, 4>{shipped, hold, zero, model};
  }();
  return all;
}

enum Op : std::uint8_t {
  kOpHealthy = 0,    ///< fresh in-range samples of every sensor + simulator and topside heartbeats
  kOpTyped = 1,      ///< u8 message index, u8 flags, u32 per signal: an in-range typed message
  kOpRaw = 2,        ///< u16 id, u8 flags (len, extended, rtr, error), 8 data bytes
  kOpCrcValid = 3,   ///< u8 message index, u8 flags, 7 payload bytes; CRC made valid
  kOpStep = 4,       ///< Sync one period later, poll, step
  kOpStepDelta = 5,  ///< i16 ms: Sync that many ms from the previous one
  kOpStepAbs = 6,    ///< u32 ms: Sync at that absolute time
  kOpRepeat = 7,     ///< u8 n: n times (healthy + step)
  kOpCount = 8,
};

/// Steps per input at most (12.8 s of a 50 ms loop): keeps an execution in the milliseconds.
constexpr std::uint32_t kMaxStepsPerInput = 256;

class Session {
 public:
  explicit Session(const fw::FirmwareConfig& cfg)
      : bus_(hal::VirtualBusConfig{4, 512, 512, true}),
        vehicle_(bus_.attach()),
        fw_port_(bus_.attach()),
        loop_(cfg, *fw_port_),
        period_ms_(static_cast<std::int64_t>(cfg.loop.period_ms)) {
    loop_.announce();
    drain();
  }

  void run(Reader& in) {
    while (!in.empty() && steps_tried_ < kMaxStepsPerInput) {
      const auto op = static_cast<Op>(in.u8() % kOpCount);
      switch (op) {
        case kOpHealthy:
          healthy();
          break;
        case kOpTyped:
          typed(in);
          break;
        case kOpRaw:
          raw(in);
          break;
        case kOpCrcValid:
          crc_valid(in);
          break;
        case kOpStep:
          step(now_ms_ + period_ms_);
          break;
        case kOpStepDelta:
          step(now_ms_ + static_cast<std::int16_t>(in.u16()));
          break;
        case kOpStepAbs:
          step(in.u32());
          break;
        case kOpRepeat: {
          const unsigned n = in.u8() % 64U;
          for (unsigned i = 0; i < n; ++i) {
            healthy();
            step(now_ms_ + period_ms_);
          }
          break;
        }
        case kOpCount:
          break;
      }
    }
    // The clean stop: disarmed, zero-thrust setpoints whatever state the input left.
    loop_.shutdown(fw::StopReason::kSignal);
    AUV_FUZZ_CHECK(loop_.modes().mode() == fw::Mode::kDisarmed);
    drain();
    drain_events();
  }

 private:
  void send_frame(const proto::CanFrame& f) {
    if (!f.extended && f.id == 0x010U) {
      ++sync_frames_sent_;
    }
    vehicle_->send(f);
  }

  /// Encodes `values` as message `spec` with the next counter of its ID (or `counter` if >= 0).
  void send_values(const proto::MessageSpec& spec, const proto::SignalValues& values,
                   int counter = -1) {
    std::uint8_t& next = counters_[spec.id];
    const proto::Encoded e = proto::encode_values(
        spec, values, counter >= 0 ? static_cast<std::uint8_t>(counter) : next);
    next = static_cast<std::uint8_t>((next + 1U) % proto::kCounterModulo);
    if (e.frame.len != 0) {
      send_frame(e.frame);
    }
  }

  template <typename M>
  void send(const M& msg) {
    auv::fuzz::send_message(msg, [this](const proto::MessageSpec& spec,
                                        const proto::SignalValues& v) { send_values(spec, v); });
  }

  std::uint16_t sample_time() const {
    return static_cast<std::uint16_t>((now_ms_ < 0 ? 0 : now_ms_) %
                                      static_cast<std::int64_t>(proto::kSampleTimeModulo_ms));
  }

  void healthy() {
    auv::fuzz::send_healthy([this](const auto& msg) { send(msg); }, sample_time());
  }

  void typed(Reader& in) {
    const proto::MessageSpec& spec = proto::kMessages[in.u8() % proto::kMessages.size()];
    const std::uint8_t flags = in.u8();
    proto::SignalValues v = auv::fuzz::in_range_values(spec, in);
    if ((flags & 1U) != 0) {
      auv::fuzz::set_signal(spec, v, "sample_time", sample_time());
    }
    send_values(spec, v, (flags & 2U) != 0 ? (flags >> 4U) : -1);
  }

  void raw(Reader& in) {
    proto::CanFrame f{};
    f.id = in.u16() & proto::kMaxStandardId;
    const std::uint8_t flags = in.u8();
    f.len = static_cast<std::uint8_t>(flags % (proto::kMaxDataLength + 1U));
    f.extended = (flags & 0x10U) != 0;
    f.rtr = (flags & 0x20U) != 0;
    f.error = (flags & 0x40U) != 0;
    if (f.extended) {
      f.id |= static_cast<std::uint32_t>(in.u16()) << 11U;
    }
    for (auto& b : f.data) {
      b = in.u8();
    }
    send_frame(f);
  }

  void crc_valid(Reader& in) {
    const proto::MessageSpec& spec = proto::kMessages[in.u8() % proto::kMessages.size()];
    const std::uint8_t flags = in.u8();
    std::uint8_t& next = counters_[spec.id];
    // Keep the link's counter sequence (flag bit 0 clear) so the frame reaches the ranges.
    const bool in_sequence = (flags & 1U) == 0;
    const proto::CanFrame f = auv::fuzz::crc_valid_frame(spec, in, in_sequence ? next : -1);
    if (in_sequence) {
      next = static_cast<std::uint8_t>((next + 1U) % proto::kCounterModulo);
    }
    send_frame(f);
  }

  void step(std::int64_t t_ms) {
    ++steps_tried_;
    t_ms = t_ms < 0 ? 0 : (t_ms > 0xFFFFFFFFLL ? 0xFFFFFFFFLL : t_ms);
    now_ms_ = t_ms;
    bus_.set_time_ns(t_ms * 1'000'000);
    send(proto::Sync{sync_index_++ % (1U << 20U), static_cast<std::uint32_t>(t_ms)});
    fw::PollResult r = loop_.poll(true);
    count_sync(r);
    for (int i = 0; i < 64 && !r.sync && r.frames > 0; ++i) {
      r = loop_.poll(true);
      count_sync(r);
    }
    if (r.sync) {
      loop_.step(r.sync_time_ns, r.sync_step_index);
      ++steps_run_;
    }
    check();
  }

  void count_sync(const fw::PollResult& r) {
    if (r.sync) {
      ++syncs_reported_;
    }
    AUV_FUZZ_CHECK(syncs_reported_ <= sync_frames_sent_);
  }

  void check() {
    const fw::StepReport& last = loop_.last();
    AUV_FUZZ_CHECK(loop_.counters().steps == steps_run_);
    if (steps_run_ > 0) {
      AUV_FUZZ_CHECK(last.allocation.thrust_n.allFinite());
      if (loop_.modes().mode() == fw::Mode::kDisarmed) {
        AUV_FUZZ_CHECK(!last.setpoints_armed);
        AUV_FUZZ_CHECK(last.allocation.thrust_n.isZero(0.0));
      }
    }
    drain();
    drain_events();
  }

  /// The logger thread's side: every event the loop queued formats into a bounded line.
  void drain_events() {
    fw::LoopEvent e;
    std::array<char, 512> line{};
    while (loop_.events().try_pop(e)) {
      const std::size_t n = fw::format_event(e, line.data(), line.size());
      AUV_FUZZ_CHECK(n < line.size());
      AUV_FUZZ_CHECK(line[n] == '\0');
      std::array<char, 24> short_line{};  // truncation stays inside the buffer
      AUV_FUZZ_CHECK(fw::format_event(e, short_line.data(), short_line.size()) < short_line.size());
    }
  }

  /// Frames the firmware sent: every setpoint frame decodes, and one without the armed flag (or
  /// sent while disarmed) commands zero thrust.
  void drain() {
    hal::RxFrame rx;
    const bool disarmed = loop_.modes().mode() == fw::Mode::kDisarmed;
    while (vehicle_->receive(rx)) {
      if (rx.frame.id < 0x100U || rx.frame.id > 0x102U) {
        continue;
      }
      const auto d = proto::decode<proto::ThrusterSetpoints>(rx.frame);
      AUV_FUZZ_CHECK(d.ok());
      AUV_FUZZ_CHECK(!(disarmed && d.msg.armed));
      for (const double t : d.msg.thrust_n) {
        AUV_FUZZ_CHECK(std::isfinite(t));
        AUV_FUZZ_CHECK(d.msg.armed || t == 0.0);
      }
    }
  }

  hal::VirtualBus bus_;
  hal::VirtualBusNode* vehicle_;
  hal::VirtualBusNode* fw_port_;
  fw::CanAdapter loop_;
  std::int64_t period_ms_;
  std::int64_t now_ms_ = 0;
  std::uint32_t sync_index_ = 0;
  std::uint64_t sync_frames_sent_ = 0;
  std::uint64_t syncs_reported_ = 0;
  std::uint64_t steps_run_ = 0;
  std::uint32_t steps_tried_ = 0;
  std::array<std::uint8_t, proto::kMaxStandardId + 1> counters_{};
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  const auto& all = configs();
  Session session(all[in.u8() % all.size()]);
  session.run(in);
  return 0;
}
