// The tracks0/data.csv reader (what the replay reads frame by frame), over the whole input.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>

#include "datasets/euroc/euroc_reader.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using canopy::datasets::TracksCsvReader;
  const std::string path = canopy::fuzz::writeInputFile(data, size, "data.csv");
  canopy::Expected<TracksCsvReader> reader = TracksCsvReader::open(path);
  if (!reader.isOk()) return 0;
  TracksCsvReader tracks = std::move(reader).value();
  canopy::datasets::StereoFrame frame;
  for (;;) {
    canopy::Expected<bool> got = tracks.next(&frame);
    if (!got.isOk() || !*got) break;
  }
  return 0;
}
