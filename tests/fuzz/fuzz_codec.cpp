// libFuzzer harness: the wire codec and the link receiver
// (protocol/include/auv/protocol/protocol.hpp, link_receiver.hpp), the first stage of the
// firmware's receive path, on its own so it runs at full speed. The input is a sequence of 11-byte
// frames: u16 (bits 0-10 id, 11 extended, 12 remote, 13 error, 14 "make the CRC valid", 15
// "extended id high bits follow"), u8 len (mod 9), 8 data bytes. For every frame:
//   - a frame the stateless decoder accepts has every value finite and inside its signal's
//     [min, max]; encoding those values again gives a frame that decodes to the same values and
//     counter (the encoder and the decoder agree);
//   - decode_any agrees with decode_values;
//   - LinkReceiver never accepts a frame the stateless decoder refuses, and it accounts for
//     every frame (accepted + rejected = frames).
#include <cmath>
#include <cstdint>

#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"
#include "fuzz_common.hpp"

namespace proto = auv::proto;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auv::fuzz::Reader in(data, size);
  proto::LinkReceiver receiver(proto::LinkReceiverConfig{8, true});
  std::uint64_t frames = 0;
  while (!in.empty()) {
    const std::uint16_t head = in.u16();
    proto::CanFrame f{};
    f.id = head & proto::kMaxStandardId;
    f.extended = (head & 0x0800U) != 0;
    f.rtr = (head & 0x1000U) != 0;
    f.error = (head & 0x2000U) != 0;
    if ((head & 0x8000U) != 0) {
      f.id |= (static_cast<std::uint32_t>(in.u16()) << 11U) & proto::kMaxExtendedId;
    }
    f.len = static_cast<std::uint8_t>(in.u8() % (proto::kMaxDataLength + 1U));
    for (auto& b : f.data) {
      b = in.u8();
    }
    if ((head & 0x4000U) != 0) {
      if (const proto::MessageSpec* spec = proto::find_spec(f.id)) {
        f.data[0] = proto::compute_crc(*spec, f);
      }
    }

    const proto::ValuesDecoded d = proto::decode_values(f);
    const proto::AnyDecoded any = proto::decode_any(f);
    AUV_FUZZ_CHECK(any.reason == d.reason);
    AUV_FUZZ_CHECK(any.ok() == !std::holds_alternative<std::monostate>(any.msg));
    if (d.reason == proto::RejectReason::kNone) {
      AUV_FUZZ_CHECK(d.spec != nullptr);
      for (std::size_t i = 0; i < d.spec->signals.size(); ++i) {
        const proto::SignalSpec& s = d.spec->signals[i];
        AUV_FUZZ_CHECK(std::isfinite(d.values[i]));
        AUV_FUZZ_CHECK(d.values[i] >= s.min - std::fabs(s.factor) * 0.5);
        AUV_FUZZ_CHECK(d.values[i] <= s.max + std::fabs(s.factor) * 0.5);
      }
      const proto::Encoded e = proto::encode_values(*d.spec, d.values, d.counter);
      AUV_FUZZ_CHECK(e.status == proto::EncodeStatus::kOk);
      const proto::ValuesDecoded again = proto::decode_values(e.frame);
      AUV_FUZZ_CHECK(again.reason == proto::RejectReason::kNone);
      AUV_FUZZ_CHECK(again.spec == d.spec);
      AUV_FUZZ_CHECK(again.counter == d.counter);
      for (std::size_t i = 0; i < d.spec->signals.size(); ++i) {
        AUV_FUZZ_CHECK(again.values[i] == d.values[i]);
      }
    }
    const proto::AnyDecoded r = receiver.accept(f);
    ++frames;
    AUV_FUZZ_CHECK(!r.ok() || d.reason == proto::RejectReason::kNone);
    AUV_FUZZ_CHECK(receiver.accepted() + receiver.rejected_total() == frames);
  }
  return 0;
}
