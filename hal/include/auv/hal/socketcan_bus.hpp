// Linux SocketCAN backend, written the can-utils way (candump.c / cansend.c):
//   - CAN_RAW socket bound to one interface; classic frames only (reads are checked against
//     CAN_MTU, CAN FD is never enabled);
//   - exact-ID receive filters (mask CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);
//   - error frames enabled (CAN_RAW_ERR_FILTER) and consumed into stats: bus-off is detected
//     from CAN_ERR_BUSOFF and cleared by CAN_ERR_RESTARTED or the next data frame;
//   - kernel receive timestamps (SO_TIMESTAMPNS) and drop counts (SO_RXQ_OVFL), msghdr built
//     once; a larger receive buffer (SO_RCVBUF, then SO_RCVBUFFORCE when privileged);
//   - ENOBUFS / EAGAIN on send is kNoSpace, counted, never fatal; ENETDOWN (interface down) is
//     counted and the socket kept, so traffic resumes when the interface comes back up; if the
//     interface disappears (ENODEV/ENXIO) the socket is re-opened by name, at most every
//     reopen_interval_ms.
// send() and receive() are non-blocking system calls: no allocation, no exceptions.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "auv/hal/can_bus.hpp"

namespace auv::hal {

struct SocketCanConfig {
  std::string interface = "vcan0";
  /// Exact standard IDs to receive; empty = every frame.
  std::vector<std::uint32_t> accept_ids{};
  /// Requested receive buffer, bytes (the kernel doubles it and may cap it).
  int rcvbuf_bytes = 1 << 20;
  /// Receive our own transmitted frames too (CAN_RAW_RECV_OWN_MSGS).
  bool receive_own = false;
  /// Minimum time between re-open attempts after the interface vanished, ms.
  std::int64_t reopen_interval_ms = 200;
};

class SocketCanBus final : public CanBus {
 public:
  SocketCanBus() = default;
  ~SocketCanBus() override;

  /// Open and bind (start-up; may allocate). On failure returns false and describes the step
  /// and errno in `error` (e.g. "socket(PF_CAN): Address family not supported by protocol").
  bool open(const SocketCanConfig& config, std::string& error);
  void close();
  bool is_open() const { return fd_ >= 0; }
  /// The socket, for poll()/select() in tools; -1 when closed.
  int fd() const { return fd_; }

  SendResult send(const CanFrame& frame) override;
  bool receive(RxFrame& out) override;
  BusStats stats() const override { return stats_; }

  /// Block up to timeout_ms for a frame to become readable (tools only, not the control loop).
  bool wait_readable(int timeout_ms) const;

 private:
  bool open_socket(std::string& error);
  void maybe_reopen();
  void handle_error_frame(std::uint32_t can_id, std::span<const std::uint8_t> data);
  /// After recvmsg failed with err: true to read again (EINTR); false to end this receive(),
  /// counting a real error (not EAGAIN) and marking a vanished interface for reopening.
  bool retry_after_receive_error(int err);
  /// Adds the kernel's cumulative SO_RXQ_OVFL count's growth since the last one to rx_drops.
  void count_kernel_drops(std::uint32_t drops);

  SocketCanConfig config_{};
  int fd_ = -1;
  bool need_reopen_ = false;
  std::int64_t last_reopen_attempt_ns_ = 0;
  std::uint32_t kernel_drops_ = 0;
  bool have_kernel_drops_ = false;
  BusStats stats_{};
};

}  // namespace auv::hal
