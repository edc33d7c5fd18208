// CRC-8 SAE J1850 as used by AUTOSAR E2E profile 1: polynomial 0x1D, initial value 0xFF, final
// XOR 0xFF, no reflection. Check value: crc8_j1850("123456789") == 0x4B.
// constexpr, table-driven, allocation-free; safe on every path.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace auv::proto {

namespace detail {
constexpr std::array<std::uint8_t, 256> make_crc8_j1850_table() {
  std::array<std::uint8_t, 256> table{};
  for (std::size_t i = 0; i < table.size(); ++i) {
    auto crc = static_cast<unsigned>(i);
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x80U) != 0 ? ((crc << 1U) ^ 0x1DU) & 0xFFU : (crc << 1U) & 0xFFU;
    }
    table[i] = static_cast<std::uint8_t>(crc);
  }
  return table;
}
inline constexpr std::array<std::uint8_t, 256> kCrc8J1850Table = make_crc8_j1850_table();
}  // namespace detail

inline constexpr std::uint8_t kCrc8J1850Init = 0xFF;
inline constexpr std::uint8_t kCrc8J1850XorOut = 0xFF;

/// Feed `bytes` into a running (not yet final-XORed) CRC register.
constexpr std::uint8_t crc8_j1850_update(std::uint8_t reg, std::span<const std::uint8_t> bytes) {
  for (const std::uint8_t b : bytes) {
    reg = detail::kCrc8J1850Table[static_cast<std::uint8_t>(reg ^ b)];
  }
  return reg;
}

/// Complete CRC-8 SAE J1850 of `bytes`.
constexpr std::uint8_t crc8_j1850(std::span<const std::uint8_t> bytes) {
  return static_cast<std::uint8_t>(crc8_j1850_update(kCrc8J1850Init, bytes) ^ kCrc8J1850XorOut);
}

}  // namespace auv::proto
