// A classic CAN 2.0 frame and a received frame with its timestamps. Header-only, no OS calls.
#pragma once

#include <array>
#include <cstdint>

namespace auv::hal {

/// Largest standard (11-bit) identifier.
inline constexpr std::uint32_t kMaxStandardId = 0x7FFU;
/// Largest extended (29-bit) identifier.
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFFU;
/// Classic CAN payload capacity in bytes.
inline constexpr std::uint8_t kMaxDataLength = 8;

/// One classic CAN frame. `id` holds only the identifier bits (11 or 29); the frame type lives in
/// the flags, never in `id` (unlike struct can_frame, which packs them into can_id).
struct CanFrame {
  std::uint32_t id = 0;   ///< 11-bit unless `extended`
  std::uint8_t len = 0;   ///< 0..8 data bytes
  bool extended = false;  ///< 29-bit identifier
  bool rtr = false;       ///< remote transmission request (no data)
  bool error = false;     ///< SocketCAN error frame (id holds the CAN_ERR_* class bits)
  std::array<std::uint8_t, kMaxDataLength> data{};

  friend constexpr bool operator==(const CanFrame&, const CanFrame&) = default;
};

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

}  // namespace auv::hal
