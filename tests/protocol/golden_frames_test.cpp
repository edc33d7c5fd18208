// Golden frames: every message of protocol/auv.dbc, encoded from a typed message through the
// generated MessageTraits and the codec, must give exactly the bytes
// tests/protocol/make_golden_frames.py computed from the DBC alone (canmatrix, python-can, its own
// CRC), and those bytes must decode back to the typed message the script expects. A field mapped to
// the wrong signal (say DvlVelocity u and v swapped, in both directions) changes the bytes and
// fails here.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <set>
#include <sstream>
#include <string>
#include <variant>

#include "auv/protocol/codec.hpp"

namespace {
using namespace auv;
using namespace auv::proto;

std::string hex(const std::array<std::uint8_t, 8>& bytes) {
  std::ostringstream s;
  s << std::hex << std::uppercase;
  for (const std::uint8_t b : bytes) {
    s << (b < 16 ? "0" : "") << static_cast<unsigned>(b);
  }
  return s.str();
}

std::set<std::uint32_t>& ids_checked() {
  static std::set<std::uint32_t> ids;
  return ids;
}

template <typename M>
void check_golden(const char* name, std::uint32_t id, std::uint8_t counter, const M& input,
                  const std::array<std::uint8_t, 8>& bytes, const M& expected) {
  SCOPED_TRACE(std::string(name) + " " + hex(bytes));
  ids_checked().insert(id);
  const Encoded e = encode(input, counter);
  EXPECT_EQ(e.status, EncodeStatus::kOk);
  EXPECT_EQ(e.frame.id, id);
  EXPECT_EQ(e.frame.len, kFrameLength);
  EXPECT_EQ(hex(e.frame.data), hex(bytes));

  CanFrame frame{};
  frame.id = id;
  frame.len = kFrameLength;
  frame.data = bytes;
  const DecodeResult<M> d = decode<M>(frame);
  ASSERT_TRUE(d.ok()) << to_string(d.reason);
  EXPECT_EQ(d.counter, counter);
  EXPECT_TRUE(d.msg == expected);
  // The decoded message is on the wire grid: it encodes to the same bytes again.
  EXPECT_EQ(hex(encode(d.msg, counter).frame.data), hex(bytes));

  const AnyDecoded any = decode_any(frame);
  ASSERT_TRUE(any.ok());
  ASSERT_TRUE(std::holds_alternative<M>(any.msg));
  EXPECT_TRUE(std::get<M>(any.msg) == expected);
  ASSERT_NE(any.spec, nullptr);
  EXPECT_EQ(any.spec->name, name);
}

TEST(ProtocolGolden, EveryMessageEncodesAndDecodesTheDbcBytes) {
#include "golden_frames.inc"
  // Every CAN ID of the generated tables has golden frames.
  for (const MessageSpec& spec : kMessages) {
    EXPECT_EQ(ids_checked().count(spec.id), 1U) << spec.name << " has no golden frame";
  }
  EXPECT_EQ(ids_checked().size(), kMessages.size());
}
}  // namespace
