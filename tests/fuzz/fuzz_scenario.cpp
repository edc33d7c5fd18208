// libFuzzer harness: the simulator's scenario loader (sim_host/include/auv/sim/scenario.hpp
// load_scenario_text). The input is the TOML text. The loader must never crash; a refusal carries
// a message; an accepted scenario round-trips: load_scenario_text(to_toml(c)) accepts it and
// prints the same text again (the documented round-trip of `auv-sim show`).
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "auv/sim/scenario.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auv::sim::ScenarioLoad first = auv::sim::load_scenario_text(text, "fuzz.toml", {});
  if (!first.config) {
    AUV_FUZZ_CHECK(!first.error.empty());
    return 0;
  }
  const std::string printed = auv::sim::to_toml(*first.config);
  const auv::sim::ScenarioLoad second = auv::sim::load_scenario_text(printed, "fuzz.toml", {});
  if (!second.config) {
    std::fprintf(stderr, "to_toml output refused: %s\n", second.error.c_str());
    AUV_FUZZ_CHECK(false && "an accepted scenario's to_toml() loads again");
  }
  AUV_FUZZ_CHECK(auv::sim::to_toml(*second.config) == printed);
  return 0;
}
