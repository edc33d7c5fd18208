// Shared helpers of the libFuzzer harnesses (tests/fuzz/, docs/testing.md "Fuzzing").
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace auv::fuzz {

/// Reads the fuzz input front to back; past the end every value is 0, so any input is a valid
/// program and a hand-written seed reads exactly as it is written (little-endian integers).
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool empty() const { return pos_ >= size_; }
  std::uint8_t u8() { return pos_ < size_ ? data_[pos_++] : std::uint8_t{0}; }
  std::uint16_t u16() {
    const auto lo = u8();
    return static_cast<std::uint16_t>(lo | (u8() << 8U));
  }
  std::uint32_t u32() {
    const std::uint32_t lo = u16();
    return lo | (static_cast<std::uint32_t>(u16()) << 16U);
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

/// A violated invariant: print it and abort, which libFuzzer reports as a crash with the input.
[[noreturn]] inline void fail(const char* what, const char* file, int line) {
  std::fprintf(stderr, "fuzz invariant violated at %s:%d: %s\n", file, line, what);
  std::abort();
}

}  // namespace auv::fuzz

#define AUV_FUZZ_CHECK(cond)                        \
  do {                                              \
    if (!(cond)) {                                  \
      ::auv::fuzz::fail(#cond, __FILE__, __LINE__); \
    }                                               \
  } while (false)
