// auv-can-traffic: generate a few seconds of plausible AUV protocol traffic (every message at its
// nominal rate, a vehicle on a slow spiral), for demos, logs and tests. Deterministic.
//
//   auv-can-traffic -o docs/logs/sample.log --duration-s 5 --inject-faults
//       writes a candump log (through the virtual bus and the candump writer); bus time advances
//       250 us per frame, as 8-byte frames take on a 500 kbit/s bus;
//   auv-can-traffic --live vcan0 --duration-s 3
//       sends the same traffic on a SocketCAN interface in real time (clock_nanosleep).
//
// --inject-faults adds one frame of each rejection reason (bad CRC, repeated and skipped counter,
// unknown ID, wrong length, out-of-range value) so a decoder can be seen flagging them.
#include <CLI/CLI.hpp>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include "auv/hal/candump_log.hpp"
#include "auv/hal/cli.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/socketcan_bus.hpp"
#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/codec.hpp"

namespace {
using namespace auv::hal;
using namespace auv::proto;

constexpr std::int64_t kTickNs = 10'000'000;  // 10 ms scheduler tick (AHRS rate)
constexpr std::int64_t kFrameNs = 250'000;    // one 8-byte frame at 500 kbit/s, rounded up

class Generator {
 public:
  Generator(CanBus& out, bool inject_faults) : out_(out), inject_(inject_faults) {}

  std::uint64_t sent() const { return sent_; }
  std::uint64_t not_sent() const { return not_sent_; }

  /// Emit everything due in tick k (t = k * 10 ms), in this order: the control period's frames,
  /// TimeSync, the operator's commands, the sensors, the thruster telemetry, the heartbeats and
  /// (--inject-faults) the faulty frames.
  void tick(std::int64_t k) {
    const double t = static_cast<double>(k) * 0.01;
    const auto t_ms = static_cast<std::uint32_t>(k * 10);
    const bool armed = t >= 0.5;
    if (k % 5 == 0) {
      control_period(k, t, t_ms, armed);
    }
    if (k % 50 == 0) {  // TimeSync at 2 Hz: the firmware's time of the previous one, in us
      send(TimeSync{k > 0, static_cast<std::uint8_t>((k / 50) % kTimeSyncSequenceModulo),
                    k > 0 ? static_cast<std::uint64_t>((k - 50) * 10'000) : std::uint64_t{0}});
    }
    operator_commands(k);
    sensors(k, t, static_cast<std::uint16_t>(t_ms % kSampleTimeModulo_ms));
    if (k % 10 == 0) {
      for (std::uint8_t i = 0; i < kThrusterCount; ++i) {
        const double thrust = armed ? 40.0 * std::sin(0.7 * t + i) : 0.0;
        send(ThrusterTelemetry{i, armed, thrust, 0.5 + std::fabs(thrust) * 0.02, 0});
      }
    }
    if (k % 100 == 0) {
      heartbeats(k, t, armed);
    }
    if (inject_) {
      inject(k);
    }
  }

 private:
  /// The 50 ms control period that starts at tick k (t s, t_ms ms): SYNC, then the firmware's
  /// answer (setpoints, status, sliding variable, error, faults); thrust only once `armed`.
  void control_period(std::int64_t k, double t, std::uint32_t t_ms, bool armed) {
    const auto step = static_cast<std::uint32_t>(k / 5);
    send(Sync{step, t_ms});
    std::array<double, 8> thrust{};
    for (std::size_t i = 0; i < thrust.size(); ++i) {
      thrust[i] = armed ? 40.0 * std::sin(0.7 * t + static_cast<double>(i)) : 0.0;
    }
    send(ThrusterSetpoints{0, armed, {thrust[0], thrust[1], thrust[2]}});
    send(ThrusterSetpoints{1, armed, {thrust[3], thrust[4], thrust[5]}});
    send(ThrusterSetpoints{2, armed, {thrust[6], thrust[7], 0.0}});
    const VehicleMode mode = !armed ? VehicleMode::kDisarmed
                                    : (t < 1.0 ? VehicleMode::kArmedHold : VehicleMode::kTracking);
    send(ControllerStatus{mode, 2, 1, step, static_cast<std::uint16_t>(180 + (step * 37) % 60)});
    const double e = 0.05 * std::exp(-t) + 0.002 * std::sin(3.0 * t);
    send(ControllerSigma{{e * 2.0, -e, 0.5 * e, 0.1 * e}});
    send(ControllerError{{e, -0.5 * e, 0.2 * e, 0.01 * std::sin(t)}});
    send(ControllerFaults{0, 0, static_cast<std::uint16_t>(inject_ && t > 1.0 ? 1 : 0), 0, 0, 0});
  }

  /// The operator's script: select controller 2 at tick 20, arm at 50, start trajectory 1 at 100.
  void operator_commands(std::int64_t k) {
    if (k == 20) {
      send(Command{CommandCode::kSelectController, 2, 0});
    }
    if (k == 50) {
      send(Command{CommandCode::kArm, 0, 0});
    }
    if (k == 100) {
      send(Command{CommandCode::kStartTrajectory, 0, 1});
    }
  }

  /// The sensors due at tick k (t s; sample_ms their sample time): the AHRS every tick (100 Hz),
  /// depth every 5th, DVL and position fix every 25th, of a vehicle on a slow spiral (radius 1 m,
  /// 0.5 rad/s, sinking 0.1 m/s, heading along the path).
  void sensors(std::int64_t k, double t, std::uint16_t sample_ms) {
    const double w = 0.5;
    const double psi = w * t;
    const double vx = w * std::cos(w * t);
    const double vy = -w * std::sin(w * t);
    const double u = std::cos(psi) * vx + std::sin(psi) * vy;
    const double v = -std::sin(psi) * vx + std::cos(psi) * vy;
    send(Ahrs{true, sample_ms, psi, w});
    if (k % 5 == 0) {
      send(PressureDepth{true, sample_ms, 2.0 + 0.1 * t});
    }
    if (k % 25 == 0) {
      send(DvlVelocity{true, sample_ms, u, v, 0.1});
      send(PositionFix{true, sample_ms, std::sin(w * t), std::cos(w * t) - 1.0});
    }
  }

  /// The 1 Hz frames at tick k (t s): the simulator's, the firmware's (booting until `armed`)
  /// and the topside's heartbeats and the firmware's loop timing.
  void heartbeats(std::int64_t k, double t, bool armed) {
    const auto up = static_cast<std::uint32_t>(t) + 120;
    send(Heartbeat{static_cast<std::uint8_t>(NodeId::kSimulator), NodeState::kOperational, up,
                   Health::kOk, 0, 0});
    send(Heartbeat{static_cast<std::uint8_t>(NodeId::kFirmware),
                   armed ? NodeState::kOperational : NodeState::kBooting,
                   static_cast<std::uint32_t>(t), Health::kOk, 0, 0});
    send(LoopTiming{42, 2, static_cast<std::uint16_t>(180 + k % 97), 240});
    send(Heartbeat{static_cast<std::uint8_t>(NodeId::kTopside), NodeState::kOperational, up + 3000,
                   Health::kOk, 0, 0});
  }

  template <typename M>
  void send(const M& msg) {
    const Encoded e = encode(msg, 0);
    const std::uint32_t id = e.frame.id;
    if (e.status != EncodeStatus::kOk && e.status != EncodeStatus::kClamped) {
      ++not_sent_;
      return;
    }
    const Encoded final_frame = encode(msg, counters_[id]);
    last_[id] = final_frame.frame;
    ++counters_[id];
    raw(final_frame.frame);
  }

  void raw(const CanFrame& f) {
    if (out_.send(f) == SendResult::kSent) {
      ++sent_;
    } else {
      ++not_sent_;
    }
  }

  void inject(std::int64_t k) {
    if (k == 100) {  // bad CRC: a DVL frame with one payload bit flipped
      CanFrame f = encode(DvlVelocity{true, 1000, 0.4, 0.0, 0.1}, counters_[0x220]).frame;
      f.data[4] ^= 0x10;
      raw(f);
    }
    if (k == 200) {  // repeated counter: the last AHRS frame again
      raw(last_[0x200]);
    }
    if (k == 250) {  // skipped counter: two pressure counters skipped
      counters_[0x210] = static_cast<std::uint8_t>(counters_[0x210] + 2);
    }
    if (k == 300) {  // an ID outside the protocol
      CanFrame f{};
      f.id = 0x555;
      f.len = 2;
      f.data = {0xAB, 0xCD};
      raw(f);
    }
    if (k == 350) {  // wrong length: a SYNC cut to 6 bytes
      CanFrame f = encode(Sync{0, 0}, counters_[0x010]).frame;
      f.len = 6;
      raw(f);
    }
    if (k == 400) {  // out of range: a stray controller status with mode 9, a valid CRC and the
                     // sender's next counter (a refused frame moves no sequence: the genuine
                     // next frame is accepted)
      CanFrame f =
          encode(ControllerStatus{VehicleMode::kTracking, 2, 1, 80, 200}, counters_[0x400]).frame;
      f.data[1] = static_cast<std::uint8_t>((f.data[1] & 0x0FU) | (9U << 4U));
      f.data[0] = compute_crc(*find_spec(0x400), f);
      raw(f);
    }
  }

  CanBus& out_;
  bool inject_;
  std::array<std::uint8_t, kMaxStandardId + 1> counters_{};
  std::array<CanFrame, kMaxStandardId + 1> last_{};
  std::uint64_t sent_ = 0;
  std::uint64_t not_sent_ = 0;
};

/// --live: ticks of traffic in real time on a SocketCAN interface; 0 when every frame went out.
int send_live(const std::string& live, std::int64_t ticks, bool inject_faults) {
  SocketCanBus bus;
  SocketCanConfig cfg;
  cfg.interface = live;
  std::string error;
  if (!bus.open(cfg, error)) {
    std::fprintf(stderr, "auv-can-traffic: interface %s: %s\n", live.c_str(), error.c_str());
    return kExitFailure;
  }
  Generator gen(bus, inject_faults);
  const std::int64_t start = monotonic_ns();
  for (std::int64_t k = 0; k < ticks; ++k) {
    sleep_until_ns(start + k * kTickNs);
    gen.tick(k);
  }
  const BusStats st = bus.stats();
  std::printf("sent %llu frames on %s (%llu not sent: no_space=%llu errors=%llu)\n",
              static_cast<unsigned long long>(gen.sent()), live.c_str(),
              static_cast<unsigned long long>(gen.not_sent()),
              static_cast<unsigned long long>(st.tx_no_space),
              static_cast<unsigned long long>(st.tx_errors));
  return gen.not_sent() == 0 ? 0 : 1;
}

/// --output: ticks of traffic written as a candump log, frames serialised in arbitration order
/// one frame time apart from epoch_s on; 0 when the whole log was written.
int write_log(const std::string& output, const std::string& log_interface, double duration_s,
              double epoch_s, std::int64_t ticks, bool inject_faults) {
  VirtualBus bus(VirtualBusConfig{2, 256, 256, false});
  VirtualBusNode* tx = bus.attach();
  VirtualBusNode* recorder = bus.attach();
  CandumpWriter writer;
  std::string error;
  if (!writer.open(output, error)) {
    std::fprintf(stderr, "auv-can-traffic: %s\n", error.c_str());
    return kExitFailure;
  }
  const auto epoch_ns = static_cast<std::int64_t>(std::llround(epoch_s * 1e6)) * 1000;
  Generator gen(*tx, inject_faults);
  for (std::int64_t k = 0; k < ticks; ++k) {
    gen.tick(k);
    // Serialise this tick's frames in arbitration order, one frame time apart.
    bus.set_time_ns(k * kTickNs);
    bus.deliver();
    RxFrame rx;
    std::int64_t n = 0;
    while (recorder->receive(rx)) {
      writer.write(epoch_ns + rx.timestamp_ns + n * kFrameNs, log_interface, rx.frame);
      ++n;
    }
  }
  writer.close();
  if (writer.write_errors() != 0) {
    std::fprintf(stderr, "auv-can-traffic: write errors on %s\n", output.c_str());
    return kExitFailure;
  }
  std::printf("wrote %llu frames (%.2f s) to %s\n",
              static_cast<unsigned long long>(writer.written()), duration_s, output.c_str());
  return 0;
}
}  // namespace

// A function-try-block: an exception escaping the tool (std::bad_alloc, ...) exits 1 with a
// message, as auv::hal::parse_command_line() does for one escaping a subcommand (hal/cli.hpp).
int main(int argc, char** argv) try {
  CLI::App app{"Generate AUV protocol traffic into a candump log or onto a SocketCAN interface"};
  std::string output;
  std::string live;
  std::string log_interface = "vcan0";
  double duration_s = 5.0;
  double epoch_s = 1765500000.0;
  bool inject_faults = false;
  app.add_option("-o,--output", output, "write a candump log to this file");
  app.add_option("--live", live, "send in real time on this SocketCAN interface");
  app.add_option("--log-interface", log_interface, "interface name written into the log");
  app.add_option("-d,--duration-s", duration_s, "seconds of traffic")
      ->check(CLI::Range(0.01, 3600.0));
  app.add_option("--epoch-s", epoch_s, "wall time of the first frame in the log, s")
      ->check(CLI::Range(0.0, 9.0e9));
  app.add_flag("--inject-faults", inject_faults, "add one frame of each rejection reason");
  if (const int rc = parse_command_line(app, argc, argv); rc != kContinue) {
    return rc;
  }
  if (output.empty() == live.empty()) {
    std::fputs("auv-can-traffic: give exactly one of --output or --live\n", stderr);
    return 2;
  }
  const auto ticks = static_cast<std::int64_t>(std::llround(duration_s * 100.0));

  if (!live.empty()) {
    return send_live(live, ticks, inject_faults);
  }
  return write_log(output, log_interface, duration_s, epoch_s, ticks, inject_faults);
} catch (const std::exception& e) {
  std::fprintf(stderr, "auv-can-traffic: internal error: %s\n", e.what());
  return auv::hal::kExitFailure;
} catch (...) {
  std::fputs("auv-can-traffic: internal error: unknown exception\n", stderr);
  return auv::hal::kExitFailure;
}
