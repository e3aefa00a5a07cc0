#include "datasets/euroc/sensor_yaml.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string_view>

#include "core/common/quote.h"
#include "datasets/euroc/csv.h"

namespace canopy::datasets {
namespace {

using io::YamlDocument;

#define SENSOR_YAML_ASSIGN_OR_RETURN(lhs, expr)       \
  do {                                                \
    auto canopy_e_ = (expr);                          \
    if (!canopy_e_.isOk()) return canopy_e_.status(); \
    lhs = std::move(canopy_e_).value();               \
  } while (false)

Status requirePositive(const YamlDocument& doc, std::string_view key, double value) {
  if (value > 0.0) return Status::ok();
  const io::YamlNode* node = doc.root().find(key);
  return doc.error(node ? *node : doc.root(), "must be > 0");
}

Status requireNonNegative(const YamlDocument& doc, std::string_view key, double value) {
  if (value >= 0.0) return Status::ok();
  const io::YamlNode* node = doc.root().find(key);
  return doc.error(node ? *node : doc.root(), "must be >= 0");
}

// An unknown key is an error naming its line: a misspelt key (e.g. "gyroscope_noise_densty")
// would otherwise leave the value it was meant to set missing or at another file's value.
Status requireKnownKeys(const YamlDocument& doc, std::initializer_list<std::string_view> known) {
  if (!doc.root().isMap()) return doc.error(doc.root(), "a sensor.yaml must be a map of keys");
  for (const auto& [key, node] : doc.root().entries()) {
    if (std::find(known.begin(), known.end(), key) == known.end()) {
      return doc.error(node, "unknown key");
    }
  }
  return Status::ok();
}

std::string quoteComment(const std::string& comment) {
  // One double-quoted line (so '#' and ':' are text): newlines become spaces and double
  // quotes single quotes (the reader has no escape sequences).
  std::string out = "\"";
  for (char c : comment) {
    out.push_back(c == '\n' || c == '\r' ? ' ' : c == '"' ? '\'' : c);
  }
  out.push_back('"');
  return out;
}

void appendNumber(std::string* out, double v) { detail::appendDouble(out, v); }

void appendTbs(std::string* out, const Pose3& T) {
  const Eigen::Matrix4d M = T.matrix();
  out->append("T_BS:\n  cols: 4\n  rows: 4\n  data: [");
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      appendNumber(out, M(r, c));
      if (c < 3) out->append(", ");
    }
    if (r < 3) out->append(",\n         ");
  }
  out->append("]\n");
}

// `resolution: [w, h]`, two whole numbers of pixels. The range is checked before the
// conversion to int, which is undefined for a value out of int's range or NaN.
Status readResolution(const YamlDocument& doc, int* width, int* height) {
  constexpr double kMaxPixels = 1 << 20;
  Expected<std::vector<double>> resolution = doc.getDoubles(doc.root(), "resolution", 2);
  if (!resolution.isOk()) return resolution.status();
  for (const double v : *resolution) {
    if (!(v >= 1 && v <= kMaxPixels) || v != std::floor(v)) {
      return doc.error(*doc.root().find("resolution"),
                       "must be two whole numbers of pixels in [1, 1048576]");
    }
  }
  *width = static_cast<int>((*resolution)[0]);
  *height = static_cast<int>((*resolution)[1]);
  return Status::ok();
}

Expected<std::string> stringOr(const YamlDocument& doc, std::string_view key) {
  if (doc.root().find(key) == nullptr) return std::string();
  return doc.getString(doc.root(), key);
}

}  // namespace

Expected<Pose3> readTbs(const YamlDocument& doc) {
  Expected<Eigen::MatrixXd> M = doc.getMatrix(doc.root(), "T_BS", 4, 4);
  if (!M.isOk()) return M.status();
  const Eigen::Matrix4d T = *M;
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const io::YamlNode* node = doc.root().find("T_BS");
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(orth <= 1e-6) || !(R.determinant() > 0)) {
    return doc.error(*node,
                     "rotation block is not a rotation (|RᵀR - I| = " + std::to_string(orth) + ")");
  }
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-12) {
    return doc.error(*node, "last row must be 0 0 0 1");
  }
  return Pose3(Rot3::fromApproximateMatrix(R), T.topRightCorner<3, 1>());
}

Expected<ImuSensorInfo> readImuSensorYaml(const std::string& path) {
  Expected<YamlDocument> loaded = YamlDocument::load(path);
  if (!loaded.isOk()) return loaded.status();
  const YamlDocument& doc = *loaded;
  CANOPY_RETURN_IF_ERROR(requireKnownKeys(
      doc, {"sensor_type", "comment", "T_BS", "rate_hz", "gyroscope_noise_density",
            "gyroscope_random_walk", "accelerometer_noise_density", "accelerometer_random_walk"}));
  ImuSensorInfo info;
  SENSOR_YAML_ASSIGN_OR_RETURN(info.T_b_s, readTbs(doc));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.rate_hz, doc.getDouble("rate_hz"));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.gyro_noise_density, doc.getDouble("gyroscope_noise_density"));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.gyro_random_walk, doc.getDouble("gyroscope_random_walk"));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.acc_noise_density,
                               doc.getDouble("accelerometer_noise_density"));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.acc_random_walk, doc.getDouble("accelerometer_random_walk"));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.comment, stringOr(doc, "comment"));
  CANOPY_RETURN_IF_ERROR(requirePositive(doc, "rate_hz", info.rate_hz));
  CANOPY_RETURN_IF_ERROR(requirePositive(doc, "gyroscope_noise_density", info.gyro_noise_density));
  CANOPY_RETURN_IF_ERROR(
      requirePositive(doc, "accelerometer_noise_density", info.acc_noise_density));
  // A zero random walk would claim a bias that never changes: the bias factor's information
  // would be infinite.
  CANOPY_RETURN_IF_ERROR(requirePositive(doc, "gyroscope_random_walk", info.gyro_random_walk));
  CANOPY_RETURN_IF_ERROR(requirePositive(doc, "accelerometer_random_walk", info.acc_random_walk));
  return info;
}

Status writeImuSensorYaml(const ImuSensorInfo& info, const std::string& path) {
  std::string out = "%YAML:1.0\nsensor_type: imu\ncomment: " + quoteComment(info.comment) +
                    "\n\n# Sensor extrinsics wrt. the body-frame.\n";
  appendTbs(&out, info.T_b_s);
  out.append("rate_hz: ");
  appendNumber(&out, info.rate_hz);
  out.append("\n\n# inertial sensor noise model parameters (static)\n");
  const auto line = [&out](const char* key, double v, const char* unit) {
    out.append(key).append(": ");
    appendNumber(&out, v);
    out.append("  # ").append(unit).append("\n");
  };
  line("gyroscope_noise_density", info.gyro_noise_density, "[ rad / s / sqrt(Hz) ]");
  line("gyroscope_random_walk", info.gyro_random_walk, "[ rad / s^2 / sqrt(Hz) ]");
  line("accelerometer_noise_density", info.acc_noise_density, "[ m / s^2 / sqrt(Hz) ]");
  line("accelerometer_random_walk", info.acc_random_walk, "[ m / s^3 / sqrt(Hz) ]");
  return detail::writeTextFile(path, out);
}

Expected<CameraSensorInfo> readCameraSensorYaml(const std::string& path) {
  Expected<YamlDocument> loaded = YamlDocument::load(path);
  if (!loaded.isOk()) return loaded.status();
  const YamlDocument& doc = *loaded;
  CANOPY_RETURN_IF_ERROR(requireKnownKeys(
      doc, {"sensor_type", "comment", "T_BS", "rate_hz", "resolution", "camera_model", "intrinsics",
            "distortion_model", "distortion_coefficients"}));
  CameraSensorInfo info;
  SENSOR_YAML_ASSIGN_OR_RETURN(info.T_b_c, readTbs(doc));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.rate_hz, doc.getDouble("rate_hz"));
  CANOPY_RETURN_IF_ERROR(requirePositive(doc, "rate_hz", info.rate_hz));
  CANOPY_RETURN_IF_ERROR(readResolution(doc, &info.width, &info.height));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.camera_model, doc.getString(doc.root(), "camera_model"));
  std::vector<double> intrinsics;
  SENSOR_YAML_ASSIGN_OR_RETURN(intrinsics, doc.getDoubles(doc.root(), "intrinsics", 4));
  info.intrinsics = Eigen::Vector4d(intrinsics[0], intrinsics[1], intrinsics[2], intrinsics[3]);
  SENSOR_YAML_ASSIGN_OR_RETURN(info.distortion_model,
                               doc.getString(doc.root(), "distortion_model"));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.distortion_coefficients,
                               doc.getDoubles(doc.root(), "distortion_coefficients"));
  SENSOR_YAML_ASSIGN_OR_RETURN(info.comment, stringOr(doc, "comment"));
  return info;
}

Status writeCameraSensorYaml(const CameraSensorInfo& info, const std::string& path) {
  std::string out = "%YAML:1.0\nsensor_type: camera\ncomment: " + quoteComment(info.comment) +
                    "\n\n# Sensor extrinsics wrt. the body-frame.\n";
  appendTbs(&out, info.T_b_c);
  out.append("\n# Camera specific definitions.\nrate_hz: ");
  appendNumber(&out, info.rate_hz);
  out.append("\nresolution: [" + std::to_string(info.width) + ", " + std::to_string(info.height) +
             "]\ncamera_model: " + info.camera_model + "\nintrinsics: [");
  for (int i = 0; i < 4; ++i) {
    appendNumber(&out, info.intrinsics[i]);
    out.append(i < 3 ? ", " : "]  # fu, fv, cu, cv\n");
  }
  out.append("distortion_model: " + info.distortion_model + "\ndistortion_coefficients: [");
  for (std::size_t i = 0; i < info.distortion_coefficients.size(); ++i) {
    if (i > 0) out.append(", ");
    appendNumber(&out, info.distortion_coefficients[i]);
  }
  out.append("]\n");
  return detail::writeTextFile(path, out);
}

Expected<StereoTracksCalibration> readStereoTracksYaml(const std::string& path) {
  Expected<YamlDocument> loaded = YamlDocument::load(path);
  if (!loaded.isOk()) return loaded.status();
  const YamlDocument& doc = *loaded;
  CANOPY_RETURN_IF_ERROR(
      requireKnownKeys(doc, {"sensor_type", "comment", "T_BS", "rate_hz", "resolution",
                             "intrinsics", "baseline", "pixel_noise_sigma"}));
  std::string sensor_type;
  SENSOR_YAML_ASSIGN_OR_RETURN(sensor_type, doc.getString(doc.root(), "sensor_type"));
  if (sensor_type != "stereo_tracks") {
    return doc.error(*doc.root().find("sensor_type"),
                     "is " + boundedQuote(sensor_type) + ", expected 'stereo_tracks'");
  }
  StereoTracksCalibration calib;
  SENSOR_YAML_ASSIGN_OR_RETURN(calib.T_b_c, readTbs(doc));
  SENSOR_YAML_ASSIGN_OR_RETURN(calib.rate_hz, doc.getDouble("rate_hz"));
  CANOPY_RETURN_IF_ERROR(requirePositive(doc, "rate_hz", calib.rate_hz));
  CANOPY_RETURN_IF_ERROR(readResolution(doc, &calib.width, &calib.height));
  std::vector<double> k;
  SENSOR_YAML_ASSIGN_OR_RETURN(k, doc.getDoubles(doc.root(), "intrinsics", 4));
  calib.fx = k[0];
  calib.fy = k[1];
  calib.cx = k[2];
  calib.cy = k[3];
  if (!(calib.fx > 0) || !(calib.fy > 0)) {
    return doc.error(*doc.root().find("intrinsics"), "fx and fy must be > 0");
  }
  SENSOR_YAML_ASSIGN_OR_RETURN(calib.baseline, doc.getDouble("baseline"));
  CANOPY_RETURN_IF_ERROR(requirePositive(doc, "baseline", calib.baseline));
  if (doc.root().find("pixel_noise_sigma") != nullptr) {
    double sigma = 0.0;
    SENSOR_YAML_ASSIGN_OR_RETURN(sigma, doc.getDouble("pixel_noise_sigma"));
    CANOPY_RETURN_IF_ERROR(requireNonNegative(doc, "pixel_noise_sigma", sigma));
    calib.pixel_noise_sigma = sigma;
  }
  SENSOR_YAML_ASSIGN_OR_RETURN(calib.comment, stringOr(doc, "comment"));
  return calib;
}

Status writeStereoTracksYaml(const StereoTracksCalibration& calib, const std::string& path) {
  std::string out =
      "%YAML:1.0\nsensor_type: stereo_tracks\ncomment: " + quoteComment(calib.comment) +
      "\n\n# body (IMU) frame <- rectified left camera frame, p_B = T_BS * p_C\n";
  appendTbs(&out, calib.T_b_c);
  out.append("rate_hz: ");
  appendNumber(&out, calib.rate_hz);
  out.append("\nresolution: [" + std::to_string(calib.width) + ", " + std::to_string(calib.height) +
             "]\nintrinsics: [");
  appendNumber(&out, calib.fx);
  out.append(", ");
  appendNumber(&out, calib.fy);
  out.append(", ");
  appendNumber(&out, calib.cx);
  out.append(", ");
  appendNumber(&out, calib.cy);
  out.append("]  # rectified pinhole fx, fy, cx, cy, both cameras\nbaseline: ");
  appendNumber(&out, calib.baseline);
  out.append("  # metres, right camera at +x of the left in the camera frame\n");
  if (calib.pixel_noise_sigma) {
    out.append("pixel_noise_sigma: ");
    appendNumber(&out, *calib.pixel_noise_sigma);
    out.append("  # px\n");
  }
  return detail::writeTextFile(path, out);
}

Status writeGroundTruthSensorYaml(const std::string& comment, const std::string& path) {
  std::string out =
      "%YAML:1.0\nsensor_type: visual-inertial\ncomment: " + quoteComment(comment) + "\n\n";
  appendTbs(&out, Pose3());
  return detail::writeTextFile(path, out);
}

}  // namespace canopy::datasets
