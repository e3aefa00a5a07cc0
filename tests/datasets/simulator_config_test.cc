// Simulator config: config/simulator/euroc_like.yaml is the built-in default, partial files
// keep the defaults, unknown keys and bad values are errors naming file and key.
#include "datasets/simulator/simulator_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#ifndef CANOPY_CONFIG_DIR
#error "CANOPY_CONFIG_DIR must name the repository's config/ folder"
#endif

namespace canopy::datasets {
namespace {

std::string writeConfig(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(SimulatorConfig, EurocLikeFileEqualsTheDefaults) {
  Expected<SimulatorConfig> c =
      loadSimulatorConfig(std::string(CANOPY_CONFIG_DIR) + "/simulator/euroc_like.yaml");
  ASSERT_TRUE(c.isOk()) << c.status().toString();
  const SimulatorConfig d;
  EXPECT_EQ(c->knot_spacing_s, d.knot_spacing_s);
  EXPECT_EQ(c->max_gap_s, d.max_gap_s);
  EXPECT_EQ(c->imu_rate_hz, d.imu_rate_hz);
  EXPECT_EQ(c->gravity, d.gravity);
  EXPECT_EQ(c->gyro_noise_density, d.gyro_noise_density);
  EXPECT_EQ(c->gyro_random_walk, d.gyro_random_walk);
  EXPECT_EQ(c->acc_noise_density, d.acc_noise_density);
  EXPECT_EQ(c->acc_random_walk, d.acc_random_walk);
  EXPECT_EQ(c->initial_gyro_bias, d.initial_gyro_bias);
  EXPECT_EQ(c->initial_acc_bias, d.initial_acc_bias);
  EXPECT_EQ(c->camera_rate_hz, d.camera_rate_hz);
  EXPECT_EQ(c->width, d.width);
  EXPECT_EQ(c->height, d.height);
  EXPECT_EQ(c->fx, d.fx);
  EXPECT_EQ(c->fy, d.fy);
  EXPECT_EQ(c->cx, d.cx);
  EXPECT_EQ(c->cy, d.cy);
  EXPECT_EQ(c->baseline, d.baseline);
  EXPECT_TRUE(c->T_b_c.isApprox(d.T_b_c, 1e-15));
  EXPECT_EQ(c->min_depth_m, d.min_depth_m);
  EXPECT_EQ(c->max_depth_m, d.max_depth_m);
  EXPECT_EQ(c->pixel_noise_sigma, d.pixel_noise_sigma);
  EXPECT_EQ(c->outlier_fraction, d.outlier_fraction);
  EXPECT_EQ(c->outlier_min_px, d.outlier_min_px);
  EXPECT_EQ(c->outlier_max_px, d.outlier_max_px);
  EXPECT_EQ(c->max_features_per_frame, d.max_features_per_frame);
  EXPECT_EQ(c->max_track_length_frames, d.max_track_length_frames);
  EXPECT_EQ(c->track_loss_probability, d.track_loss_probability);
  EXPECT_EQ(c->detect_every_n_frames, d.detect_every_n_frames);
  EXPECT_EQ(c->landmark_density_per_m2, d.landmark_density_per_m2);
  EXPECT_EQ(c->room_margin_m, d.room_margin_m);
}

TEST(SimulatorConfig, PartialFileKeepsDefaults) {
  Expected<SimulatorConfig> c = loadSimulatorConfig(
      writeConfig("partial.yaml",
                  "tracks:\n  pixel_noise_sigma: 0.5\n  max_features_per_frame: 80\n"
                  "imu:\n  initial_acc_bias: [0.1, 0.2, 0.3]\n"));
  ASSERT_TRUE(c.isOk()) << c.status().toString();
  EXPECT_EQ(c->pixel_noise_sigma, 0.5);
  EXPECT_EQ(c->max_features_per_frame, 80);
  EXPECT_EQ(c->initial_acc_bias, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(c->gyro_noise_density, SimulatorConfig().gyro_noise_density);
}

TEST(SimulatorConfig, ErrorsNameFileAndKey) {
  Expected<SimulatorConfig> c =
      loadSimulatorConfig(writeConfig("typo.yaml", "imu:\n  rate_hz: 200\n  gyro_noise: 1\n"));
  ASSERT_FALSE(c.isOk());
  EXPECT_NE(c.status().message().find("typo.yaml:3"), std::string::npos) << c.status().toString();
  EXPECT_NE(c.status().message().find("unknown key"), std::string::npos);

  c = loadSimulatorConfig(writeConfig("section.yaml", "cameras:\n  rate_hz: 20\n"));
  ASSERT_FALSE(c.isOk());
  EXPECT_NE(c.status().message().find("unknown section"), std::string::npos);

  c = loadSimulatorConfig(writeConfig("value.yaml", "tracks:\n  outlier_fraction: 1.5\n"));
  ASSERT_FALSE(c.isOk());
  EXPECT_NE(c.status().message().find("tracks/outlier_fraction"), std::string::npos);

  c = loadSimulatorConfig(writeConfig("nan.yaml", "camera:\n  baseline: abc\n"));
  ASSERT_FALSE(c.isOk());
  EXPECT_NE(c.status().message().find("baseline"), std::string::npos);

  EXPECT_FALSE(loadSimulatorConfig(::testing::TempDir() + "/no_such_config.yaml").isOk());
}

}  // namespace
}  // namespace canopy::datasets
