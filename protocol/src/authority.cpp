#include "auv/protocol/authority.hpp"

#include <cerrno>

#include "auv/protocol/text_codec.hpp"

namespace auv::proto::auth {
namespace {

constexpr std::uint64_t rotl(std::uint64_t x, unsigned b) {
  return (x << b) | (x >> (64U - b));
}

struct SipState {
  std::uint64_t v0, v1, v2, v3;
  void round() {
    v0 += v1;
    v1 = rotl(v1, 13);
    v1 ^= v0;
    v0 = rotl(v0, 32);
    v2 += v3;
    v3 = rotl(v3, 16);
    v3 ^= v2;
    v0 += v3;
    v3 = rotl(v3, 21);
    v3 ^= v0;
    v2 += v1;
    v1 = rotl(v1, 17);
    v1 ^= v2;
    v2 = rotl(v2, 32);
  }
  void compress(std::uint64_t m) {
    v3 ^= m;
    round();
    round();
    v0 ^= m;
  }
};

std::uint64_t load_le64(const std::uint8_t* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    v |= static_cast<std::uint64_t>(p[i]) << (8U * i);
  }
  return v;
}

void put_le(std::uint8_t* out, std::uint32_t v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = static_cast<std::uint8_t>((v >> (8U * i)) & 0xFFU);
  }
}

}  // namespace

std::uint64_t siphash24(const Key& key, std::span<const std::uint8_t> data) {
  const std::uint64_t k0 = load_le64(key.data(), 8);
  const std::uint64_t k1 = load_le64(key.data() + 8, 8);
  SipState s{k0 ^ 0x736f6d6570736575ULL, k1 ^ 0x646f72616e646f6dULL, k0 ^ 0x6c7967656e657261ULL,
             k1 ^ 0x7465646279746573ULL};
  const std::size_t n = data.size();
  const std::size_t whole = n - (n % 8U);
  for (std::size_t i = 0; i < whole; i += 8) {
    s.compress(load_le64(data.data() + i, 8));
  }
  const std::uint64_t last =
      (static_cast<std::uint64_t>(n & 0xFFU) << 56U) | load_le64(data.data() + whole, n - whole);
  s.compress(last);
  s.v2 ^= 0xFFU;
  for (int i = 0; i < 4; ++i) {
    s.round();
  }
  return s.v0 ^ s.v1 ^ s.v2 ^ s.v3;
}

std::uint32_t command_mac(const Key& key, std::uint16_t data_id, std::uint8_t command,
                          std::uint8_t controller, std::uint8_t trajectory, std::uint32_t freshness,
                          std::uint32_t nonce) {
  std::array<std::uint8_t, 12> m{};
  put_le(&m[0], data_id, 2);
  m[2] = command;
  m[3] = controller;
  m[4] = trajectory;
  put_le(&m[5], freshness, 4);
  put_le(&m[9], nonce & kNonceMask, 3);
  return static_cast<std::uint32_t>(siphash24(key, m) & kMacMask);
}

std::uint32_t sync_mac(const Key& key, std::uint16_t sync_data_id, std::uint32_t step_index,
                       std::uint32_t sim_time_ms) {
  std::array<std::uint8_t, 10> m{};
  put_le(&m[0], sync_data_id, 2);
  put_le(&m[2], step_index, 4);
  put_le(&m[6], sim_time_ms, 4);
  return static_cast<std::uint32_t>(siphash24(key, m) & kMacMask);
}

std::optional<Key> parse_key_hex(std::string_view hex) {
  if (hex.size() != 32) {
    return std::nullopt;
  }
  Key k{};
  for (std::size_t i = 0; i < 16; ++i) {
    const int hi = hex_digit_value(hex[2 * i]);
    const int lo = hex_digit_value(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) {
      return std::nullopt;
    }
    k[i] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  return k;
}

}  // namespace auv::proto::auth
