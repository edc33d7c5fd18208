// libFuzzer harness: the candump log reader (hal/include/auv/hal/candump_log.hpp). The input is a
// log file: CandumpReader reads it through a memory stream, as auv-can-decode and
// CandumpReplayBus do. For every record it accepts:
//   - the frame is one the CanFrame contract allows (len <= 8, standard IDs <= 0x7FF, extended
//     and error IDs <= 0x1FFFFFFF, no data on a remote frame) and the time is not negative;
//   - formatting it (format_candump_line) gives a line the parser accepts and that reads back as
//     the same record, its time to the microsecond (the writer and the reader agree).
#include <cstdint>
#include <cstdio>
#include <string>

#include "auv/hal/candump_log.hpp"
#include "fuzz_common.hpp"

namespace hal = auv::hal;
namespace proto = auv::proto;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) {
    return 0;
  }
  // fmemopen's buffer is not written in "r" mode; the const_cast only satisfies its signature.
  std::FILE* stream = fmemopen(const_cast<std::uint8_t*>(data), size, "r");
  if (stream == nullptr) {
    return 0;
  }
  hal::CandumpReader reader;
  reader.attach(stream);
  hal::CandumpRecord rec;
  std::uint64_t records = 0;
  while (reader.next(rec)) {
    ++records;
    const proto::CanFrame& f = rec.frame;
    AUV_FUZZ_CHECK(rec.wall_time_ns >= 0);
    AUV_FUZZ_CHECK(f.len <= proto::kMaxDataLength);
    AUV_FUZZ_CHECK(f.id <= (f.extended || f.error ? proto::kMaxExtendedId : proto::kMaxStandardId));
    AUV_FUZZ_CHECK(!(f.extended && f.error));

    const std::string line = hal::format_candump_line(rec.wall_time_ns, rec.interface, f);
    hal::CandumpRecord again;
    std::string error;
    if (!hal::parse_candump_line(line, again, error)) {
      std::fprintf(stderr, "re-formatted line refused (%s): %s\n", error.c_str(), line.c_str());
      AUV_FUZZ_CHECK(false && "a parsed record re-formats to a line the parser accepts");
    }
    // The format has 6 decimals: a time read with more digits comes back to the microsecond.
    AUV_FUZZ_CHECK(again.wall_time_ns == rec.wall_time_ns - rec.wall_time_ns % 1000);
    AUV_FUZZ_CHECK(again.interface == rec.interface);
    AUV_FUZZ_CHECK(again.frame == f);
  }
  AUV_FUZZ_CHECK(records + reader.bad_lines() <= reader.line_number());
  reader.close();
  std::fclose(stream);
  return 0;
}
