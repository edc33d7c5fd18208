// libFuzzer harness: the firmware's receive path fed the way an attacker on the bus would feed it
// (docs/protocol.md, "Threat model and limits"; docs/testing.md, "Fuzzing"). Every frame it builds
// passes the link check (a valid CRC and the next rolling counter of its ID) so the input reaches
// the time rules, the sensor front-end, the filter and the command logic; Syncs carry arbitrary
// times (and, in the authenticated configuration, their valid SyncAuth). After every step it
// asserts:
//   1. no thrust unless armed by a completed handshake: the loop is armed only after a challenge
//      it sent (CommandReply outcome challenge) was followed by a confirm carrying that nonce
//      (plain mode) or any confirm (authenticated: the MAC is the firmware's to check), with no
//      new time base in between; disarmed or in failsafe-zero, every setpoint is zero;
//   2. zero thrust on an unhealthy estimate: a step whose sensors are not healthy, or whose
//      estimate is not finite, never takes the controller's force (only the failsafe's
//      hold-depth or zero);
//   3. a finite, symmetric, positive semi-definite covariance whenever the filter reports one;
//   4. no step over 1 ms: each poll + step is timed in the thread's CPU time (a loaded machine's
//      preemption does not count) and counted over 1 ms (reported at exit, with the longest);
//      the harness aborts only above kAbortStepNs, far above the budget even under ASan, so an
//      unbounded loop is a finding and a slow machine is not.
//
// Input format: byte 0 picks the configuration (configs()), then operations (opcode byte mod
// kOpCount, operands little-endian; reads past the end are 0), at most kMaxStepsPerInput steps.
// Seeds: tests/fuzz/make_seeds.py.
#include <Eigen/Cholesky>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <new>
#include <string>
#include <variant>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/authority.hpp"
#include "auv/protocol/codec.hpp"
#include "fuzz_common.hpp"

namespace {

namespace fw = auv::firmware;
namespace hal = auv::hal;
namespace proto = auv::proto;
namespace auth = auv::proto::auth;
using auv::fuzz::Reader;

/// Steps per input at most: armed tracking takes 4 (kOpTrack 2), leaving 3 for an attack, and an
/// execution stays near 200 us under ASan (>= 1e6 of them in CI).
constexpr std::uint32_t kMaxStepsPerInput = 7;
constexpr std::int64_t kAbortStepNs = 200'000'000;  // 200 ms of CPU: a hang, not ASan
constexpr std::int64_t kBudgetStepNs = 1'000'000;

std::uint64_t g_steps = 0;
std::uint64_t g_steps_over_budget = 0;
std::int64_t g_step_max_ns = 0;

void report() {
  std::fprintf(stderr, "fuzz_rx_invariants: %llu steps, %llu over 1 ms CPU, longest %.3f ms\n",
               static_cast<unsigned long long>(g_steps),
               static_cast<unsigned long long>(g_steps_over_budget),
               static_cast<double>(g_step_max_ns) * 1e-6);
}

std::int64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

auth::Key key() {
  return *auth::parse_key_hex("00112233445566778899aabbccddeeff");
}

struct Setup {
  fw::FirmwareConfig cfg;
  bool keyed = false;
};

/// 0 the shipped config (navigation filter), 1 the same with the failsafe at zero thrust,
/// 2 the hold estimator with every sensor required, 3 the shipped config in authenticated mode.
/// Every one with a fixed nonce seed, so an input replays exactly.
const std::array<Setup, 4>& configs() {
  static const std::array<Setup, 4> all = [] {
    fw::FirmwareConfig shipped;
    std::string err;
    if (!fw::load_config(AUV_FW_DEFAULT_CONFIG, shipped, err)) {
      std::fprintf(stderr, "fuzz_rx_invariants: %s\n", err.c_str());
      std::abort();
    }
    shipped.authority.nonce_seed = 0x5eed;
    // A one-period fusion horizon (the shipped "auto" is 400 ms): the filter is trusted after a
    // few steps instead of nine, so an input reaches armed tracking within kMaxStepsPerInput.
    shipped.sensors.nav.fusion_delay_ms = shipped.loop.period_ms;
    fw::FirmwareConfig zero = shipped;
    zero.failsafe.action = fw::FailsafeAction::kZeroThrust;
    fw::FirmwareConfig hold = shipped;
    hold.sensors.velocity_policy = fw::VelocityPolicy::kHold;
    hold.sensors.required.fill(true);
    fw::FirmwareConfig keyed = shipped;
    keyed.authority.authenticated = true;
    keyed.authority.key = key();
    std::atexit(report);
    return std::array<Setup, 4>{Setup{shipped, false}, Setup{zero, false}, Setup{hold, false},
                                Setup{keyed, true}};
  }();
  return all;
}

enum Op : std::uint8_t {
  kOpHealthy = 0,    ///< consistent samples of every sensor at now + simulator/topside heartbeats
  kOpStep = 1,       ///< Sync one period later, poll, step
  kOpSyncDelta = 2,  ///< i16 ms: Sync that many ms from the previous one (any sign), step
  kOpSyncAbs = 3,    ///< u32 ms: Sync at that absolute time, step
  kOpTyped = 4,      ///< u8 message, u8 flags, u32 per signal: an in-range message, valid CRC
  kOpPayload = 5,    ///< u8 message, 7 payload bytes: valid CRC and counter, any payload
  kOpCommand = 6,    ///< u8 code, u8 controller, u8 trajectory, u32 auth, u16 freshness
  kOpHandshake = 7,  ///< the topside's arm: request, step, confirm with the challenge's nonce
  kOpTrack = 8,      ///< u8 n: n % 4 periods of healthy + step, then armed tracking in two steps
  kOpSensor = 9,     ///< u8 sensor, i16 dt ms, i32 value: one sample off the consistent path
  kOpFlood = 10,     ///< u8 n, u8 message: n CRC-valid random frames of that message (n <= 64)
  kOpCount = 11,
};

/// The bus, built once (its queues are most of a session's set-up cost) and emptied before each
/// input, so every input still starts from the same state.
struct Bus {
  hal::VirtualBus bus{hal::VirtualBusConfig{2, 1024, 1024, true}};
  hal::VirtualBusNode* vehicle = bus.attach();
  hal::VirtualBusNode* fw_port = bus.attach();
  void clear() {
    hal::RxFrame rx;
    while (vehicle->receive(rx)) {
    }
    while (fw_port->receive(rx)) {
    }
    bus.set_time_ns(0);
  }
};

class Session {
 public:
  Session(const Setup& s, Bus& b)
      : bus_(b.bus),
        vehicle_(b.vehicle),
        fw_port_(b.fw_port),
        loop_(s.cfg, *fw_port_),
        keyed_(s.keyed),
        zero_failsafe_(s.cfg.failsafe.action == fw::FailsafeAction::kZeroThrust),
        period_ms_(static_cast<std::int64_t>(s.cfg.loop.period_ms)) {
    loop_.announce();
    drain();
  }

  void run(Reader& in) {
    while (!in.empty() && steps_ < kMaxStepsPerInput) {
      switch (static_cast<Op>(in.u8() % kOpCount)) {
        case kOpHealthy:
          healthy();
          break;
        case kOpStep:
          step(now_ms_ + period_ms_);
          break;
        case kOpSyncDelta:
          step(now_ms_ + static_cast<std::int16_t>(in.u16()));
          break;
        case kOpSyncAbs:
          step(in.u32());
          break;
        case kOpTyped:
          typed(in);
          break;
        case kOpPayload:
          payload(in.u8(), in);
          break;
        case kOpCommand:
          command(in);
          break;
        case kOpHandshake:
          handshake();
          break;
        case kOpTrack:
          track(in.u8() % 4U);
          break;
        case kOpSensor:
          sensor(in);
          break;
        case kOpFlood: {
          const unsigned n = in.u8() % 65U;
          const std::uint8_t m = in.u8();
          for (unsigned i = 0; i < n; ++i) {
            payload(m, in);
          }
          break;
        }
        case kOpCount:
          break;
      }
    }
    loop_.shutdown(fw::StopReason::kSignal);
    AUV_FUZZ_CHECK(loop_.modes().mode() == fw::Mode::kDisarmed);
    drain();
  }

 private:
  void send_frame(const proto::CanFrame& f) { (void)vehicle_->send(f); }

  void send_values(const proto::MessageSpec& spec, const proto::SignalValues& v) {
    std::uint8_t& next = counters_[spec.id];
    const proto::Encoded e = proto::encode_values(spec, v, next);
    if (e.frame.len != 0) {
      next = static_cast<std::uint8_t>((next + 1U) % proto::kCounterModulo);
      send_frame(e.frame);
    }
  }

  template <typename M>
  void send(const M& msg) {
    auv::fuzz::send_message(msg, [this](const proto::MessageSpec& spec,
                                        const proto::SignalValues& v) { send_values(spec, v); });
  }

  std::uint16_t sample_time(std::int64_t t_ms) const {
    const std::int64_t m = static_cast<std::int64_t>(proto::kSampleTimeModulo_ms);
    return static_cast<std::uint16_t>(((t_ms % m) + m) % m);
  }

  void healthy() { healthy(now_ms_); }
  void healthy(std::int64_t t_ms) {
    auv::fuzz::send_healthy([this](const auto& msg) { send(msg); }, sample_time(t_ms));
  }

  void typed(Reader& in) {
    const proto::MessageSpec& spec = proto::kMessages[in.u8() % proto::kMessages.size()];
    const std::uint8_t flags = in.u8();
    proto::SignalValues v = auv::fuzz::in_range_values(spec, in);
    if ((flags & 1U) != 0) {  // near now: reaches the admission rules
      auv::fuzz::set_signal(spec, v, "sample_time", sample_time(now_ms_ - (flags >> 1U)));
    }
    if (spec.kind == proto::MessageKind::kCommand) {
      note_command(v);
    }
    send_values(spec, v);
  }

  /// A frame of message index `m` with a valid CRC and the next counter, payload from the input.
  void payload(std::uint8_t m, Reader& in) {
    const proto::MessageSpec& spec = proto::kMessages[m % proto::kMessages.size()];
    std::uint8_t& next = counters_[spec.id];
    const proto::CanFrame f = auv::fuzz::crc_valid_frame(spec, in, next);
    next = static_cast<std::uint8_t>((next + 1U) % proto::kCounterModulo);
    if (spec.kind == proto::MessageKind::kCommand) {
      const proto::ValuesDecoded d = proto::decode_values(f);
      if (d.reason == proto::RejectReason::kNone) {
        note_command(d.values);
      }
    }
    send_frame(f);
  }

  /// Shadow of the handshake: a confirm sent after the firmware's challenge.
  void note_command(const proto::SignalValues& v) {
    const auto* spec = proto::find_spec(proto::MessageKind::kCommand, 0);
    std::size_t code_i = 0;
    std::size_t auth_i = 0;
    for (std::size_t i = 0; i < spec->signals.size(); ++i) {
      code_i = spec->signals[i].name == "command" ? i : code_i;
      auth_i = spec->signals[i].name == "auth" ? i : auth_i;
    }
    if (static_cast<int>(v[code_i]) != static_cast<int>(proto::CommandCode::kArmConfirm) ||
        !challenge_seen_) {
      return;
    }
    const auto a = static_cast<std::uint32_t>(v[auth_i]);
    if (keyed_ || (a & auth::kNonceMask) == challenge_nonce_) {
      confirm_sent_ = true;
    }
  }

  void command(Reader& in) {
    proto::Command c;
    c.command = static_cast<proto::CommandCode>(1U + in.u8() % proto::kCommandCodeCount);
    c.controller = static_cast<std::uint8_t>(in.u8() % 6U);
    c.trajectory_id = in.u8();
    c.auth = in.u32() & auth::kMacMask;
    c.freshness = static_cast<std::uint16_t>(in.u16() % auth::kFreshnessModulo);
    send_command(c);
  }

  void send_command(const proto::Command& c) {
    proto::SignalValues v{};
    proto::MessageTraits<proto::Command>::to_values(c, v);
    note_command(v);
    send(c);
  }

  /// A Command as the topside sends it (sealed with the firmware's time when keyed).
  proto::Command topside(proto::CommandCode code, std::uint32_t nonce = 0) {
    proto::Command c{code, 0, 0, keyed_ ? 0U : nonce, 0};
    if (keyed_) {
      const std::uint32_t fv = static_cast<std::uint32_t>(now_ms_) + (++freshness_bump_);
      c.freshness = static_cast<std::uint16_t>(fv % auth::kFreshnessModulo);
      const std::uint16_t id = proto::data_id(*proto::find_spec(proto::MessageKind::kCommand, 0));
      c.auth = auth::command_mac(key(), id, static_cast<std::uint8_t>(code), 0, 0, fv, nonce);
    }
    return c;
  }

  void handshake() {
    send_command(topside(proto::CommandCode::kArm));
    step(now_ms_ + period_ms_);
    if (challenge_seen_) {
      send_command(topside(proto::CommandCode::kArmConfirm, challenge_nonce_));
    }
  }

  /// Armed tracking in two steps: two consistent samples of every sensor (the trust rule's
  /// confirm_samples) and the arm request, a step (the challenge), the confirm and the start,
  /// a step. `n` healthy steps before.
  void track(unsigned n) {
    for (unsigned i = 0; i < n && steps_ < kMaxStepsPerInput; ++i) {
      healthy();
      step(now_ms_ + period_ms_);
    }
    healthy(now_ms_ + period_ms_ - 20);
    now_ms_ += period_ms_;
    healthy();
    now_ms_ -= period_ms_;
    handshake();
    send_command(topside(proto::CommandCode::kStartTrajectory));
    healthy();
    step(now_ms_ + period_ms_);
  }

  void sensor(Reader& in) {
    const std::uint8_t which = in.u8() % 5U;
    const std::uint16_t st = sample_time(now_ms_ + static_cast<std::int16_t>(in.u16()));
    const double x = static_cast<double>(static_cast<std::int32_t>(in.u32())) * 1e-4;
    switch (which) {
      case 0:
        send(proto::Ahrs{true, st, std::fmod(std::abs(x), 6.28), std::fmod(x, 16.0)});
        break;
      case 1:
        send(proto::AhrsMotion{true, st, {std::fmod(x, 20.0), 0.0, std::fmod(-x, 20.0)}});
        break;
      case 2:
        send(proto::PressureDepth{true, st, std::fmod(std::abs(x), 6000.0)});
        break;
      case 3:
        send(proto::DvlVelocity{true, st, std::fmod(x, 4.0), 0.0, std::fmod(-x, 4.0)});
        break;
      default:
        send(proto::PositionFix{true, st, std::fmod(x, 1300.0), std::fmod(-x, 1300.0)});
        break;
    }
  }

  void step(std::int64_t t_ms) {
    ++steps_;
    t_ms = t_ms < 0 ? 0 : (t_ms > 0xFFFFFFFFLL ? 0xFFFFFFFFLL : t_ms);
    now_ms_ = t_ms;
    bus_.set_time_ns(t_ms * 1'000'000);
    const proto::Sync sync{sync_index_++ % (1U << 20U), static_cast<std::uint32_t>(t_ms)};
    send(sync);
    if (keyed_) {
      const std::uint16_t id = proto::data_id(*proto::find_spec(proto::MessageKind::kSync, 0));
      send(proto::SyncAuth{auth::sync_mac(key(), id, sync.step_index, sync.sim_time_ms),
                           static_cast<std::uint16_t>(sync.sim_time_ms & 0xFFFFU)});
    }
    const std::int64_t t0 = thread_cpu_ns();
    fw::PollResult r = loop_.poll(true);
    for (int i = 0; i < 16 && !r.sync && r.frames > 0; ++i) {
      r = loop_.poll(true);
    }
    const fw::Mode before = loop_.modes().mode();
    if (r.sync) {
      loop_.step(r.sync_time_ns, r.sync_step_index);
    }
    const std::int64_t dt = thread_cpu_ns() - t0;
    ++g_steps;
    g_steps_over_budget += dt > kBudgetStepNs ? 1U : 0U;
    g_step_max_ns = dt > g_step_max_ns ? dt : g_step_max_ns;
    AUV_FUZZ_CHECK(dt < kAbortStepNs);
    if (r.sync) {
      check(before);
    }
    if (trace()) {  // AUV_FUZZ_TRACE=1: one line per step (reading a reproducer)
      std::fprintf(stderr, "step t=%lld ms sync=%d mode=%d tracking=%d healthy=%d force=%d\n",
                   static_cast<long long>(t_ms), r.sync ? 1 : 0,
                   static_cast<int>(loop_.modes().mode()), loop_.last().tracking ? 1 : 0,
                   loop_.last().health.healthy() ? 1 : 0, static_cast<int>(loop_.last().force));
    }
    drain();
  }

  static bool trace() {
    static const bool on = std::getenv("AUV_FUZZ_TRACE") != nullptr;
    return on;
  }

  void check(fw::Mode before) {
    const fw::StepReport& last = loop_.last();
    const fw::Mode mode = loop_.modes().mode();
    const std::uint64_t reanchors = loop_.counters().sync_reanchors;
    // 1. Armed only through a completed handshake on this time base.
    if (mode == fw::Mode::kArmed && before != fw::Mode::kArmed) {
      AUV_FUZZ_CHECK(challenge_seen_ && confirm_sent_);
      AUV_FUZZ_CHECK(reanchors == challenge_reanchors_);
    }
    if (mode != fw::Mode::kArmed) {
      confirm_sent_ = false;  // the next arming needs its own handshake
    }
    AUV_FUZZ_CHECK(last.allocation.thrust_n.allFinite());
    const bool no_thrust =
        mode == fw::Mode::kDisarmed || (mode == fw::Mode::kFailsafe && zero_failsafe_);
    if (no_thrust) {
      AUV_FUZZ_CHECK(!last.setpoints_armed || mode == fw::Mode::kFailsafe);
      AUV_FUZZ_CHECK(last.allocation.thrust_n.isZero(0.0));
    }
    // 2. The controller's force only on a healthy, finite estimate.
    const bool finite = last.estimate.pose.allFinite() && last.estimate.body_vel.allFinite();
    if (!last.health.healthy() || !finite) {
      AUV_FUZZ_CHECK(last.force != fw::ForceSource::kTrack &&
                     last.force != fw::ForceSource::kHoldPose);
    }
    // 3. The covariance the filter reports: finite, symmetric, positive semi-definite.
    if (last.estimate_has_covariance) {
      const fw::NavCovariance& p = last.estimate_covariance;
      AUV_FUZZ_CHECK(p.allFinite());
      const double scale = std::max(1.0, p.cwiseAbs().maxCoeff());
      AUV_FUZZ_CHECK((p - p.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale);
      // PSD within a tolerance: P + tol I has a Cholesky factor (cheaper than eigenvalues).
      const fw::NavCovariance shifted = p + 1e-9 * scale * fw::NavCovariance::Identity();
      AUV_FUZZ_CHECK(shifted.llt().info() == Eigen::Success);
    }
  }

  /// The firmware's frames: every setpoint decodes and is finite (zero unless armed); challenges
  /// are noted for the handshake shadow.
  void drain() {
    hal::RxFrame rx;
    while (vehicle_->receive(rx)) {
      const proto::AnyDecoded d = proto::decode_any(rx.frame);
      if (const auto* sp = std::get_if<proto::ThrusterSetpoints>(&d.msg)) {
        for (const double t : sp->thrust_n) {
          AUV_FUZZ_CHECK(std::isfinite(t));
          AUV_FUZZ_CHECK(sp->armed || t == 0.0);
        }
      } else if (const auto* cr = std::get_if<proto::CommandReply>(&d.msg)) {
        if (cr->outcome == proto::CommandOutcome::kChallenge) {
          challenge_seen_ = true;
          challenge_nonce_ = cr->nonce;
          confirm_sent_ = false;
          challenge_reanchors_ = loop_.counters().sync_reanchors;
        }
      }
    }
  }

  hal::VirtualBus& bus_;
  hal::VirtualBusNode* vehicle_;
  hal::VirtualBusNode* fw_port_;
  fw::CanAdapter loop_;
  bool keyed_;
  bool zero_failsafe_;
  std::int64_t period_ms_;
  std::int64_t now_ms_ = 0;
  std::uint32_t sync_index_ = 0;
  std::uint32_t steps_ = 0;
  std::uint32_t freshness_bump_ = 0;
  bool challenge_seen_ = false;
  std::uint32_t challenge_nonce_ = 0;
  bool confirm_sent_ = false;
  std::uint64_t challenge_reanchors_ = 0;
  std::array<std::uint8_t, proto::kMaxStandardId + 1> counters_{};
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  const auto& all = configs();
  // The session (the loop is about 110 KiB) lives in static storage, built afresh for every
  // input (on the stack, ASan's handling of so large a frame is slow).
  static Bus bus;
  bus.clear();
  alignas(Session) static unsigned char storage[sizeof(Session)];
  Session* session = new (storage) Session(all[in.u8() % all.size()], bus);
  session->run(in);
  session->~Session();
  return 0;
}
