// libFuzzer harness: the firmware config loader (firmware/include/auv/firmware/core/config.hpp
// parse_config). The input is the TOML text. parse_config must never crash, and a config it
// accepts must be one the firmware can run: a CanAdapter is built from it on a virtual bus and
// runs 20 lock-step periods (Sync + heartbeat each) with its invariants checked: finite,
// disarmed-zero setpoints and one step per Sync.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "auv/firmware/can/can_adapter.hpp"
#include "auv/firmware/core/config.hpp"
#include "auv/firmware/drivers/lockstep.hpp"
#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/codec.hpp"
#include "fuzz_common.hpp"

namespace fw = auv::firmware;
namespace hal = auv::hal;
namespace proto = auv::proto;

namespace {

void run_loop(const fw::FirmwareConfig& cfg) {
  hal::VirtualBus bus(hal::VirtualBusConfig{4, 64, 256, true});
  hal::VirtualBusNode* vehicle = bus.attach();
  hal::VirtualBusNode* port = bus.attach();
  fw::CanAdapter loop(cfg, *port);
  fw::LockstepDriver driver(loop);
  proto::TxCounters tx;
  // Whole ms periods as the simulator sends them (at least 1 ms).
  const double period_ms = std::round(cfg.loop.period_ms);
  const auto step_ms =
      static_cast<std::uint32_t>(period_ms < 1.0 ? 1.0 : std::fmin(period_ms, 1e6));
  std::uint64_t steps = 0;
  for (std::uint32_t k = 0; k < 20; ++k) {
    const std::uint32_t t_ms = k * step_ms;
    bus.set_time_ns(static_cast<std::int64_t>(t_ms) * 1'000'000);
    proto::Heartbeat hb;
    hb.node_id = static_cast<std::uint8_t>(proto::NodeId::kSimulator);
    hb.state = proto::NodeState::kOperational;
    vehicle->send(tx.encode(hb).frame);
    vehicle->send(tx.encode(proto::Sync{k, t_ms}).frame);
    if (driver.poll_and_step().stepped) {
      ++steps;
    }
    AUV_FUZZ_CHECK(loop.counters().steps == steps);
    AUV_FUZZ_CHECK(steps <= k + 1U);
    if (steps > 0) {
      AUV_FUZZ_CHECK(loop.last().allocation.thrust_n.allFinite());
      if (loop.modes().mode() == fw::Mode::kDisarmed) {
        AUV_FUZZ_CHECK(loop.last().allocation.thrust_n.isZero(0.0));
      }
    }
    hal::RxFrame rx;
    while (vehicle->receive(rx)) {
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  fw::FirmwareConfig cfg;
  std::string error;
  if (fw::parse_config(text, cfg, error)) {
    AUV_FUZZ_CHECK(error.empty());
    run_loop(cfg);
  } else {
    AUV_FUZZ_CHECK(!error.empty());
  }
  return 0;
}
