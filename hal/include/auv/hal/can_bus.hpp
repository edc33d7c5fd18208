// The narrow CAN interface every backend implements (SocketCAN, the in-process virtual bus,
// a logging decorator). Modelled on ArduPilot's AP_HAL::CANIface: non-blocking send that says
// "sent / no space / error", non-blocking receive with a timestamp, counters instead of errors.
#pragma once

#include <cstdint>

#include "auv/protocol/can_frame.hpp"

namespace auv::hal {

// The frame type is the protocol's; hal's buses carry it unchanged.
using proto::CanFrame;
using proto::kMaxDataLength;
using proto::kMaxExtendedId;
using proto::kMaxStandardId;

/// A frame as it came off a bus.
struct RxFrame {
  CanFrame frame{};
  /// Reception time on CLOCK_MONOTONIC, ns (see clock.hpp). Backends convert kernel timestamps to
  /// this clock; the virtual bus uses its own simulated time.
  std::int64_t timestamp_ns = 0;
  /// Reception time on CLOCK_REALTIME, ns, when the backend knows it (SocketCAN kernel
  /// timestamp, candump log); 0 otherwise. Used for candump logs, never for control.
  std::int64_t wall_time_ns = 0;
};

enum class SendResult : std::uint8_t {
  kSent = 0,     ///< the frame was queued for transmission
  kNoSpace = 1,  ///< transmit queue full (SocketCAN ENOBUFS/EAGAIN); retry later or drop
  kError = 2,    ///< the bus refused it (interface down, bad frame, bus-off); counted
};

/// Cumulative counters since the bus was opened. Never reset behind the caller's back.
struct BusStats {
  std::uint64_t tx_frames = 0;       ///< frames accepted for transmission
  std::uint64_t rx_frames = 0;       ///< data frames delivered by receive()
  std::uint64_t tx_no_space = 0;     ///< sends answered kNoSpace
  std::uint64_t tx_errors = 0;       ///< sends answered kError
  std::uint64_t rx_errors = 0;       ///< failed or malformed reads (short read, ENETDOWN, ...)
  std::uint64_t rx_drops = 0;        ///< frames lost before we read them (kernel queue overflow)
  std::uint64_t error_frames = 0;    ///< error frames seen (SocketCAN CAN_ERR_FLAG)
  std::uint64_t bus_off_events = 0;  ///< transitions into bus-off
  std::uint64_t reopens = 0;         ///< times the backend re-attached to its interface
  bool bus_off = false;              ///< the controller reported bus-off and no restart since
  int last_errno = 0;                ///< errno of the latest failure, 0 if none
};

/// Contract for all implementations:
///   - send() and receive() never block, never allocate, never throw; they are safe to call from
///     the control loop;
///   - one thread per bus object (no internal locking);
///   - error frames are consumed into stats(), never returned by receive().
class CanBus {
 public:
  virtual ~CanBus() = default;
  CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;

  /// Queue one frame for transmission.
  virtual SendResult send(const CanFrame& frame) = 0;
  /// Take the oldest received data frame, if any; false when nothing is waiting.
  virtual bool receive(RxFrame& out) = 0;
  virtual BusStats stats() const = 0;
};

}  // namespace auv::hal
