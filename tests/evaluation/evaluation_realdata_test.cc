// Real estimates (label realdata): the rpg_trajectory_evaluation EuRoC VIO estimates (mono and
// stereo, posyaw alignment in their eval_cfg.yaml) and evo's V1_02 test estimate, against the
// EuRoC ground truth shipped with OpenVINS.
//
// What they are compared with:
//   - Published numbers. No ATE/RPE values are published for these estimates (the rpg
//     repository shows them only as plots, and OpenVINS's published V1_01 errors are for its
//     own runs, which are not in the data folder). What is published is the length of each
//     sequence (OpenVINS docs/gs-datasets.dox: MH_01 80 m, MH_03 131 m, V2_01 37 m, V2_02 83 m,
//     V1_02 76 m); the ground-truth path over the associated poses must match within 2%: the
//     published figures are rounded to 1 m (1.4% of V2_01's 37 m) and span the whole
//     sequence, which starts slightly before the estimate.
//   - An independent reference: a separate numpy implementation of the same definitions
//     (nearest-stamp association via searchsorted, Umeyama by numpy SVD, posyaw by a
//     1-D numerical search over the yaw instead of the closed form, RPE by a brute-force
//     argmin over all later poses and 4x4 matrix inverses), run once on these files; its
//     output is the table below. Tolerance 1e-6 m / 1e-6 deg / 1e-7 in scale: both sides
//     compute in double precision and differ only in rounding and the numerical yaw search
//     (~1e-9), while any difference in definition (association, which pairs enter an RPE
//     segment, truncation of the segment length, the scale in RPE) moves the numbers by
//     1e-4 or more.
// Invariants on real data: the least-squares ATE can only fall as the alignment gains degrees
// of freedom (sim3 <= se3 <= posyaw), and a rigid alignment does not change RPE.
#include <gtest/gtest.h>

#include <cctype>
#include <string>
#include <vector>

#include "datasets/evaluation/trajectory_metrics.h"
#include "tests/support/data_path.h"

namespace canopy::eval {
namespace {

struct RpeReference {
  double length_m;
  std::size_t pairs;
  double trans_mean_m, rot_mean_deg;
};

struct Case {
  const char* estimate;
  const char* groundtruth;
  std::size_t pairs;
  double ate_posyaw_m, ate_se3_m, ate_sim3_m, sim3_scale, rot_posyaw_deg, path_m;
  double published_length_m;
  std::vector<RpeReference> rpe;  // default lengths, posyaw alignment
};

// clang-format off
const std::vector<Case>& cases() {
  static const std::vector<Case> k = {
    {"rpg_traj_eval_estimates/vio_mono/laptop_vio_mono_MH_01/stamped_traj_estimate.txt",
     "openvins_euroc_mav/MH_01_easy.txt", 3638, 0.210111714997, 0.204094405523, 0.119133097524, 1.04002655522, 1.26688666159, 80.5144703084, 80,
     {{8.05, 3318, 0.182361377821, 0.636972767003},
      {16.10, 2988, 0.268241736438, 0.9666287154},
      {24.15, 2703, 0.26707981057, 1.11581437414},
      {32.20, 2524, 0.292389508325, 1.34612031808},
      {40.25, 2233, 0.338438932495, 1.49569037601}}},
    {"rpg_traj_eval_estimates/vio_stereo/laptop_vio_stereo_MH_01/stamped_traj_estimate.txt",
     "openvins_euroc_mav/MH_01_easy.txt", 3638, 0.0940576042778, 0.0813361705533, 0.0785070107346, 1.00496215727, 1.11871936142, 80.5144703084, 80,
     {{8.05, 3318, 0.0873202369374, 0.507717755056},
      {16.10, 2988, 0.121258774009, 0.776194110611},
      {24.15, 2703, 0.137833632955, 0.940846116738},
      {32.20, 2524, 0.152990153963, 1.18652979633},
      {40.25, 2233, 0.159826505609, 1.29922934132}}},
    {"rpg_traj_eval_estimates/vio_mono/laptop_vio_mono_MH_03/stamped_traj_estimate.txt",
     "openvins_euroc_mav/MH_03_medium.txt", 2565, 0.145933962235, 0.144020345509, 0.136329766804, 0.987225773278, 2.61663105838, 130.260286557, 131,
     {{13.02, 2249, 0.18601169525, 0.754632672903},
      {26.05, 2106, 0.163450850581, 0.986720568304},
      {39.07, 2005, 0.207728373089, 1.17242364131},
      {52.10, 1708, 0.224550468456, 1.56080118305},
      {65.13, 1580, 0.283795933323, 1.64317775682}}},
    {"rpg_traj_eval_estimates/vio_stereo/laptop_vio_stereo_MH_03/stamped_traj_estimate.txt",
     "openvins_euroc_mav/MH_03_medium.txt", 2631, 0.113279688795, 0.111092427985, 0.110642849528, 0.997217350592, 1.68166944186, 130.687051382, 131,
     {{13.06, 2281, 0.16897403871, 0.859183449046},
      {26.13, 2138, 0.155774894623, 1.24173033978},
      {39.20, 2037, 0.168421239033, 1.38869922304},
      {52.27, 1740, 0.212595352668, 1.49215594201},
      {65.34, 1612, 0.241322486911, 1.67082369698}}},
    {"rpg_traj_eval_estimates/vio_mono/laptop_vio_mono_V2_01/stamped_traj_estimate.txt",
     "openvins_euroc_mav/V2_01_easy.csv", 2165, 0.0852531033137, 0.0847919089363, 0.0836801096532, 0.993989208891, 1.25147408715, 36.4303232005, 37,
     {{3.64, 1993, 0.0726464130546, 0.826256432055},
      {7.28, 1850, 0.0910606597478, 0.958162610034},
      {10.92, 1669, 0.0966296831236, 1.01337983274},
      {14.57, 1516, 0.106118401283, 1.09741701946},
      {18.21, 1349, 0.110900548424, 1.2700982276}}},
    {"rpg_traj_eval_estimates/vio_stereo/laptop_vio_stereo_V2_01/stamped_traj_estimate.txt",
     "openvins_euroc_mav/V2_01_easy.csv", 2240, 0.0639399842175, 0.0535906228582, 0.0471356499287, 1.01121642363, 1.39490947315, 36.4371488241, 37,
     {{3.64, 1994, 0.0438422092798, 0.782458192601},
      {7.28, 1850, 0.056926782935, 1.06123579912},
      {10.93, 1669, 0.0711675831761, 1.14570447732},
      {14.57, 1516, 0.0913348291444, 1.35302676545},
      {18.21, 1349, 0.0877356192102, 1.56392517075}}},
    {"rpg_traj_eval_estimates/vio_mono/laptop_vio_mono_V2_02/stamped_traj_estimate.txt",
     "openvins_euroc_mav/V2_02_medium.csv", 2225, 0.106099836281, 0.10245570475, 0.101064206336, 0.992098438657, 2.85009912956, 83.1214559874, 83,
     {{8.31, 1953, 0.08666594359, 1.47767555603},
      {16.62, 1836, 0.115382742738, 1.56708138993},
      {24.93, 1650, 0.137781948792, 1.73564030436},
      {33.24, 1489, 0.163230010557, 2.14413103144},
      {41.56, 1288, 0.175161354523, 2.38810842182}}},
    {"rpg_traj_eval_estimates/vio_stereo/laptop_vio_stereo_V2_02/stamped_traj_estimate.txt",
     "openvins_euroc_mav/V2_02_medium.csv", 2269, 0.141609056903, 0.131907057791, 0.128675505299, 0.986525340693, 2.87197034606, 83.1428670891, 83,
     {{8.31, 1954, 0.0765156177254, 1.50571153486},
      {16.62, 1837, 0.119943197859, 1.71461433583},
      {24.94, 1650, 0.166230240996, 2.11379819297},
      {33.25, 1489, 0.205906191316, 2.57941242277},
      {41.57, 1289, 0.250044280783, 2.7776780407}}},
    {"evo_test_data/V102.txt",
     "openvins_euroc_mav/V1_02_medium.csv", 794, 0.0918692374958, 0.0917473311198, 0.0838483261273, 0.979711239272, 2.72555536551, 75.6489045718, 76,
     {{7.56, 688, 0.113455575353, 1.44844278314},
      {15.12, 642, 0.13400564636, 1.92297636256},
      {22.69, 602, 0.126274688427, 2.07909544883},
      {30.25, 514, 0.14639885382, 2.22124194731},
      {37.82, 461, 0.127106235819, 2.25000272401}}},
  };
  return k;
}
// clang-format on

Expected<EvaluationResult> run(const Case& c, AlignmentType align) {
  const ReadOptions read;  // drops repeated stamps, by default (V102.txt repeats one)
  Expected<Trajectory> gt = readTrajectory(test::dataPath(c.groundtruth), read);
  if (!gt.isOk()) return gt.status();
  Expected<Trajectory> est = readTrajectory(test::dataPath(c.estimate), read);
  if (!est.isOk()) return est.status();
  EvaluationOptions options;
  options.align = align;
  return evaluateTrajectory(gt.value(), est.value(), options);
}

class RealEstimates : public ::testing::TestWithParam<std::size_t> {};

TEST_P(RealEstimates, MatchPublishedLengthAndIndependentReference) {
  const Case& c = cases()[GetParam()];
  CANOPY_SKIP_IF_NO_DATA(c.estimate);
  CANOPY_SKIP_IF_NO_DATA(c.groundtruth);
  SCOPED_TRACE(c.estimate);
  const Expected<EvaluationResult> posyaw = run(c, AlignmentType::kPosYaw);
  const Expected<EvaluationResult> se3 = run(c, AlignmentType::kSe3);
  const Expected<EvaluationResult> sim3 = run(c, AlignmentType::kSim3);
  ASSERT_TRUE(posyaw.isOk()) << posyaw.status().toString();
  ASSERT_TRUE(se3.isOk()) << se3.status().toString();
  ASSERT_TRUE(sim3.isOk()) << sim3.status().toString();

  EXPECT_EQ(posyaw->t_ns.size(), c.pairs);
  EXPECT_GE(posyaw->t_ns.size(), 0.97 * posyaw->estimate_poses);
  EXPECT_NEAR(posyaw->path_length_m, c.published_length_m, 0.02 * c.published_length_m);
  EXPECT_NEAR(posyaw->path_length_m, c.path_m, 1e-6);

  EXPECT_NEAR(posyaw->ate.translation.rmse, c.ate_posyaw_m, 1e-6);
  EXPECT_NEAR(se3->ate.translation.rmse, c.ate_se3_m, 1e-6);
  EXPECT_NEAR(sim3->ate.translation.rmse, c.ate_sim3_m, 1e-6);
  EXPECT_NEAR(sim3->alignment.scale, c.sim3_scale, 1e-7);
  EXPECT_NEAR(posyaw->ate.rotation.rmse, c.rot_posyaw_deg, 1e-6);
  EXPECT_LE(sim3->ate.translation.rmse, se3->ate.translation.rmse);
  EXPECT_LE(se3->ate.translation.rmse, posyaw->ate.translation.rmse);

  ASSERT_EQ(posyaw->rpe.size(), c.rpe.size());
  for (std::size_t k = 0; k < c.rpe.size(); ++k) {
    const RpeSegment& s = posyaw->rpe[k];
    EXPECT_NEAR(s.length_m, c.rpe[k].length_m, 1e-9) << k;
    EXPECT_EQ(s.pairs, c.rpe[k].pairs) << k;
    EXPECT_NEAR(s.translation.mean, c.rpe[k].trans_mean_m, 1e-6) << k;
    EXPECT_NEAR(s.rotation.mean, c.rpe[k].rot_mean_deg, 1e-6) << k;
    // Rigid alignments leave relative errors alone.
    EXPECT_NEAR(se3->rpe[k].translation.mean, s.translation.mean, 1e-12) << k;
  }
}

INSTANTIATE_TEST_SUITE_P(EurocVio, RealEstimates, ::testing::Range<std::size_t>(0, 9),
                         [](const ::testing::TestParamInfo<std::size_t>& info) {
                           std::string name = cases()[info.param].estimate;
                           name = name.substr(0, name.rfind('/'));
                           name = name.substr(name.rfind('/') + 1);
                           for (char& ch : name) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return name;
                         });

}  // namespace
}  // namespace canopy::eval
