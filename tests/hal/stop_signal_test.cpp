// hal::install_stop_handler(): SIGINT and SIGTERM become a polled stop request (the bench plant
// writes its summary and CSV after one), not the default termination.
#include "auv/hal/stop_signal.hpp"

#include <gtest/gtest.h>

#include <csignal>

namespace {

// Each signal sets the flag and names itself; the process goes on.
TEST(StopSignal, SigintAndSigtermBecomeAPolledRequest) {
  auv::hal::install_stop_handler();
  auv::hal::clear_stop_request();
  EXPECT_FALSE(auv::hal::stop_requested());
  EXPECT_EQ(auv::hal::stop_signal(), 0);
  ASSERT_EQ(std::raise(SIGTERM), 0);
  EXPECT_TRUE(auv::hal::stop_requested());
  EXPECT_EQ(auv::hal::stop_signal(), SIGTERM);
  auv::hal::clear_stop_request();
  ASSERT_EQ(std::raise(SIGINT), 0);
  EXPECT_TRUE(auv::hal::stop_requested());
  EXPECT_EQ(auv::hal::stop_signal(), SIGINT);
  auv::hal::clear_stop_request();
  EXPECT_FALSE(auv::hal::stop_requested());
}

// A second Ctrl-C while the first is pending ends the process (a loop stuck past its poll).
TEST(StopSignal, ASecondSignalOfTheSameKindTerminates) {
  EXPECT_EXIT(
      {
        auv::hal::install_stop_handler();
        auv::hal::clear_stop_request();
        std::raise(SIGINT);
        std::raise(SIGINT);
        std::_Exit(0);  // not reached
      },
      testing::KilledBySignal(SIGINT), "");
}

}  // namespace
