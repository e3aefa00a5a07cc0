// BackendParams: the shipped yaml files load, the defaults file holds exactly the built-in
// defaults, and typos or out-of-range values are errors that name the file and key.
#include "vio/backend/backend_params.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

namespace canopy::vio {
namespace {

std::string config(const std::string& name) {
  return std::string(CANOPY_CONFIG_DIR) + "/backend/" + name;
}

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path) << text;
  return path;
}

TEST(BackendParams, DefaultsFileEqualsBuiltInDefaults) {
  Expected<BackendParams> loaded = loadBackendParams(config("euroc.yaml"));
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  const BackendParams& a = *loaded;
  const BackendParams b;
#define CANOPY_SAME(field) EXPECT_EQ(a.field, b.field) << #field
  CANOPY_SAME(accel_noise_inflation);
  CANOPY_SAME(gyro_noise_inflation);
  CANOPY_SAME(accel_random_walk_inflation);
  CANOPY_SAME(gyro_random_walk_inflation);
  CANOPY_SAME(imu_interpolation);
  CANOPY_SAME(keyframe_interval_s);
  CANOPY_SAME(keyframe_min_interval_s);
  CANOPY_SAME(min_tracked_features);
  CANOPY_SAME(min_track_fraction);
  CANOPY_SAME(max_parallax_px);
  CANOPY_SAME(max_rotation_rad);
  CANOPY_SAME(lag_s);
  CANOPY_SAME(lag_keyframes);
  CANOPY_SAME(smart_linearization);
  CANOPY_SAME(pixel_sigma);
  CANOPY_SAME(huber_k);
  CANOPY_SAME(min_track_observations);
  CANOPY_SAME(outlier_threshold_px);
  CANOPY_SAME(max_landmark_distance_m);
  CANOPY_SAME(min_disparity_px);
  CANOPY_SAME(retriangulation_threshold);
  CANOPY_SAME(prediction_gate_px);
  CANOPY_SAME(landmark_continuity);
  CANOPY_SAME(relin_rotation);
  CANOPY_SAME(relin_translation);
  CANOPY_SAME(relin_velocity);
  CANOPY_SAME(relin_bias);
  CANOPY_SAME(relinearize_skip);
  CANOPY_SAME(wildfire_threshold);
  CANOPY_SAME(marginal_linearization);
  CANOPY_SAME(threads);
  CANOPY_SAME(init_rotation_sigma);
  CANOPY_SAME(init_position_sigma);
  CANOPY_SAME(init_velocity_sigma);
  CANOPY_SAME(init_accel_bias_sigma);
  CANOPY_SAME(init_gyro_bias_sigma);
  CANOPY_SAME(static_duration_s);
  CANOPY_SAME(static_block_s);
  CANOPY_SAME(static_max_gyro_spread);
  CANOPY_SAME(static_max_acc_spread);
  CANOPY_SAME(zero_motion_enabled);
  CANOPY_SAME(zero_motion_max_gyro);
  CANOPY_SAME(zero_motion_max_acc);
  CANOPY_SAME(zero_motion_max_pixel_motion);
  CANOPY_SAME(zero_velocity_sigma);
  CANOPY_SAME(zero_motion_rotation_sigma);
  CANOPY_SAME(zero_motion_translation_sigma);
  CANOPY_SAME(covariance_every_n_keyframes);
  CANOPY_SAME(recovery_rotation_sigma);
  CANOPY_SAME(recovery_position_sigma);
  CANOPY_SAME(recovery_velocity_sigma);
  CANOPY_SAME(recovery_bias_sigma);
  CANOPY_SAME(keep_history);
#undef CANOPY_SAME
}

TEST(BackendParams, RealDataFileInflatesTheImuNoise) {
  Expected<BackendParams> loaded = loadBackendParams(config("euroc_real.yaml"));
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  // The values canopy_imu_noise measured (see the file's comment).
  EXPECT_EQ(loaded->accel_noise_inflation, 8.98);
  EXPECT_EQ(loaded->gyro_noise_inflation, 3.36);
  EXPECT_EQ(loaded->accel_random_walk_inflation, 13.6);
  EXPECT_EQ(loaded->gyro_random_walk_inflation, 13.6);
  EXPECT_EQ(loaded->imu_interpolation, ImuInterpolation::kLinear);
  const ImuParams imu = loaded->inflate(ImuParams::euroc());
  EXPECT_DOUBLE_EQ(imu.accel_noise_density, 8.98 * ImuParams::euroc().accel_noise_density);
  EXPECT_DOUBLE_EQ(imu.gyro_noise_density, 3.36 * ImuParams::euroc().gyro_noise_density);
  EXPECT_DOUBLE_EQ(imu.gyro_random_walk, 13.6 * ImuParams::euroc().gyro_random_walk);
  EXPECT_DOUBLE_EQ(imu.accel_random_walk, 13.6 * ImuParams::euroc().accel_random_walk);
}

TEST(BackendParams, AdaptiveKeyframesFileChangesOnlyTheKeyframeRules) {
  Expected<BackendParams> loaded = loadBackendParams(config("euroc_adaptive.yaml"));
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  BackendParams expected;  // the defaults but the keyframes section
  expected.keyframe_interval_s = 0.3;
  expected.keyframe_min_interval_s = 0.2;
  expected.min_track_fraction = 0.6;
  expected.max_parallax_px = 10.0;
  expected.max_rotation_rad = 0.1;
  const KeyframeCriteria a = loaded->keyframeCriteria(), b = expected.keyframeCriteria();
  EXPECT_EQ(a.interval_s, b.interval_s);
  EXPECT_EQ(a.min_interval_s, b.min_interval_s);
  EXPECT_EQ(a.min_tracked_features, b.min_tracked_features);
  EXPECT_EQ(a.min_track_fraction, b.min_track_fraction);
  EXPECT_EQ(a.max_parallax_px, b.max_parallax_px);
  EXPECT_EQ(a.max_rotation_rad, b.max_rotation_rad);
  EXPECT_EQ(loaded->lag_s, expected.lag_s);
  EXPECT_EQ(loaded->pixel_sigma, expected.pixel_sigma);
  EXPECT_EQ(loaded->imu_interpolation, expected.imu_interpolation);
}

TEST(BackendParams, ErrorsNameTheFileAndKey) {
  const std::string typo = writeTemp("canopy_backend_typo.yaml", "window:\n  lag_sec: 3\n");
  Expected<BackendParams> a = loadBackendParams(typo);
  ASSERT_FALSE(a.isOk());
  EXPECT_NE(a.status().message().find("canopy_backend_typo.yaml:2"), std::string::npos)
      << a.status().message();
  EXPECT_NE(a.status().message().find("lag_sec"), std::string::npos) << a.status().message();

  const std::string section = writeTemp("canopy_backend_section.yaml", "windows:\n  lag_s: 3\n");
  EXPECT_FALSE(loadBackendParams(section).isOk());

  const std::string range =
      writeTemp("canopy_backend_range.yaml", "smart_factors:\n  pixel_sigma: 0\n");
  Expected<BackendParams> c = loadBackendParams(range);
  ASSERT_FALSE(c.isOk());
  EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(c.status().message().find("pixel_sigma"), std::string::npos);

  const std::string word = writeTemp("canopy_backend_enum.yaml", "imu:\n  interpolation: cubic\n");
  Expected<BackendParams> d = loadBackendParams(word);
  ASSERT_FALSE(d.isOk());
  EXPECT_NE(d.status().message().find("cubic"), std::string::npos);

  const std::string ok = writeTemp("canopy_backend_ok.yaml", "window:\n  lag_keyframes: 10\n");
  Expected<BackendParams> e = loadBackendParams(ok);
  ASSERT_TRUE(e.isOk()) << e.status().toString();
  EXPECT_EQ(e->smootherLag(), 9);
}

TEST(BackendParams, NumbersAreStrictAndTheConfigIsAFile) {
  // An int setting given 2^32 + 1 was narrowed to 1 (a valid lag of one keyframe less).
  const std::string narrow =
      writeTemp("canopy_backend_narrow.yaml", "window:\n  lag_keyframes: 4294967297\n");
  Expected<BackendParams> a = loadBackendParams(narrow);
  ASSERT_FALSE(a.isOk());
  EXPECT_NE(a.status().message().find("canopy_backend_narrow.yaml:2: window/lag_keyframes: "
                                      "'4294967297' is out of range"),
            std::string::npos)
      << a.status().message();
  for (const char* value : {"nan", "inf", "-inf", "1e999"}) {
    const std::string nan = writeTemp("canopy_backend_nan.yaml",
                                      std::string("keyframes:\n  interval_s: ") + value + "\n");
    Expected<BackendParams> b = loadBackendParams(nan);
    ASSERT_FALSE(b.isOk()) << value;
    EXPECT_NE(b.status().message().find("canopy_backend_nan.yaml:2: keyframes/interval_s: '" +
                                        std::string(value) + "' is not a finite number"),
              std::string::npos)
        << b.status().message();
  }
  const std::string fraction =
      writeTemp("canopy_backend_fraction.yaml", "smoother:\n  threads: 2.5\n");
  Expected<BackendParams> c = loadBackendParams(fraction);
  ASSERT_FALSE(c.isOk());
  EXPECT_NE(c.status().message().find("smoother/threads: '2.5' is not an integer"),
            std::string::npos)
      << c.status().message();
  // A folder read as an empty file would have given every default, silently.
  const std::string folder =
      (std::filesystem::temp_directory_path() / "canopy_backend_dir").string();
  std::filesystem::create_directories(folder);
  Expected<BackendParams> d = loadBackendParams(folder);
  ASSERT_FALSE(d.isOk());
  EXPECT_NE(d.status().message().find("is a folder, not a file"), std::string::npos)
      << d.status().message();
}

// smoother.marginal_linearization: free | frozen | fej; the boolean it replaced is an error
// that names the new key.
TEST(BackendParams, MarginalLinearizationIsReadAndTheOldKeyNamesTheNewOne) {
  const std::pair<const char*, MarginalLinearization> cases[] = {
      {"free", MarginalLinearization::kFree},
      {"frozen", MarginalLinearization::kFrozen},
      {"fej", MarginalLinearization::kFej}};
  for (const auto& [word, policy] : cases) {
    const std::string yaml = writeTemp("canopy_backend_marginal.yaml",
                                       std::string("smoother:\n  marginal_linearization: ") +
                                           word + "\n");
    Expected<BackendParams> p = loadBackendParams(yaml);
    ASSERT_TRUE(p.isOk()) << p.status().toString();
    EXPECT_EQ(p->marginal_linearization, policy) << word;
    EXPECT_STREQ(toString(policy), word);
  }
  const std::string bad =
      writeTemp("canopy_backend_marginal_bad.yaml", "smoother:\n  marginal_linearization: yes\n");
  Expected<BackendParams> b = loadBackendParams(bad);
  ASSERT_FALSE(b.isOk());
  EXPECT_NE(b.status().message().find("free, frozen or fej"), std::string::npos)
      << b.status().message();
  const std::string old = writeTemp("canopy_backend_marginal_old.yaml",
                                    "smoother:\n  fix_marginal_linearization: true\n");
  Expected<BackendParams> o = loadBackendParams(old);
  ASSERT_FALSE(o.isOk());
  EXPECT_NE(o.status().message().find("canopy_backend_marginal_old.yaml:2"), std::string::npos)
      << o.status().message();
  EXPECT_NE(o.status().message().find("smoother.marginal_linearization"), std::string::npos)
      << o.status().message();
}

TEST(BackendParams, KeyframeRulesAreCheckedAndRead) {
  BackendParams p;
  p.keyframe_min_interval_s = 0.3;  // above interval_s (0.2)
  EXPECT_NE(p.validate().message().find("keyframes.min_interval_s"), std::string::npos);
  p.keyframe_min_interval_s = 0.1;
  p.min_track_fraction = 1.5;
  EXPECT_NE(p.validate().message().find("keyframes.min_track_fraction"), std::string::npos);
  p.min_track_fraction = 0.5;
  p.max_parallax_px = -1.0;
  EXPECT_NE(p.validate().message().find("keyframes.max_parallax_px"), std::string::npos);
  p.max_parallax_px = 10.0;
  p.max_rotation_rad = std::nan("");
  EXPECT_NE(p.validate().message().find("keyframes.max_rotation_rad"), std::string::npos);
  p.max_rotation_rad = 0.2;
  EXPECT_TRUE(p.validate().isOk());
  const std::string yaml = writeTemp(
      "canopy_backend_keyframes.yaml",
      "keyframes:\n  interval_s: 0.5\n  min_interval_s: 0.1\n  min_track_fraction: 0.6\n"
      "  max_parallax_px: 12.5\n  max_rotation_rad: 0.25\n");
  Expected<BackendParams> e = loadBackendParams(yaml);
  ASSERT_TRUE(e.isOk()) << e.status().toString();
  const KeyframeCriteria c = e->keyframeCriteria();
  EXPECT_EQ(c.interval_s, 0.5);
  EXPECT_EQ(c.min_interval_s, 0.1);
  EXPECT_EQ(c.min_track_fraction, 0.6);
  EXPECT_EQ(c.max_parallax_px, 12.5);
  EXPECT_EQ(c.max_rotation_rad, 0.25);
  EXPECT_TRUE(c.early());
  EXPECT_EQ(c.earliestNs(), 99'000'000);  // less the 1 ms tolerance
  // A smart factor's views are reserved for a window of keyframes at the minimum interval
  // (5 s / 0.1 s + 1), not at interval_s (5 s / 0.5 s + 1).
  EXPECT_EQ(e->smartParams().view_capacity, 51);
  EXPECT_EQ(BackendParams().smartParams().view_capacity, 26);
  EXPECT_FALSE(BackendParams().keyframeCriteria().early());
  EXPECT_EQ(BackendParams().keyframeCriteria().earliestNs(), 199'000'000);
}

TEST(BackendParams, LagInSecondsOrKeyframes) {
  BackendParams p;
  p.lag_s = 2.5;
  EXPECT_EQ(p.smootherLag(), 2'500'000'000);
  p.lag_keyframes = 1;
  EXPECT_FALSE(p.validate().isOk());
  p.lag_keyframes = 25;
  EXPECT_TRUE(p.validate().isOk());
  EXPECT_EQ(p.smootherLag(), 24);
}

}  // namespace
}  // namespace canopy::vio
