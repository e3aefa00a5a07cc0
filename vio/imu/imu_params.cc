#include "vio/imu/imu_params.h"

#include <cmath>
#include <sstream>

#include "core/io/yaml.h"

namespace canopy::vio {
namespace {

bool isPositiveFinite(double x) { return std::isfinite(x) && x > 0.0; }

std::string str(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

// A required value that must be positive and finite.
Status readPositive(const io::YamlDocument& doc, const io::YamlNode& map, const char* key,
                    double* out) {
  Expected<double> value = doc.getDouble(map, key);
  if (!value.isOk()) return value.status();
  if (!isPositiveFinite(*value)) {
    return doc.error(*map.find(key), "must be positive and finite, got " + str(*value));
  }
  *out = *value;
  return Status::ok();
}

// An optional value that, when present, must be positive and finite.
Status readOptionalPositive(const io::YamlDocument& doc, const io::YamlNode& map, const char* key,
                            double* out) {
  if (map.find(key) == nullptr) return Status::ok();
  return readPositive(doc, map, key, out);
}

Status readNoise(const io::YamlDocument& doc, const io::YamlNode& map, ImuParams* p) {
  CANOPY_RETURN_IF_ERROR(readPositive(doc, map, "gyroscope_noise_density", &p->gyro_noise_density));
  CANOPY_RETURN_IF_ERROR(readPositive(doc, map, "gyroscope_random_walk", &p->gyro_random_walk));
  CANOPY_RETURN_IF_ERROR(
      readPositive(doc, map, "accelerometer_noise_density", &p->accel_noise_density));
  CANOPY_RETURN_IF_ERROR(
      readPositive(doc, map, "accelerometer_random_walk", &p->accel_random_walk));
  return Status::ok();
}

// A 4x4 rigid transform: orthonormal rotation block, last row (0 0 0 1).
Status readTransform(const io::YamlDocument& doc, const io::YamlNode& map, const char* key,
                     Pose3* out) {
  Expected<Eigen::MatrixXd> M = doc.getMatrix(map, key, 4, 4);
  if (!M.isOk()) return M.status();
  const Eigen::Matrix4d T = *M;
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const bool orthonormal =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 && R.determinant() > 0.0;
  const bool last_row = (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() == 0.0;
  if (!orthonormal || !last_row) {
    return doc.error(*map.find(key),
                     "is not a rigid transform (rotation block must be "
                     "orthonormal with det +1, last row 0 0 0 1)");
  }
  *out = Pose3(Rot3::fromApproximateMatrix(R), T.topRightCorner<3, 1>());
  return Status::ok();
}

// OpenVINS's intrinsic IMU matrices: accepted only at their no-op values.
Status checkIntrinsic(const io::YamlDocument& doc, const io::YamlNode& map, const char* key,
                      const Eigen::Matrix3d& expected) {
  if (map.find(key) == nullptr) return Status::ok();
  Expected<Eigen::MatrixXd> M = doc.getMatrix(map, key, 3, 3);
  if (!M.isOk()) return M.status();
  if ((*M - expected).cwiseAbs().maxCoeff() > 1e-12) {
    return doc.error(*map.find(key),
                     "IMU intrinsic calibration is not supported (must be the no-op value)");
  }
  return Status::ok();
}

}  // namespace

ImuParams ImuParams::euroc() {
  ImuParams p;
  p.gyro_noise_density = 1.6968e-04;
  p.gyro_random_walk = 1.9393e-05;
  p.accel_noise_density = 2.0e-3;
  p.accel_random_walk = 3.0e-3;
  p.rate_hz = 200.0;
  return p;
}

Status ImuParams::validate() const {
  const auto bad = [](const char* field, double value) {
    return Status(StatusCode::kInvalidArgument, std::string("ImuParams: ") + field + " = " +
                                                    str(value) + " must be positive and finite");
  };
  if (!isPositiveFinite(gyro_noise_density)) return bad("gyro_noise_density", gyro_noise_density);
  if (!isPositiveFinite(accel_noise_density)) {
    return bad("accel_noise_density", accel_noise_density);
  }
  if (!isPositiveFinite(gyro_random_walk)) return bad("gyro_random_walk", gyro_random_walk);
  if (!isPositiveFinite(accel_random_walk)) return bad("accel_random_walk", accel_random_walk);
  if (!isPositiveFinite(initial_accel_bias_sigma)) {
    return bad("initial_accel_bias_sigma", initial_accel_bias_sigma);
  }
  if (!isPositiveFinite(initial_gyro_bias_sigma)) {
    return bad("initial_gyro_bias_sigma", initial_gyro_bias_sigma);
  }
  if (!std::isfinite(integration_sigma) || integration_sigma < 0.0) {
    return Status(StatusCode::kInvalidArgument,
                  "ImuParams: integration_sigma = " + str(integration_sigma) +
                      " must be finite and non-negative");
  }
  if (!gravity_w.allFinite()) {
    return Status(StatusCode::kInvalidArgument, "ImuParams: gravity_w is not finite");
  }
  if (!T_b_s.translation().isZero(0.0) || !T_b_s.rotation().matrix().allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "ImuParams: T_b_s has a translation (" + str(T_b_s.translation().norm()) +
                      " m): lever arms are not supported, express the state in the IMU frame");
  }
  return Status::ok();
}

Expected<ImuParams> ImuParams::fromEurocYaml(const std::string& path) {
  Expected<io::YamlDocument> loaded = io::YamlDocument::load(path);
  if (!loaded.isOk()) return loaded.status();
  const io::YamlDocument& doc = *loaded;
  const io::YamlNode& root = doc.root();
  if (!root.isMap()) return doc.error(root, "an IMU sensor.yaml must be a map");
  ImuParams p;
  CANOPY_RETURN_IF_ERROR(readNoise(doc, root, &p));
  if (root.find("T_BS") != nullptr) {
    CANOPY_RETURN_IF_ERROR(readTransform(doc, root, "T_BS", &p.T_b_s));
  }
  CANOPY_RETURN_IF_ERROR(readOptionalPositive(doc, root, "rate_hz", &p.rate_hz));
  CANOPY_RETURN_IF_ERROR(
      readOptionalPositive(doc, root, "imu_bias_init_sigma", &p.initial_accel_bias_sigma));
  if (root.find("imu_bias_init_sigma") != nullptr) {
    p.initial_gyro_bias_sigma = p.initial_accel_bias_sigma;
  }
  if (root.find("imu_integration_sigma") != nullptr) {
    Expected<double> s = doc.getDouble(root, "imu_integration_sigma");
    if (!s.isOk()) return s.status();
    if (!std::isfinite(*s) || *s < 0.0) {
      return doc.error(*root.find("imu_integration_sigma"), "must be non-negative, got " + str(*s));
    }
    p.integration_sigma = *s;
  }
  if (root.find("n_gravity") != nullptr) {
    Expected<std::vector<double>> g = doc.getDoubles(root, "n_gravity", 3);
    if (!g.isOk()) return g.status();
    p.gravity_w = Eigen::Vector3d((*g)[0], (*g)[1], (*g)[2]);
    if (!p.gravity_w.allFinite()) return doc.error(*root.find("n_gravity"), "is not finite");
  }
  const Status st = p.validate();
  if (!st.isOk()) return Status(st.code(), path + ": " + st.message());
  return p;
}

Expected<ImuParams> ImuParams::fromKalibrYaml(const std::string& path,
                                              const std::string& imu_name) {
  Expected<io::YamlDocument> loaded = io::YamlDocument::load(path);
  if (!loaded.isOk()) return loaded.status();
  const io::YamlDocument& doc = *loaded;
  const io::YamlNode* imu = doc.root().find(imu_name);
  if (imu == nullptr) {
    return doc.error(doc.root(), "has no IMU named '" + imu_name + "'", StatusCode::kNotFound);
  }
  if (!imu->isMap()) return doc.error(*imu, "must be a map");
  ImuParams p;
  CANOPY_RETURN_IF_ERROR(readNoise(doc, *imu, &p));
  if (imu->find("T_i_b") != nullptr) {
    Pose3 T_i_b;  // body -> IMU (Kalibr)
    CANOPY_RETURN_IF_ERROR(readTransform(doc, *imu, "T_i_b", &T_i_b));
    p.T_b_s = T_i_b.inverse();
  }
  CANOPY_RETURN_IF_ERROR(readOptionalPositive(doc, *imu, "update_rate", &p.rate_hz));
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  CANOPY_RETURN_IF_ERROR(checkIntrinsic(doc, *imu, "Tw", I));
  CANOPY_RETURN_IF_ERROR(checkIntrinsic(doc, *imu, "Ta", I));
  CANOPY_RETURN_IF_ERROR(checkIntrinsic(doc, *imu, "R_IMUtoGYRO", I));
  CANOPY_RETURN_IF_ERROR(checkIntrinsic(doc, *imu, "R_IMUtoACC", I));
  CANOPY_RETURN_IF_ERROR(checkIntrinsic(doc, *imu, "Tg", Eigen::Matrix3d::Zero()));
  const Status st = p.validate();
  if (!st.isOk()) return Status(st.code(), path + ": " + st.message());
  return p;
}

}  // namespace canopy::vio
