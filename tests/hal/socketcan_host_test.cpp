// SocketCAN backend on any host (with or without CAN): open failures are reported clearly and a
// closed bus counts instead of crashing. Behaviour against a real vcan0 is in tests/vcan/cases.
#include <gtest/gtest.h>

#include "auv/hal/socketcan_bus.hpp"

namespace {
using namespace auv::hal;

TEST(SocketCanHost, OpeningAMissingInterfaceFailsWithAReason) {
  // Either the kernel has no CAN (socket fails) or the interface does not exist: both are said.
  SocketCanBus bus;
  SocketCanConfig cfg;
  cfg.interface = "auvnosuch0";
  std::string error;
  EXPECT_FALSE(bus.open(cfg, error));
  EXPECT_FALSE(bus.is_open());
  EXPECT_TRUE(error.find("socket(") != std::string::npos ||
              error.find("auvnosuch0") != std::string::npos)
      << error;
}

TEST(SocketCanHost, RejectsFilterIdsWiderThan11Bits) {
  // A 29-bit ID in the exact-ID filter list is a configuration error, caught before any syscall.
  SocketCanBus bus;
  SocketCanConfig cfg;
  cfg.accept_ids = {0x100, 0x800};
  std::string error;
  EXPECT_FALSE(bus.open(cfg, error));
  EXPECT_NE(error.find("11-bit"), std::string::npos) << error;
}

TEST(SocketCanHost, RejectsOverlongInterfaceNames) {
  // IFNAMSIZ limits names to 15 characters.
  SocketCanBus bus;
  SocketCanConfig cfg;
  cfg.interface = "a_very_long_interface_name";
  std::string error;
  EXPECT_FALSE(bus.open(cfg, error));
  EXPECT_NE(error.find("interface name"), std::string::npos) << error;
}

TEST(SocketCanHost, ClosedBusCountsSendErrorsAndReceivesNothing) {
  // Using a bus that failed to open is counted, never undefined.
  SocketCanBus bus;
  CanFrame f{};
  f.id = 0x10;
  EXPECT_EQ(bus.send(f), SendResult::kError);
  RxFrame rx{};
  EXPECT_FALSE(bus.receive(rx));
  EXPECT_EQ(bus.stats().tx_errors, 1U);
}

}  // namespace
