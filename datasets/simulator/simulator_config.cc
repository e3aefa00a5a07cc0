#include "datasets/simulator/simulator_config.h"

#include <cmath>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include "core/io/yaml.h"

namespace canopy::datasets {
namespace {

using io::YamlDocument;
using io::YamlNode;

Status invalid(const std::string& key, const std::string& what) {
  return Status(StatusCode::kInvalidArgument, "simulator config: " + key + " " + what);
}

// One key of a section: how to read it into the config.
struct KeyReader {
  const char* key;
  std::function<Status(const YamlDocument&, const YamlNode&, SimulatorConfig*)> read;
};

KeyReader number(const char* key, double SimulatorConfig::*field) {
  return {key, [key, field](const YamlDocument& doc, const YamlNode& section, SimulatorConfig* c) {
            Expected<double> v = doc.getDouble(section, key);
            if (!v.isOk()) return v.status();
            c->*field = *v;
            return Status::ok();
          }};
}

KeyReader integer(const char* key, int SimulatorConfig::*field) {
  return {key, [key, field](const YamlDocument& doc, const YamlNode& section, SimulatorConfig* c) {
            Expected<long long> v = doc.getInt(section, key, std::numeric_limits<int>::min(),
                                               std::numeric_limits<int>::max());
            if (!v.isOk()) return v.status();
            c->*field = static_cast<int>(*v);
            return Status::ok();
          }};
}

KeyReader vector3(const char* key, Eigen::Vector3d SimulatorConfig::*field) {
  return {key, [key, field](const YamlDocument& doc, const YamlNode& section, SimulatorConfig* c) {
            Expected<std::vector<double>> v = doc.getDoubles(section, key, 3);
            if (!v.isOk()) return v.status();
            c->*field = Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
            return Status::ok();
          }};
}

struct Section {
  const char* name;
  std::vector<KeyReader> keys;
};

std::vector<Section> sections() {
  using C = SimulatorConfig;
  std::vector<Section> s;
  s.push_back({"trajectory",
               {number("knot_spacing_s", &C::knot_spacing_s), number("max_gap_s", &C::max_gap_s)}});
  s.push_back({"imu",
               {number("rate_hz", &C::imu_rate_hz), number("gravity", &C::gravity),
                number("gyroscope_noise_density", &C::gyro_noise_density),
                number("gyroscope_random_walk", &C::gyro_random_walk),
                number("accelerometer_noise_density", &C::acc_noise_density),
                number("accelerometer_random_walk", &C::acc_random_walk),
                vector3("initial_gyro_bias", &C::initial_gyro_bias),
                vector3("initial_acc_bias", &C::initial_acc_bias)}});
  s.push_back({"camera",
               {number("rate_hz", &C::camera_rate_hz),
                {"resolution",
                 [](const YamlDocument& doc, const YamlNode& section, C* c) {
                   Expected<std::vector<double>> v = doc.getDoubles(section, "resolution", 2);
                   if (!v.isOk()) return v.status();
                   c->width = static_cast<int>((*v)[0]);
                   c->height = static_cast<int>((*v)[1]);
                   if (c->width != (*v)[0] || c->height != (*v)[1]) {
                     return doc.error(*section.find("resolution"), "must be two integers");
                   }
                   return Status::ok();
                 }},
                {"intrinsics",
                 [](const YamlDocument& doc, const YamlNode& section, C* c) {
                   Expected<std::vector<double>> v = doc.getDoubles(section, "intrinsics", 4);
                   if (!v.isOk()) return v.status();
                   c->fx = (*v)[0];
                   c->fy = (*v)[1];
                   c->cx = (*v)[2];
                   c->cy = (*v)[3];
                   return Status::ok();
                 }},
                number("baseline", &C::baseline),
                {"T_BS",
                 [](const YamlDocument& doc, const YamlNode& section, C* c) {
                   Expected<Eigen::MatrixXd> M = doc.getMatrix(section, "T_BS", 4, 4);
                   if (!M.isOk()) return M.status();
                   const Eigen::Matrix3d R = M->topLeftCorner<3, 3>();
                   if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() >
                           1e-6 ||
                       R.determinant() <= 0) {
                     return doc.error(*section.find("T_BS"), "rotation block is not a rotation");
                   }
                   c->T_b_c = Pose3(Rot3::fromApproximateMatrix(R), M->topRightCorner<3, 1>());
                   return Status::ok();
                 }},
                number("min_depth_m", &C::min_depth_m),
                number("max_depth_m", &C::max_depth_m)}});
  s.push_back(
      {"tracks",
       {number("pixel_noise_sigma", &C::pixel_noise_sigma),
        number("outlier_fraction", &C::outlier_fraction),
        number("outlier_min_px", &C::outlier_min_px), number("outlier_max_px", &C::outlier_max_px),
        integer("max_features_per_frame", &C::max_features_per_frame),
        integer("max_track_length_frames", &C::max_track_length_frames),
        number("track_loss_probability", &C::track_loss_probability),
        integer("detect_every_n_frames", &C::detect_every_n_frames)}});
  s.push_back({"landmarks",
               {number("density_per_m2", &C::landmark_density_per_m2),
                number("room_margin_m", &C::room_margin_m)}});
  return s;
}

}  // namespace

Pose3 eurocCam0TBs() {
  Eigen::Matrix4d T;
  T << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,  //
      0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,       //
      -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,   //
      0.0, 0.0, 0.0, 1.0;
  return Pose3(Rot3::fromApproximateMatrix(T.topLeftCorner<3, 3>()), T.topRightCorner<3, 1>());
}

Status SimulatorConfig::validate() const {
  if (!(knot_spacing_s >= 0.005 && knot_spacing_s <= 2.0)) {
    return invalid("trajectory/knot_spacing_s", "must be in [0.005, 2] s");
  }
  if (!(max_gap_s > 0) || !std::isfinite(max_gap_s)) {
    return invalid("trajectory/max_gap_s", "must be > 0 and finite");
  }
  if (!(imu_rate_hz > 0 && imu_rate_hz <= kMaxImuRateHz)) {
    return invalid("imu/rate_hz", "must be in (0, 10000] Hz");
  }
  const double period_ns = 1e9 / imu_rate_hz;
  if (std::abs(period_ns - std::round(period_ns)) > 1e-6 ||
      static_cast<long long>(std::round(period_ns)) % 2 != 0) {
    return invalid("imu/rate_hz", "must give an even whole number of nanoseconds per sample");
  }
  if (!(camera_rate_hz > 0) || camera_rate_hz > imu_rate_hz) {
    return invalid("camera/rate_hz", "must be in (0, imu rate]");
  }
  const double ratio = imu_rate_hz / camera_rate_hz;
  if (std::abs(ratio - std::round(ratio)) > 1e-9) {
    return invalid("camera/rate_hz", "must divide the IMU rate");
  }
  if (!(gravity >= 0 && gravity <= 100)) return invalid("imu/gravity", "must be in [0, 100]");
  for (double v : {gyro_noise_density, gyro_random_walk, acc_noise_density, acc_random_walk}) {
    if (!(v >= 0) || !std::isfinite(v)) {
      return invalid("imu noise densities and random walks", "must be >= 0 and finite");
    }
  }
  if (!initial_gyro_bias.allFinite() || !initial_acc_bias.allFinite()) {
    return invalid("imu initial biases", "must be finite");
  }
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide) {
    return invalid("camera/resolution", "must be in [1, 16384]");
  }
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy) || !std::isfinite(cx) ||
      !std::isfinite(cy)) {
    return invalid("camera/intrinsics", "need fx, fy > 0 and finite cx, cy");
  }
  if (!(baseline > 0) || !std::isfinite(baseline)) {
    return invalid("camera/baseline", "must be > 0 and finite");
  }
  if (!(min_depth_m > 0) || !(max_depth_m > min_depth_m) || !std::isfinite(max_depth_m)) {
    return invalid("camera/min_depth_m, max_depth_m", "need 0 < min < max, finite");
  }
  if (!T_b_c.matrix().allFinite()) return invalid("camera/T_BS", "must be finite");
  if (!(pixel_noise_sigma >= 0) || !std::isfinite(pixel_noise_sigma)) {
    return invalid("tracks/pixel_noise_sigma", "must be >= 0 and finite");
  }
  if (!(outlier_fraction >= 0 && outlier_fraction <= 1)) {
    return invalid("tracks/outlier_fraction", "must be in [0, 1]");
  }
  if (!(outlier_min_px >= 0) || !(outlier_max_px >= outlier_min_px) ||
      !std::isfinite(outlier_max_px)) {
    return invalid("tracks/outlier_min_px, outlier_max_px", "need 0 <= min <= max, finite");
  }
  if (max_features_per_frame < 0 || max_features_per_frame > kMaxFeaturesPerFrame) {
    return invalid("tracks/max_features_per_frame", "must be in [0, 100000]");
  }
  if (max_track_length_frames < 0) {
    return invalid("tracks/max_track_length_frames", "must be >= 0");
  }
  if (!(track_loss_probability >= 0 && track_loss_probability < 1)) {
    return invalid("tracks/track_loss_probability", "must be in [0, 1)");
  }
  if (detect_every_n_frames < 1) return invalid("tracks/detect_every_n_frames", "must be >= 1");
  if (!(landmark_density_per_m2 > 0) || !std::isfinite(landmark_density_per_m2)) {
    return invalid("landmarks/density_per_m2", "must be > 0 and finite");
  }
  if (!(room_margin_m > 0 && room_margin_m <= kMaxRoomMarginM)) {
    return invalid("landmarks/room_margin_m", "must be in (0, 1000] m");
  }
  return Status::ok();
}

Expected<SimulatorConfig> loadSimulatorConfig(const std::string& path) {
  Expected<YamlDocument> loaded = YamlDocument::load(path);
  if (!loaded.isOk()) return loaded.status();
  const YamlDocument& doc = *loaded;
  SimulatorConfig config;
  const std::vector<Section> known = sections();
  if (!doc.root().isMap()) {
    if (doc.root().kind() == YamlNode::Kind::kNull) return config;  // an empty file
    return doc.error(doc.root(), "the config must be a map of sections");
  }
  for (const auto& [name, node] : doc.root().entries()) {
    const Section* section = nullptr;
    for (const Section& s : known) {
      if (name == s.name) section = &s;
    }
    if (section == nullptr) {
      return doc.error(node, "unknown section (known: trajectory, imu, camera, tracks, landmarks)");
    }
    if (!node.isMap()) return doc.error(node, "must be a map");
    for (const auto& [key, value] : node.entries()) {
      const KeyReader* reader = nullptr;
      for (const KeyReader& k : section->keys) {
        if (key == k.key) reader = &k;
      }
      if (reader == nullptr) return doc.error(value, "unknown key");
      CANOPY_RETURN_IF_ERROR(reader->read(doc, node, &config));
    }
  }
  const Status valid = config.validate();
  if (!valid.isOk()) return Status(valid.code(), path + ": " + valid.message());
  return config;
}

}  // namespace canopy::datasets
