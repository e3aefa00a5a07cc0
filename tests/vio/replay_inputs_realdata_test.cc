// Real files that are fine must replay (issue 15, section 3): the real V1_01 clip
// (kimera_micro_euroc, read in place) has images and IMU but no ground-truth data.csv (its
// state_groundtruth_estimate0/ holds only a sensor.yaml). It replays initialized from a
// --groundtruth file given on the command line, a full EuRoC state csv or poses only (TUM);
// a static start, which needs a still platform, says why it cannot start on this clip (in
// flight from its first frame); tests/vio/e2e_test.cc replays a still-starting sequence without
// ground truth. The tracks go into the output folder; one inside the clip's input folders is
// refused.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "tests/support/data_path.h"
#include "vio/tools/replay.h"

namespace canopy::vio {
namespace {

namespace fs = std::filesystem;

constexpr const char* kClip = "kimera_micro_euroc";

class ClipReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    out_ = fs::temp_directory_path() /
           ("canopy_clip_replay_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    fs::remove_all(out_);
  }
  void TearDown() override { fs::remove_all(out_); }

  ReplayOptions options() const {
    ReplayOptions o;
    o.dataset = test::dataPath(kClip);
    o.out_dir = out_.string();
    o.tracker = CANOPY_TRACK_PROGRAM;
    return o;
  }

  fs::path out_;
};

TEST_F(ClipReplay, StaticStartOnTheVibratingClip) {
  // The clip's MAV stands still (ground truth: under 1 cm/s for all 4.7 s) with its rotors
  // shaking the IMU (0.58 rad/s and 7.7 m/s² peak to peak over the first second): the static
  // start must see through the vibration (it judges 0.1 s means), where it used to refuse
  // every frame ("frames came before the initialization").
  CANOPY_SKIP_IF_NO_DATA("kimera_micro_euroc/mav0/cam0/data.csv");
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_01_easy.csv");
  ASSERT_FALSE(
      fs::exists(test::dataPath("kimera_micro_euroc/mav0/state_groundtruth_estimate0/data.csv")));
  ReplayOptions o = options();
  o.static_init = true;
  o.groundtruth = test::dataPath("openvins_euroc_mav/V1_01_easy.csv");  // evaluation only
  const Expected<ReplaySummary> s = runReplay(o);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  // Initialized after 1 s of IMU: keyframes over the remaining 3.7 s at 5 Hz. (Zero-motion
  // detection judges each sample, so most of them are not detected as still here.)
  EXPECT_GE(s->keyframes, 17);
  EXPECT_EQ(s->failed_keyframes, 0);
  EXPECT_LT(s->ate_rmse_m, 0.005);
  EXPECT_FALSE(fs::exists(test::dataPath("kimera_micro_euroc/mav0/tracks0")));
}

TEST_F(ClipReplay, InitializedFromAGroundTruthStateFile) {
  CANOPY_SKIP_IF_NO_DATA("kimera_micro_euroc/mav0/cam0/data.csv");
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_01_easy.csv");
  ReplayOptions o = options();
  o.groundtruth = test::dataPath("openvins_euroc_mav/V1_01_easy.csv");
  const Expected<ReplaySummary> s = runReplay(o);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  ASSERT_TRUE(s->has_groundtruth);
  EXPECT_GE(s->keyframes, 20);
  EXPECT_EQ(s->failed_keyframes, 0);
  EXPECT_LT(s->ate_rmse_m, 0.05);
}

TEST_F(ClipReplay, InitializedFromAPoseOnlyTrajectory) {
  CANOPY_SKIP_IF_NO_DATA("kimera_micro_euroc/mav0/cam0/data.csv");
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_01_easy.txt");
  ReplayOptions o = options();
  o.groundtruth = test::dataPath("openvins_euroc_mav/V1_01_easy.txt");  // TUM: poses only
  const Expected<ReplaySummary> s = runReplay(o);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  ASSERT_TRUE(s->has_groundtruth);
  EXPECT_GE(s->keyframes, 20);
  EXPECT_EQ(s->failed_keyframes, 0);
  EXPECT_LT(s->ate_rmse_m, 0.05);
}

TEST_F(ClipReplay, OutputsInsideTheClipAreRefused) {
  CANOPY_SKIP_IF_NO_DATA("kimera_micro_euroc/mav0/cam0/data.csv");
  ReplayOptions o = options();
  o.out_dir = test::dataPath("kimera_micro_euroc/mav0/cam0/out");
  const Expected<ReplaySummary> s = runReplay(o);
  ASSERT_FALSE(s.isOk());
  EXPECT_NE(s.status().message().find("--out " + o.out_dir + " is inside the input folder"),
            std::string::npos)
      << s.status().message();
  // canopy_track, as a user runs it.
  const std::string cmd = std::string(CANOPY_TRACK_PROGRAM) + " --quiet --dataset " +
                          test::dataPath(kClip) + " --output " +
                          test::dataPath("kimera_micro_euroc/mav0/cam1") + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string text;
  char buf[1024];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), pipe)) > 0) text.append(buf, n);
  const int status = pclose(pipe);
  EXPECT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 1) << text;
  EXPECT_NE(text.find("--output"), std::string::npos) << text;
  EXPECT_NE(text.find("is inside the input folder"), std::string::npos) << text;
}

}  // namespace
}  // namespace canopy::vio
