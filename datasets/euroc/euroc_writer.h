// Streaming writers of the EuRoC ASL csv files and of `mav0/tracks0/data.csv` (DESIGN.md).
// Numbers are written as the shortest text that reads back exactly, so a write/read round
// trip is lossless. Each writer creates the parent folders, refuses timestamps that do not
// increase (kInvalidArgument naming the file and the timestamp), and must be close()d: the
// file is complete only when close() returned ok.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_set>

#include "core/common/expected.h"
#include "datasets/euroc/csv.h"
#include "datasets/euroc/euroc_types.h"

namespace canopy::datasets {

class ImuCsvWriter {
 public:
  static Expected<ImuCsvWriter> create(const std::string& path);
  Status write(const ImuSample& sample);
  Status close() { return file_.close(); }

 private:
  explicit ImuCsvWriter(detail::TextFileWriter file) : file_(std::move(file)) {}
  detail::TextFileWriter file_;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
};

// The 17-column `state_groundtruth_estimate0/data.csv` (quaternion w first).
class GroundTruthCsvWriter {
 public:
  static Expected<GroundTruthCsvWriter> create(const std::string& path);
  Status write(const GroundTruthState& state);
  Status close() { return file_.close(); }

 private:
  explicit GroundTruthCsvWriter(detail::TextFileWriter file) : file_(std::move(file)) {}
  detail::TextFileWriter file_;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
};

// `tracks0/data.csv`, one frame per call. Also refuses negative or repeated track ids within a
// frame, a non-finite left pixel and a right pixel with only one coordinate NaN. An empty frame
// is written as one row with track_id -1.
class TracksCsvWriter {
 public:
  static Expected<TracksCsvWriter> create(const std::string& path);
  Status writeFrame(const StereoFrame& frame);
  Status close() { return file_.close(); }

 private:
  explicit TracksCsvWriter(detail::TextFileWriter file) : file_(std::move(file)) {}
  detail::TextFileWriter file_;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
  std::unordered_set<std::int64_t> frame_ids_;
};

}  // namespace canopy::datasets
