// Streaming readers of the EuRoC ASL layout (Burri et al., IJRR 2016) and of Canopy's
// `mav0/tracks0/` folder (DESIGN.md): each reader holds one line in memory and hands out one
// row (or one stereo frame) per call, so a whole sequence is never loaded at once.
//
// Every error names the file and the line: malformed rows (wrong column count, text that is
// not a number, NaN or infinite values, a zero quaternion), timestamps that do not increase,
// and missing files (kNotFound); an IMU or ground-truth file without a data row is an error
// too (kParseError naming the file). Lines starting with '#' (the header) and blank lines are
// skipped.
//
//   Expected<ImuCsvReader> imu = ImuCsvReader::open("mav0/imu0/data.csv");
//   ImuSample s;
//   for (;;) {
//     Expected<bool> got = imu->next(&s);   // true: a sample; false: end of file
//     if (!got.isOk()) return got.status();
//     if (!*got) break;
//     ...
//   }
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "core/common/expected.h"
#include "datasets/euroc/csv.h"
#include "datasets/euroc/euroc_types.h"

namespace canopy::datasets {

// `imu0/data.csv`: timestamp [ns], w_x, w_y, w_z [rad/s], a_x, a_y, a_z [m/s²]. Timestamps
// strictly increase.
class ImuCsvReader {
 public:
  static Expected<ImuCsvReader> open(const std::string& path);
  Expected<bool> next(ImuSample* sample);
  const std::string& path() const { return reader_.path(); }

 private:
  explicit ImuCsvReader(detail::CsvLineReader reader) : reader_(std::move(reader)) {}
  detail::CsvLineReader reader_;
  std::vector<std::string_view> fields_;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
};

// `state_groundtruth_estimate0/data.csv`, 17 columns: timestamp [ns], p (3), q_wxyz (4,
// Hamilton, body to world), v (3), gyro bias (3), acc bias (3). Timestamps strictly increase;
// the quaternion is normalized (one whose norm is off by more than 1% is an error: most
// likely a column-order mistake).
class GroundTruthCsvReader {
 public:
  static Expected<GroundTruthCsvReader> open(const std::string& path);
  Expected<bool> next(GroundTruthState* state);
  const std::string& path() const { return reader_.path(); }

 private:
  explicit GroundTruthCsvReader(detail::CsvLineReader reader) : reader_(std::move(reader)) {}
  detail::CsvLineReader reader_;
  std::vector<std::string_view> fields_;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
};

// Whether the first data row of `path` has the 17 comma-separated columns of a state csv (a
// file that cannot be read is not one: its reader reports why).
bool isGroundTruthStateCsv(const std::string& path);

// `cam0/data.csv`: timestamp [ns], filename. The entry's path is <csv folder>/data/<filename>;
// whether that image exists is not checked here (EuRoC excerpts list images they lack).
class ImageListReader {
 public:
  static Expected<ImageListReader> open(const std::string& csv_path);
  Expected<bool> next(ImageEntry* entry);
  const std::string& path() const { return reader_.path(); }

 private:
  ImageListReader(detail::CsvLineReader reader, std::string image_dir)
      : reader_(std::move(reader)), image_dir_(std::move(image_dir)) {}
  detail::CsvLineReader reader_;
  std::string image_dir_;
  std::vector<std::string_view> fields_;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
};

// `tracks0/data.csv` (DESIGN.md): timestamp [ns], track_id, u_left, v_left, u_right,
// v_right, rows grouped by frame and sorted by timestamp. next() returns one whole frame.
// Errors: a timestamp that goes back, a track id below -1, a track id twice in one frame, a
// -1 row sharing its frame with observations, a non-finite left pixel, a right pixel with
// only one of its two coordinates NaN.
class TracksCsvReader {
 public:
  static Expected<TracksCsvReader> open(const std::string& path);
  Expected<bool> next(StereoFrame* frame);
  const std::string& path() const { return reader_.path(); }

 private:
  struct Row {
    std::int64_t t_ns = 0;
    StereoObservation obs;
    int line = 0;
  };
  explicit TracksCsvReader(detail::CsvLineReader reader) : reader_(std::move(reader)) {}
  // Reads one row into pending_ (has_pending_ false at the end of the file).
  Status readRow();

  detail::CsvLineReader reader_;
  std::vector<std::string_view> fields_;
  Row pending_;
  bool has_pending_ = false;
  bool started_ = false;
  std::unordered_set<std::int64_t> frame_ids_;
};

// The folders of one sequence. `root` is either the `mav0` folder itself or the folder that
// contains it.
class EurocSequence {
 public:
  static Expected<EurocSequence> open(const std::string& root);

  const std::string& mav0() const { return mav0_; }
  // <mav0>/<sensor>, e.g. sensorDir("imu0").
  std::string sensorDir(const std::string& sensor) const { return mav0_ + "/" + sensor; }
  bool hasSensor(const std::string& sensor) const;
  // kInvalidArgument when the folder `out_dir` (which need not exist yet) is one of the
  // sequence's `input_sensors` folders or inside one: a tool must not write its outputs over
  // its inputs. `flag` names the option in the message, e.g. "--out".
  Status checkOutputOutsideInputs(const std::string& out_dir,
                                  const std::vector<std::string>& input_sensors,
                                  const std::string& flag) const;

  Expected<ImuCsvReader> openImu() const;
  Expected<GroundTruthCsvReader> openGroundTruth() const;
  Expected<ImageListReader> openImages(int camera_index) const;  // cam0, cam1
  Expected<TracksCsvReader> openTracks() const;

  Expected<ImuSensorInfo> imuInfo() const;
  Expected<CameraSensorInfo> cameraInfo(int camera_index) const;
  Expected<StereoTracksCalibration> tracksCalibration() const;

 private:
  explicit EurocSequence(std::string mav0) : mav0_(std::move(mav0)) {}
  std::string mav0_;
};

}  // namespace canopy::datasets
