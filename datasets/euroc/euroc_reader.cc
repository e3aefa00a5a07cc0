#include "datasets/euroc/euroc_reader.h"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <system_error>

#include "core/common/quote.h"
#include "datasets/euroc/sensor_yaml.h"

namespace canopy::datasets {
namespace {

using detail::CsvLineReader;

// Parses fields [first, first + n) as finite doubles into out; on failure names the column.
Status parseFinite(const CsvLineReader& reader, const std::vector<std::string_view>& fields,
                   std::size_t first, int n, double* out) {
  for (int k = 0; k < n; ++k) {
    const std::string_view f = fields[first + k];
    if (!detail::parseDouble(f, &out[k])) {
      return reader.error("column " + std::to_string(first + k + 1) + ": " + boundedQuote(f) +
                          " is not a number");
    }
    if (!std::isfinite(out[k])) {
      return reader.error("column " + std::to_string(first + k + 1) + ": value " + boundedQuote(f) +
                          " is not finite");
    }
  }
  return Status::ok();
}

Status parseTimestampNs(const CsvLineReader& reader, std::string_view field, std::int64_t* t_ns) {
  if (!detail::parseInt64(field, t_ns)) {
    return reader.error("timestamp " + boundedQuote(field) + " is not an integer (nanoseconds)");
  }
  return Status::ok();
}

// Strictly increasing timestamps.
Status checkIncreasing(const CsvLineReader& reader, std::int64_t t_ns, std::int64_t* last,
                       bool* has_last) {
  if (*has_last && t_ns <= *last) {
    return reader.error("timestamp " + std::to_string(t_ns) +
                        (t_ns == *last ? " repeats" : " goes back from " + std::to_string(*last)));
  }
  *last = t_ns;
  *has_last = true;
  return Status::ok();
}

Status checkColumns(const CsvLineReader& reader, const std::vector<std::string_view>& fields,
                    std::size_t expected, const char* what) {
  if (fields.size() != expected) {
    return reader.error("expected " + std::to_string(expected) + " columns (" + what + "), found " +
                        std::to_string(fields.size()));
  }
  return Status::ok();
}

// Hamilton quaternion (w, x, y, z) to a rotation; errors for a norm off by more than 1%.
Status makeRotation(const CsvLineReader& reader, double w, double x, double y, double z, Rot3* R) {
  const Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (!(std::abs(norm - 1.0) <= 0.01)) {
    return reader.error("quaternion norm " + std::to_string(norm) +
                        " is not 1 (check the column order)");
  }
  *R = Rot3(q);
  return Status::ok();
}

}  // namespace

// ---- imu0 ----------------------------------------------------------------------------------

Expected<ImuCsvReader> ImuCsvReader::open(const std::string& path) {
  Expected<CsvLineReader> r = CsvLineReader::open(path, CsvLineReader::Separator::kComma);
  if (!r.isOk()) return r.status();
  return ImuCsvReader(std::move(r).value());
}

Expected<bool> ImuCsvReader::next(ImuSample* sample) {
  if (!reader_.nextRow(&fields_)) {
    if (has_last_) return false;
    return Status(StatusCode::kParseError, path() + ": no IMU samples (the file has no data rows)");
  }
  CANOPY_RETURN_IF_ERROR(checkColumns(reader_, fields_, 7, "timestamp, w xyz, a xyz"));
  std::int64_t t_ns = 0;
  CANOPY_RETURN_IF_ERROR(parseTimestampNs(reader_, fields_[0], &t_ns));
  double v[6];
  CANOPY_RETURN_IF_ERROR(parseFinite(reader_, fields_, 1, 6, v));
  CANOPY_RETURN_IF_ERROR(checkIncreasing(reader_, t_ns, &last_t_ns_, &has_last_));
  sample->t_ns = t_ns;
  sample->gyro = Eigen::Vector3d(v[0], v[1], v[2]);
  sample->acc = Eigen::Vector3d(v[3], v[4], v[5]);
  return true;
}

// ---- state_groundtruth_estimate0 -----------------------------------------------------------

bool isGroundTruthStateCsv(const std::string& path) {
  Expected<CsvLineReader> reader = CsvLineReader::open(path, CsvLineReader::Separator::kComma);
  std::vector<std::string_view> fields;
  return reader.isOk() && reader.value().nextRow(&fields) && fields.size() == 17;
}

Expected<GroundTruthCsvReader> GroundTruthCsvReader::open(const std::string& path) {
  Expected<CsvLineReader> r = CsvLineReader::open(path, CsvLineReader::Separator::kComma);
  if (!r.isOk()) return r.status();
  return GroundTruthCsvReader(std::move(r).value());
}

Expected<bool> GroundTruthCsvReader::next(GroundTruthState* state) {
  if (!reader_.nextRow(&fields_)) {
    if (has_last_) return false;
    return Status(StatusCode::kParseError,
                  path() + ": no ground-truth states (the file has no data rows)");
  }
  CANOPY_RETURN_IF_ERROR(
      checkColumns(reader_, fields_, 17, "timestamp, p xyz, q wxyz, v xyz, bw xyz, ba xyz"));
  std::int64_t t_ns = 0;
  CANOPY_RETURN_IF_ERROR(parseTimestampNs(reader_, fields_[0], &t_ns));
  double v[16];
  CANOPY_RETURN_IF_ERROR(parseFinite(reader_, fields_, 1, 16, v));
  Rot3 R;
  CANOPY_RETURN_IF_ERROR(makeRotation(reader_, v[3], v[4], v[5], v[6], &R));
  CANOPY_RETURN_IF_ERROR(checkIncreasing(reader_, t_ns, &last_t_ns_, &has_last_));
  state->t_ns = t_ns;
  state->T_w_b = Pose3(R, Eigen::Vector3d(v[0], v[1], v[2]));
  state->v_w = Eigen::Vector3d(v[7], v[8], v[9]);
  state->bias_gyro = Eigen::Vector3d(v[10], v[11], v[12]);
  state->bias_acc = Eigen::Vector3d(v[13], v[14], v[15]);
  return true;
}

// ---- cam0 / cam1 ---------------------------------------------------------------------------

Expected<ImageListReader> ImageListReader::open(const std::string& csv_path) {
  Expected<CsvLineReader> r = CsvLineReader::open(csv_path, CsvLineReader::Separator::kComma);
  if (!r.isOk()) return r.status();
  std::string dir = std::filesystem::path(csv_path).parent_path().string();
  return ImageListReader(std::move(r).value(), (dir.empty() ? std::string(".") : dir) + "/data");
}

Expected<bool> ImageListReader::next(ImageEntry* entry) {
  if (!reader_.nextRow(&fields_)) return false;
  CANOPY_RETURN_IF_ERROR(checkColumns(reader_, fields_, 2, "timestamp, filename"));
  std::int64_t t_ns = 0;
  CANOPY_RETURN_IF_ERROR(parseTimestampNs(reader_, fields_[0], &t_ns));
  if (fields_[1].empty()) return reader_.error("empty file name");
  CANOPY_RETURN_IF_ERROR(checkIncreasing(reader_, t_ns, &last_t_ns_, &has_last_));
  entry->t_ns = t_ns;
  entry->filename = std::string(fields_[1]);
  entry->path = image_dir_ + "/" + entry->filename;
  return true;
}

// ---- tracks0 -------------------------------------------------------------------------------

Expected<TracksCsvReader> TracksCsvReader::open(const std::string& path) {
  Expected<CsvLineReader> r = CsvLineReader::open(path, CsvLineReader::Separator::kComma);
  if (!r.isOk()) return r.status();
  return TracksCsvReader(std::move(r).value());
}

Status TracksCsvReader::readRow() {
  has_pending_ = false;
  if (!reader_.nextRow(&fields_)) return Status::ok();
  CANOPY_RETURN_IF_ERROR(
      checkColumns(reader_, fields_, 6, "timestamp, track_id, u_left, v_left, u_right, v_right"));
  Row row;
  row.line = reader_.line();
  CANOPY_RETURN_IF_ERROR(parseTimestampNs(reader_, fields_[0], &row.t_ns));
  if (!detail::parseInt64(fields_[1], &row.obs.track_id) || row.obs.track_id < -1) {
    return reader_.error("track_id " + boundedQuote(fields_[1]) +
                         " is not a non-negative integer (or -1 for an empty frame)");
  }
  double px[4];
  for (int k = 0; k < 4; ++k) {
    if (!detail::parseDouble(fields_[2 + k], &px[k])) {
      return reader_.error("column " + std::to_string(3 + k) + ": " + boundedQuote(fields_[2 + k]) +
                           " is not a number");
    }
  }
  if (row.obs.track_id >= 0) {
    if (!std::isfinite(px[0]) || !std::isfinite(px[1])) {
      return reader_.error("track " + std::to_string(row.obs.track_id) +
                           ": the left pixel must be finite");
    }
    if (std::isnan(px[2]) != std::isnan(px[3])) {
      return reader_.error("track " + std::to_string(row.obs.track_id) +
                           ": u_right and v_right must both be numbers or both nan");
    }
    if (std::isinf(px[2]) || std::isinf(px[3])) {
      return reader_.error("track " + std::to_string(row.obs.track_id) +
                           ": the right pixel is infinite");
    }
  }
  row.obs.u_left = px[0];
  row.obs.v_left = px[1];
  row.obs.u_right = px[2];
  row.obs.v_right = px[3];
  if (started_ && row.t_ns < pending_.t_ns) {
    return reader_.error("timestamp " + std::to_string(row.t_ns) + " goes back from " +
                         std::to_string(pending_.t_ns) + " (rows must be sorted by time)");
  }
  pending_ = row;
  has_pending_ = true;
  started_ = true;
  return Status::ok();
}

Expected<bool> TracksCsvReader::next(StereoFrame* frame) {
  if (!started_) CANOPY_RETURN_IF_ERROR(readRow());
  if (!has_pending_) return false;
  frame->t_ns = pending_.t_ns;
  frame->observations.clear();
  frame_ids_.clear();
  bool empty_marker = false;
  while (has_pending_ && pending_.t_ns == frame->t_ns) {
    const auto lineError = [&](const std::string& what) {
      return Status(StatusCode::kParseError,
                    reader_.path() + ":" + std::to_string(pending_.line) + ": " + what);
    };
    if (pending_.obs.track_id == -1) {
      if (empty_marker || !frame->observations.empty()) {
        return lineError("a track_id -1 row must be the only row of its frame (t " +
                         std::to_string(frame->t_ns) + ")");
      }
      empty_marker = true;
    } else {
      if (empty_marker) {
        return lineError("frame " + std::to_string(frame->t_ns) +
                         " has a track_id -1 row and observations");
      }
      if (!frame_ids_.insert(pending_.obs.track_id).second) {
        return lineError("track " + std::to_string(pending_.obs.track_id) +
                         " appears twice in frame " + std::to_string(frame->t_ns));
      }
      frame->observations.push_back(pending_.obs);
    }
    CANOPY_RETURN_IF_ERROR(readRow());
  }
  return true;
}

// ---- sequence ------------------------------------------------------------------------------

Expected<EurocSequence> EurocSequence::open(const std::string& root) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) {
    return Status(StatusCode::kNotFound, root + ": no such folder");
  }
  const fs::path nested = fs::path(root) / "mav0";
  if (fs::is_directory(nested, ec)) return EurocSequence(nested.string());
  if (fs::path(root).filename() == "mav0" || fs::is_directory(fs::path(root) / "imu0", ec) ||
      fs::is_directory(fs::path(root) / "tracks0", ec)) {
    return EurocSequence(root);
  }
  return Status(StatusCode::kNotFound,
                root + ": neither a mav0 folder nor a folder containing one");
}

bool EurocSequence::hasSensor(const std::string& sensor) const {
  std::error_code ec;
  return std::filesystem::is_directory(sensorDir(sensor), ec);
}

Status EurocSequence::checkOutputOutsideInputs(const std::string& out_dir,
                                               const std::vector<std::string>& input_sensors,
                                               const std::string& flag) const {
  namespace fs = std::filesystem;
  std::error_code ec;
  // Resolved through symlinks and "..", so that e.g. out/../mav0/imu0 is caught too.
  const fs::path out = fs::weakly_canonical(fs::absolute(out_dir, ec), ec);
  for (const std::string& sensor : input_sensors) {
    if (!hasSensor(sensor)) continue;
    const fs::path input = fs::weakly_canonical(fs::absolute(sensorDir(sensor), ec), ec);
    // `out` is inside `input` when input's components are a prefix of out's.
    auto o = out.begin();
    auto i = input.begin();
    while (i != input.end() && o != out.end() && *i == *o) {
      ++i;
      ++o;
    }
    if (i == input.end()) {
      return Status(StatusCode::kInvalidArgument,
                    flag + " " + out_dir + " is inside the input folder " + sensorDir(sensor) +
                        ": the outputs would overwrite the inputs; choose another folder");
    }
  }
  return Status::ok();
}

Expected<ImuCsvReader> EurocSequence::openImu() const {
  return ImuCsvReader::open(sensorDir("imu0") + "/data.csv");
}

Expected<GroundTruthCsvReader> EurocSequence::openGroundTruth() const {
  return GroundTruthCsvReader::open(sensorDir("state_groundtruth_estimate0") + "/data.csv");
}

Expected<ImageListReader> EurocSequence::openImages(int camera_index) const {
  return ImageListReader::open(sensorDir("cam" + std::to_string(camera_index)) + "/data.csv");
}

Expected<TracksCsvReader> EurocSequence::openTracks() const {
  return TracksCsvReader::open(sensorDir("tracks0") + "/data.csv");
}

Expected<ImuSensorInfo> EurocSequence::imuInfo() const {
  return readImuSensorYaml(sensorDir("imu0") + "/sensor.yaml");
}

Expected<CameraSensorInfo> EurocSequence::cameraInfo(int camera_index) const {
  return readCameraSensorYaml(sensorDir("cam" + std::to_string(camera_index)) + "/sensor.yaml");
}

Expected<StereoTracksCalibration> EurocSequence::tracksCalibration() const {
  return readStereoTracksYaml(sensorDir("tracks0") + "/sensor.yaml");
}

}  // namespace canopy::datasets
