// A classic CAN 2.0 frame: what the codec packs and every bus (auv/hal/can_bus.hpp) carries.
// Header-only, no OS calls.
#pragma once

#include <array>
#include <cstdint>

namespace auv::proto {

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

}  // namespace auv::proto
