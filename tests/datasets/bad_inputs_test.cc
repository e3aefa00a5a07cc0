// Inputs that are wrong but look fine (issue 15, section 3), at the datasets layer: every case
// is a clear error naming the file, line and key (or the limit), where the code before it
// accepted the input (a NaN in T_BS, a zero random walk, a misspelt key, an empty IMU file, an
// output folder inside an input folder, a simulation of 1e300 m or of infinite duration).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/support/file_fixture.h"
#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/sensor_yaml.h"
#include "datasets/evaluation/trajectory_io.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulator.h"
#include "datasets/simulator/simulator_config.h"
#include "datasets/simulator/spline_trajectory.h"

namespace canopy::datasets {
namespace {

using BadInputs = test::FileTest;

void expectError(const Status& st, const std::vector<std::string>& parts) {
  ASSERT_FALSE(st.isOk());
  for (const std::string& p : parts) {
    EXPECT_NE(st.message().find(p), std::string::npos) << "'" << p << "' in " << st.toString();
  }
}

const char* kImuYaml =
    "%YAML:1.0\n"                                      // 1
    "sensor_type: imu\n"                               // 2
    "T_BS:\n"                                          // 3
    "  cols: 4\n"                                      // 4
    "  rows: 4\n"                                      // 5
    "  data: [1,0,0,TX, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"  // 6
    "rate_hz: 200\n"                                   // 7
    "gyroscope_noise_density: GN\n"                    // 8
    "gyroscope_random_walk: GW\n"                      // 9
    "accelerometer_noise_density: 2.0e-3\n"            // 10
    "accelerometer_random_walk: 3.0e-3\n";             // 11

std::string imuYaml(const std::string& tx, const std::string& gn, const std::string& gw) {
  std::string s = kImuYaml;
  s.replace(s.find("TX"), 2, tx);
  s.replace(s.find("GN"), 2, gn);
  s.replace(s.find("GW"), 2, gw);
  return s;
}

TEST_F(BadInputs, ImuCalibrationNonFiniteZeroUnknownMissing) {
  ASSERT_TRUE(readImuSensorYaml(write("ok.yaml", imuYaml("0.5", "1.7e-4", "1.9e-5"))).isOk());
  // A NaN translation in T_BS was accepted before, and the run went IMU-only silently.
  expectError(readImuSensorYaml(write("nan_t.yaml", imuYaml("nan", "1.7e-4", "1.9e-5"))).status(),
              {"nan_t.yaml:6:", "T_BS/data", "'nan' is not a finite number"});
  expectError(readImuSensorYaml(write("inf_n.yaml", imuYaml("0", "inf", "1.9e-5"))).status(),
              {"inf_n.yaml:8:", "gyroscope_noise_density", "not a finite number"});
  expectError(readImuSensorYaml(write("zero_rw.yaml", imuYaml("0", "1.7e-4", "0"))).status(),
              {"zero_rw.yaml:9:", "gyroscope_random_walk", "must be > 0"});
  expectError(readImuSensorYaml(write("typo.yaml", imuYaml("0", "1.7e-4", "1.9e-5") +
                                                       "gyroscope_noise_densty: 1\n"))
                  .status(),
              {"typo.yaml:12:", "gyroscope_noise_densty", "unknown key"});
  std::string missing = imuYaml("0", "1.7e-4", "1.9e-5");
  missing.erase(missing.find("accelerometer_random_walk"));
  const Status st = readImuSensorYaml(write("missing.yaml", missing)).status();
  expectError(st, {"missing.yaml:", "missing key 'accelerometer_random_walk'"});
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
}

const char* kTracksYaml =
    "sensor_type: stereo_tracks\n"
    "T_BS:\n"
    "  cols: 4\n"
    "  rows: 4\n"
    "  data: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"
    "rate_hz: 20\n"
    "resolution: [752, 480]\n"
    "intrinsics: [458, 457, CX, 248]\n"  // line 8
    "baseline: B\n";                     // line 9

std::string tracksYaml(const std::string& cx, const std::string& b) {
  std::string s = kTracksYaml;
  s.replace(s.find("CX"), 2, cx);
  s.replace(s.find("B\n"), 1, b);
  return s;
}

TEST_F(BadInputs, TracksCalibrationNonFiniteAndUnknown) {
  ASSERT_TRUE(readStereoTracksYaml(write("ok.yaml", tracksYaml("367", "0.11"))).isOk());
  expectError(readStereoTracksYaml(write("cx.yaml", tracksYaml("nan", "0.11"))).status(),
              {"cx.yaml:8:", "intrinsics[2]", "not a finite number"});
  expectError(readStereoTracksYaml(write("b.yaml", tracksYaml("367", "inf"))).status(),
              {"b.yaml:9:", "baseline", "not a finite number"});
  expectError(readStereoTracksYaml(write("k.yaml", tracksYaml("367", "0.11") + "baseline_m: 0.1\n"))
                  .status(),
              {"k.yaml:10:", "baseline_m", "unknown key"});
}

TEST_F(BadInputs, EmptyImuAndGroundTruthFilesNameTheFile) {
  const std::string imu = write("mav0/imu0/data.csv", "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n");
  Expected<ImuCsvReader> reader = ImuCsvReader::open(imu);
  ASSERT_TRUE(reader.isOk());
  ImuSample s;
  expectError(reader.value().next(&s).status(), {imu, "no IMU samples"});
  const std::string gt = write("mav0/state_groundtruth_estimate0/data.csv", "\n# only a header\n");
  Expected<GroundTruthCsvReader> gt_reader = GroundTruthCsvReader::open(gt);
  ASSERT_TRUE(gt_reader.isOk());
  GroundTruthState g;
  expectError(gt_reader.value().next(&g).status(), {gt, "no ground-truth states"});
  expectError(eval::readTrajectory(write("empty.txt", "# t x y z qx qy qz qw\n")).status(),
              {"empty.txt", "no poses"});
  // A file with rows still ends normally.
  const std::string one = write("one.csv", "1,0,0,0,0,0,9.8\n");
  Expected<ImuCsvReader> ok = ImuCsvReader::open(one);
  ASSERT_TRUE(ok.isOk());
  EXPECT_TRUE(*ok.value().next(&s));
  EXPECT_FALSE(*ok.value().next(&s));
}

TEST_F(BadInputs, OutputInsideAnInputFolderIsRefused) {
  write("seq/mav0/imu0/data.csv", "1,0,0,0,0,0,9.8\n");
  write("seq/mav0/cam0/data.csv", "");
  Expected<EurocSequence> seq = EurocSequence::open(dir_ + "/seq");
  ASSERT_TRUE(seq.isOk()) << seq.status().toString();
  const std::vector<std::string> inputs = {"cam0", "imu0", "tracks0"};
  expectError(seq->checkOutputOutsideInputs(dir_ + "/seq/mav0/imu0", inputs, "--out"),
              {"--out", "inside the input folder", "imu0"});
  expectError(seq->checkOutputOutsideInputs(dir_ + "/seq/mav0/cam0/run1/", inputs, "--output"),
              {"--output", "cam0"});
  expectError(seq->checkOutputOutsideInputs(dir_ + "/seq/other/../mav0/imu0/x", inputs, "--out"),
              {"imu0"});
  EXPECT_TRUE(seq->checkOutputOutsideInputs(dir_ + "/seq/out", inputs, "--out").isOk());
  EXPECT_TRUE(seq->checkOutputOutsideInputs(dir_ + "/seq/mav0/imu0_out", inputs, "--out").isOk());
  // tracks0 does not exist here: writing it is no overwrite.
  EXPECT_TRUE(seq->checkOutputOutsideInputs(dir_ + "/seq/mav0/tracks0", inputs, "--o").isOk());
}

TEST_F(BadInputs, EvaluationDropsRepeatedTimestampsByDefault) {
  const std::string path =
      write("gt.txt", "1.0 0 0 0 0 0 0 1\n1.0 5 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n");
  eval::ReadInfo info;
  Expected<eval::Trajectory> t = eval::readTrajectory(path, eval::ReadOptions(), &info);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(t->size(), 2u);
  EXPECT_EQ(info.dropped_duplicates, 1u);
  EXPECT_EQ(info.first_duplicate_line, 2);
  eval::ReadOptions strict;
  strict.drop_duplicate_timestamps = false;
  expectError(eval::readTrajectory(path, strict).status(), {"gt.txt:2", "repeated timestamp"});
}

SplineTrajectory lissajous(double seconds) {
  return proceduralTrajectory("lissajous", seconds, 100'000'000).value();
}

TEST_F(BadInputs, SimulatorRefusesAbsurdDurations) {
  const SimulatorConfig config;
  expectError(Simulator::create(lissajous(5), config, 1, std::nan("")).status(), {"finite"});
  expectError(Simulator::create(lissajous(5), config, 1, HUGE_VAL).status(), {"finite"});
  expectError(Simulator::create(lissajous(5), config, 1, 1e300).status(),
              {"at most 3600 s are simulated"});
  expectError(proceduralTrajectory("lissajous", 1e300, 100'000'000).status(),
              {"duration must be in (0, 3700] s"});
  expectError(proceduralTrajectory("lissajous", HUGE_VAL, 100'000'000).status(), {"duration"});
  EXPECT_TRUE(Simulator::create(lissajous(5), config, 1, 2.0).isOk());
}

TEST_F(BadInputs, SimulatorRefusesHugeRoomsAndLandmarkCounts) {
  SimulatorConfig dense;
  dense.landmark_density_per_m2 = 1e9;
  expectError(Simulator::create(lissajous(5), dense, 1, 2.0).status(),
              {"landmarks/density_per_m2", "more than 2000000 landmarks"});
  std::vector<StampedPose> far;
  for (int k = 0; k < 40; ++k) {
    far.push_back({k * 100'000'000LL, Pose3(Rot3(), Eigen::Vector3d(1e300 * (k % 2), 0, 0))});
  }
  Expected<SplineTrajectory> spline = SplineTrajectory::fit(far, 100'000'000, 1'000'000'000);
  ASSERT_TRUE(spline.isOk()) << spline.status().toString();
  expectError(Simulator::create(std::move(spline).value(), SimulatorConfig(), 1, 0.0).status(),
              {"bounding box is not finite or larger than 10 km"});
}

TEST_F(BadInputs, SimulatorConfigRefusesNonFiniteAndNarrowedValues) {
  const Status narrowed =
      loadSimulatorConfig(write("n.yaml", "tracks:\n  max_features_per_frame: 4294967297\n"))
          .status();
  expectError(narrowed, {"n.yaml:2:", "tracks/max_features_per_frame", "out of range"});
  expectError(loadSimulatorConfig(write("g.yaml", "imu:\n  gravity: inf\n")).status(),
              {"g.yaml:2:", "imu/gravity", "not a finite number"});
  expectError(
      loadSimulatorConfig(write("f.yaml", "tracks:\n  max_features_per_frame: 2000000\n")).status(),
      {"tracks/max_features_per_frame", "[0, 100000]"});
  expectError(loadSimulatorConfig(dir_).status(), {"is a folder, not a file"});
  SimulatorConfig api;
  api.gyro_noise_density = HUGE_VAL;  // through the API, not yaml
  expectError(api.validate(), {"must be >= 0 and finite"});
}

}  // namespace
}  // namespace canopy::datasets
