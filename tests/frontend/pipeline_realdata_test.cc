// The whole pipeline on real images: the replay (vio/tools/replay.h), given the 4.7 s V1_01 clip
// (kimera_micro_euroc) without tracks0, runs the front end (the canopy_track program, which
// writes the tracks into the replay's output folder, not into the dataset), then the back end
// with the clip's IMU, initialized from the ground truth (openvins_euroc_mav/V1_01_easy.csv) at
// the first frame. The estimate must stay within bounds of the ground truth at every keyframe.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>

#include "datasets/euroc/euroc_reader.h"
#include "datasets/evaluation/trajectory_io.h"
#include "tests/support/data_path.h"
#include "vio/tools/replay.h"

namespace canopy::frontend {
namespace {

namespace fs = std::filesystem;

TEST(FrontendPipelineRealData, ClipRunsThroughTheBackEnd) {
  CANOPY_SKIP_IF_NO_DATA("kimera_micro_euroc/mav0/cam0/data.csv");
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_01_easy.csv");
  const fs::path root =
      fs::temp_directory_path() / ("canopy_frontend_pipeline_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const fs::path mav0 = root / "mav0";
  fs::create_directories(mav0 / "state_groundtruth_estimate0");
  const std::string src = test::dataPath("kimera_micro_euroc/mav0");
  for (const char* sensor : {"imu0", "cam0", "cam1"}) {
    fs::create_directory_symlink(src + "/" + sensor, mav0 / sensor);
  }
  fs::create_symlink(test::dataPath("openvins_euroc_mav/V1_01_easy.csv"),
                     mav0 / "state_groundtruth_estimate0" / "data.csv");
  fs::copy_file(src + "/state_groundtruth_estimate0/sensor.yaml",
                mav0 / "state_groundtruth_estimate0" / "sensor.yaml");

  // No tracks0: the replay runs canopy_track (the one built with this test), which writes
  // <out>/tracks0.
  vio::ReplayOptions options;
  options.dataset = root.string();
  options.out_dir = (root / "out").string();
  options.tracker = CANOPY_TRACK_PROGRAM;
  Expected<vio::ReplaySummary> replay = vio::runReplay(options);
  ASSERT_TRUE(replay.isOk()) << replay.status().toString();
  EXPECT_TRUE(fs::exists(root / "out" / "tracks0" / "data.csv"));
  EXPECT_TRUE(fs::exists(root / "out" / "tracks0" / "sensor.yaml"));
  EXPECT_FALSE(fs::exists(mav0 / "tracks0"));
  EXPECT_GE(replay->keyframes, 20);
  EXPECT_EQ(replay->failed_keyframes, 0);
  ASSERT_TRUE(replay->has_groundtruth);

  // Unaligned errors at each keyframe (the replay starts at the ground truth). The clip barely
  // moves, so the summary's position+yaw alignment takes its yaw from the orientations
  // (eval::kMinYawSpreadM), and its rotation error is meaningful too.
  std::map<std::int64_t, Pose3> gt;
  {
    Expected<datasets::GroundTruthCsvReader> r =
        datasets::GroundTruthCsvReader::open(test::dataPath("openvins_euroc_mav/V1_01_easy.csv"));
    ASSERT_TRUE(r.isOk());
    datasets::GroundTruthCsvReader reader = std::move(r).value();
    datasets::GroundTruthState s;
    while (reader.next(&s).value()) gt[s.t_ns] = s.T_w_b;
  }
  const Expected<eval::Trajectory> est = eval::readTrajectory(options.out_dir + "/trajectory.tum");
  ASSERT_TRUE(est.isOk()) << est.status().toString();
  double sum_p2 = 0.0, sum_r2 = 0.0, max_p = 0.0, max_r = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < est->size(); ++i) {
    const std::int64_t t_ns = est->t_ns[i];
    const Pose3& T = est->T_w_b[i];
    // TUM seconds carry ~100 ns of rounding; the ground truth is stamped within 1 µs.
    auto it = gt.lower_bound(t_ns - 2000);
    ASSERT_TRUE(it != gt.end() && std::abs(it->first - t_ns) <= 2000) << t_ns;
    const double dp = (T.translation() - it->second.translation()).norm();
    const double dr = (it->second.rotation().inverse() * T.rotation()).log().norm();
    sum_p2 += dp * dp;
    sum_r2 += dr * dr;
    max_p = std::max(max_p, dp);
    max_r = std::max(max_r, dr);
    ++n;
  }
  ASSERT_GE(n, 20);
  const double rms_p = std::sqrt(sum_p2 / n), rms_r = std::sqrt(sum_r2 / n) * 180.0 / M_PI;
  std::cout << "[ pipeline ] " << replay->keyframes << " keyframes, summary ATE (posyaw) "
            << replay->ate_rmse_m << " m, " << replay->rot_rmse_deg
            << " deg; unaligned position RMS " << rms_p << " m (max " << max_p << "), rotation RMS "
            << rms_r << " deg (max " << max_r * 180.0 / M_PI << ")\n";
  ::testing::Test::RecordProperty("ate_rmse_m", std::to_string(replay->ate_rmse_m));
  EXPECT_LT(replay->ate_rmse_m, 0.005);
  EXPECT_LT(replay->rot_rmse_deg, 0.5);
  EXPECT_LT(rms_p, 0.005);
  EXPECT_LT(rms_r, 0.5);
  std::error_code ec;
  fs::remove_all(root, ec);
}

}  // namespace
}  // namespace canopy::frontend
