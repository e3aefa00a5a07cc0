// ImuParams loaders on small yaml files written by the test: EuRoC sensor.yaml (with its
// %YAML:1.0 line) and Kalibr imu.yaml, and their errors for missing, non-positive and
// unsupported values, which must name the file and the key.
#include "vio/imu/imu_params.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

namespace canopy::vio {
namespace {

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "canopy_imu_params_" + name;
  std::ofstream(path) << text;
  return path;
}

constexpr const char* kEuroc = R"(%YAML:1.0
sensor_type: imu
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 200
gyroscope_noise_density: 1.6968e-04
gyroscope_random_walk: 1.9393e-05
accelerometer_noise_density: 2.0000e-3
accelerometer_random_walk: 3.0000e-3
n_gravity: [0.0, 0.0, -9.80]
imu_integration_sigma: 1.0e-8
imu_bias_init_sigma: 1e-3
)";

constexpr const char* kKalibr = R"(%YAML:1.0
imu0:
  T_i_b:
    - [0.0, -1.0, 0.0, 0.0]
    - [1.0, 0.0, 0.0, 0.0]
    - [0.0, 0.0, 1.0, 0.0]
    - [0.0, 0.0, 0.0, 1.0]
  accelerometer_noise_density: 2.0e-3
  accelerometer_random_walk: 3.0e-3
  gyroscope_noise_density: 1.7e-4
  gyroscope_random_walk: 2.0e-5
  update_rate: 400.0
  Tw:
    - [1.0, 0.0, 0.0]
    - [0.0, 1.0, 0.0]
    - [0.0, 0.0, 1.0]
  Tg:
    - [0.0, 0.0, 0.0]
    - [0.0, 0.0, 0.0]
    - [0.0, 0.0, 0.0]
)";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return text.replace(pos, from.size(), to);
}

bool contains(const Status& st, const std::string& part) {
  return st.toString().find(part) != std::string::npos;
}

TEST(ImuParams, LoadsEurocSensorYaml) {
  const Expected<ImuParams> p = ImuParams::fromEurocYaml(writeTemp("euroc.yaml", kEuroc));
  ASSERT_TRUE(p.isOk()) << p.status().toString();
  EXPECT_DOUBLE_EQ(p->gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(p->gyro_random_walk, 1.9393e-05);
  EXPECT_DOUBLE_EQ(p->accel_noise_density, 2.0e-3);
  EXPECT_DOUBLE_EQ(p->accel_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(p->rate_hz, 200.0);
  EXPECT_DOUBLE_EQ(p->integration_sigma, 1e-8);
  EXPECT_DOUBLE_EQ(p->initial_gyro_bias_sigma, 1e-3);
  EXPECT_EQ(p->gravity_w, Eigen::Vector3d(0, 0, -9.80));
  EXPECT_TRUE(p->validate().isOk());
}

TEST(ImuParams, LoadsKalibrImuYamlAndInvertsT_i_b) {
  const Expected<ImuParams> p = ImuParams::fromKalibrYaml(writeTemp("kalibr.yaml", kKalibr));
  ASSERT_TRUE(p.isOk()) << p.status().toString();
  EXPECT_DOUBLE_EQ(p->gyro_noise_density, 1.7e-4);
  EXPECT_DOUBLE_EQ(p->rate_hz, 400.0);
  // T_i_b maps body to IMU; T_b_s is its inverse.
  Eigen::Matrix3d R_i_b;
  R_i_b << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_TRUE(p->T_b_s.rotation().isApprox(Rot3(Eigen::Matrix3d(R_i_b.transpose())), 1e-15));
}

TEST(ImuParams, MissingOrNonPositiveValuesNameFileAndKey) {
  const std::string missing =
      writeTemp("missing.yaml", replaced(kEuroc, "gyroscope_random_walk: 1.9393e-05\n", ""));
  Expected<ImuParams> p = ImuParams::fromEurocYaml(missing);
  ASSERT_FALSE(p.isOk());
  EXPECT_EQ(p.status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(p.status(), "gyroscope_random_walk")) << p.status().toString();
  EXPECT_TRUE(contains(p.status(), "missing.yaml")) << p.status().toString();

  for (const char* bad : {"-2.0e-3", "0.0", "abc"}) {
    const std::string path =
        writeTemp("bad.yaml", replaced(kEuroc, "accelerometer_noise_density: 2.0000e-3",
                                       std::string("accelerometer_noise_density: ") + bad));
    p = ImuParams::fromEurocYaml(path);
    ASSERT_FALSE(p.isOk()) << bad;
    EXPECT_TRUE(contains(p.status(), "accelerometer_noise_density")) << p.status().toString();
    EXPECT_TRUE(contains(p.status(), "bad.yaml")) << p.status().toString();
  }
  p = ImuParams::fromKalibrYaml(writeTemp(
      "kalibr_bad.yaml",
      replaced(kKalibr, "gyroscope_noise_density: 1.7e-4", "gyroscope_noise_density: -1")));
  ASSERT_FALSE(p.isOk());
  EXPECT_TRUE(contains(p.status(), "gyroscope_noise_density")) << p.status().toString();

  EXPECT_EQ(ImuParams::fromEurocYaml(::testing::TempDir() + "no_such_file.yaml").status().code(),
            StatusCode::kIoError);
}

TEST(ImuParams, UnsupportedCalibrationIsRejected) {
  // A lever arm in T_BS.
  Expected<ImuParams> p = ImuParams::fromEurocYaml(writeTemp(
      "lever.yaml", replaced(kEuroc, "data: [1.0, 0.0, 0.0, 0.0,", "data: [1.0, 0.0, 0.0, 0.1,")));
  ASSERT_FALSE(p.isOk());
  EXPECT_TRUE(contains(p.status(), "lever arm")) << p.status().toString();
  // A non-identity gyro intrinsic matrix.
  p = ImuParams::fromKalibrYaml(writeTemp(
      "tw.yaml",
      replaced(kKalibr, "    - [1.0, 0.0, 0.0]\n    - [0.0, 1.0, 0.0]\n    - [0.0, 0.0, 1.0]\n  Tg",
               "    - [1.01, 0.0, 0.0]\n    - [0.0, 1.0, 0.0]\n    - [0.0, 0.0, 1.0]\n  Tg")));
  ASSERT_FALSE(p.isOk());
  EXPECT_TRUE(contains(p.status(), "Tw")) << p.status().toString();
  EXPECT_TRUE(contains(p.status(), "intrinsic")) << p.status().toString();
}

TEST(ImuParams, ValidateNamesTheField) {
  ImuParams p = ImuParams::euroc();
  EXPECT_TRUE(p.validate().isOk());
  p.gyro_random_walk = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(contains(p.validate(), "gyro_random_walk"));
  p = ImuParams::euroc();
  p.integration_sigma = -1.0;
  EXPECT_TRUE(contains(p.validate(), "integration_sigma"));
}

}  // namespace
}  // namespace canopy::vio
