// The controller ids on the wire (protocol/auv.dbc, Command.controller and
// ControllerStatus.controller) are auv::control::ControllerKind: every kind has a value name equal
// to control's name for it, and no id past the last kind is accepted by the codec.
#include <gtest/gtest.h>

#include <cstdint>
#include <iterator>

#include "auv/control/controller.hpp"
#include "auv/protocol/codec.hpp"

namespace {
using namespace auv;
using namespace auv::proto;

TEST(ProtocolControllerIds, ValueNamesAreTheControllerKinds) {
  for (const MessageKind kind : {MessageKind::kCommand, MessageKind::kControllerStatus}) {
    const auto names = value_names(kind, "controller");
    ASSERT_EQ(names.size(), std::size(auv::control::kAllControllerKinds)) << to_string(kind);
    for (const auv::control::ControllerKind k : auv::control::kAllControllerKinds) {
      const auto raw = static_cast<std::int64_t>(k);
      ASSERT_LT(static_cast<std::size_t>(raw), names.size());
      EXPECT_EQ(names[static_cast<std::size_t>(raw)].raw, raw);
      EXPECT_EQ(names[static_cast<std::size_t>(raw)].name, auv::control::to_string(k));
    }
  }
}

TEST(ProtocolControllerIds, EveryKindTravelsAndNoOtherIdDecodes) {
  for (const auv::control::ControllerKind k : auv::control::kAllControllerKinds) {
    const Command c{CommandCode::kSelectController, static_cast<ControllerId>(k), 0};
    const Encoded e = encode(c, 1);
    ASSERT_EQ(e.status, EncodeStatus::kOk) << auv::control::to_string(k);
    const DecodeResult<Command> d = decode<Command>(e.frame);
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d.msg.controller, static_cast<ControllerId>(k));
  }
  // One past the last kind: the encoder saturates it, and a frame carrying it is refused.
  const auto past = static_cast<ControllerId>(std::size(auv::control::kAllControllerKinds));
  EXPECT_EQ(encode(Command{CommandCode::kSelectController, past, 0}, 1).status,
            EncodeStatus::kClamped);
  const MessageSpec& spec = *find_spec(MessageKind::kCommand, 0);
  SignalValues v{};
  v[0] = static_cast<double>(CommandCode::kSelectController);
  v[1] = static_cast<double>(past - 1U);
  Encoded e = encode_values(spec, v, 2);
  ASSERT_EQ(e.status, EncodeStatus::kOk);
  e.frame.data[2] = static_cast<std::uint8_t>((e.frame.data[2] & 0xF0U) | past);  // bits 16..19
  e.frame.data[0] = compute_crc(spec, e.frame);
  EXPECT_EQ(decode<Command>(e.frame).reason, RejectReason::kOutOfRange);
}
}  // namespace
