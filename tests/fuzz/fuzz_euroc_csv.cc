// The csv readers on one input: the EuRoC imu0 and ground-truth readers, the image list, the
// line reader in whitespace mode with its number parsers (as the TUM reader uses them), and
// the trajectory reader of canopy_evaluate in each format.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "datasets/euroc/csv.h"
#include "datasets/euroc/euroc_reader.h"
#include "datasets/evaluation/trajectory_io.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

using namespace canopy;

// Reads every row; stops at the first error, as the callers do.
template <class Reader, class Row>
void readAll(Expected<Reader> reader) {
  if (!reader.isOk()) return;
  Reader r = std::move(reader).value();
  Row row;
  for (;;) {
    Expected<bool> got = r.next(&row);
    if (!got.isOk() || !*got) return;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = fuzz::writeInputFile(data, size, "data.csv");
  readAll<datasets::ImuCsvReader, datasets::ImuSample>(datasets::ImuCsvReader::open(path));
  readAll<datasets::GroundTruthCsvReader, datasets::GroundTruthState>(
      datasets::GroundTruthCsvReader::open(path));
  readAll<datasets::ImageListReader, datasets::ImageEntry>(datasets::ImageListReader::open(path));

  using datasets::detail::CsvLineReader;
  Expected<CsvLineReader> lines = CsvLineReader::open(path, CsvLineReader::Separator::kWhitespace);
  if (lines.isOk()) {
    CsvLineReader reader = std::move(lines).value();
    std::vector<std::string_view> fields;
    while (reader.nextRow(&fields)) {
      for (std::string_view f : fields) {
        std::int64_t i = 0;
        double d = 0.0;
        static_cast<void>(datasets::detail::parseInt64(f, &i));
        static_cast<void>(datasets::detail::parseDouble(f, &d));
        static_cast<void>(datasets::detail::parseSecondsToNs(f, &i));
      }
    }
  }

  const std::string text(reinterpret_cast<const char*>(data), size);
  for (const auto format : {eval::TrajectoryFormat::kAuto, eval::TrajectoryFormat::kEurocCsv,
                            eval::TrajectoryFormat::kTum}) {
    eval::ReadOptions options;
    options.format = format;
    options.drop_duplicate_timestamps = format == eval::TrajectoryFormat::kAuto;
    std::istringstream in(text);
    static_cast<void>(eval::parseTrajectory(in, "input", options));
  }
  return 0;
}
