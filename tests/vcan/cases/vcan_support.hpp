// Helpers for tests against real vcan interfaces: shell commands, can-utils child processes,
// bounded waits. Test-only; they may allocate, block and fork.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "auv/hal/candump_log.hpp"
#include "auv/hal/socketcan_bus.hpp"

namespace auv::vcan_test {

/// Run a shell command; returns its exit status (-1 if it could not run or was signalled).
int sh(const std::string& command);

/// Sleep for ms milliseconds (test pacing only).
void sleep_ms(int ms);

/// Wait up to timeout_ms for one frame on `bus`; false on timeout.
bool receive_within(hal::SocketCanBus& bus, hal::RxFrame& out, int timeout_ms);

/// Drain everything that arrives until `quiet_ms` pass without a frame (bounded by max_ms).
std::vector<hal::RxFrame> drain(hal::SocketCanBus& bus, int quiet_ms, int max_ms = 20000);

/// Open a SocketCanBus or fail the current test with the reason.
bool open_bus(hal::SocketCanBus& bus, const hal::SocketCanConfig& cfg, std::string& error);

/// The frames of a candump log, in order.
std::vector<hal::CandumpRecord> read_log(const std::string& path);

/// `candump -L <interface>` as a child process writing to a file.
class Candump {
 public:
  Candump(const std::string& interface, const std::string& path);
  ~Candump();
  Candump(const Candump&) = delete;
  Candump& operator=(const Candump&) = delete;
  /// candump has no ready signal: send probe frames (ID kProbeId) with cansend until one shows
  /// up in the log. false if none did within ~10 s.
  bool wait_ready();
  /// SIGINT, then wait for exit. Idempotent.
  void stop();
  static constexpr std::uint32_t kProbeId = 0x7F0;

 private:
  std::string interface_;
  std::string path_;
  pid_t pid_ = -1;
};

}  // namespace auv::vcan_test
