// Association, error statistics, ATE with known offsets, RPE on constructed drift with
// closed-form answers, the whole evaluation, and the JSON / csv / SVG report.
#include "datasets/evaluation/trajectory_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "datasets/evaluation/association.h"
#include "datasets/evaluation/evaluation_report.h"
#include "tests/evaluation/eval_test_util.h"

namespace canopy::eval {
namespace {

using test::unalign;
using test::wobblyHelix;

constexpr double kRadToDeg = 180.0 / M_PI;

// ---- association ---------------------------------------------------------------------------

Trajectory stamps(std::int64_t t0, std::int64_t dt, int n) {
  Trajectory t;
  for (int k = 0; k < n; ++k) t.add(t0 + k * dt, Pose3());
  return t;
}

TEST(Association, NearestWithinTolerance) {
  const Trajectory gt = stamps(0, 5'000'000, 201);     // 200 Hz over 1 s
  Trajectory est = stamps(1'000'000, 50'000'000, 20);  // 20 Hz, 1 ms after a truth sample
  est.add(1'020'000'000, Pose3());  // 20 ms after the last truth sample: no partner
  const Association a = associate(gt, est);
  ASSERT_EQ(a.size(), 20u);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a.est_index[k], k);
    EXPECT_EQ(a.gt_index[k], 10 * k);
  }
  // 3.5 ms after a sample the next one (1.5 ms away) is nearer.
  const Association b = associate(gt, stamps(3'500'000, 50'000'000, 3));
  EXPECT_EQ(b.gt_index, (std::vector<std::size_t>{1, 11, 21}));
  // A tolerance below the 1 ms gap rejects everything.
  AssociationOptions tight;
  tight.max_dt_ns = 999'999;
  EXPECT_EQ(associate(gt, est, tight).size(), 0u);
}

TEST(Association, OffsetShiftsTheEstimateClock) {
  const Trajectory gt = stamps(0, 5'000'000, 201);
  const Trajectory est = stamps(3'000'000'000LL, 50'000'000, 20);  // 3 s late
  EXPECT_EQ(associate(gt, est).size(), 0u);
  AssociationOptions shifted;
  shifted.estimate_offset_ns = -3'000'000'000LL;
  const Association a = associate(gt, est, shifted);
  ASSERT_EQ(a.size(), 20u);
  EXPECT_EQ(a.gt_index[3], 30u);
}

TEST(Association, EachTruthPoseAtMostOnce) {
  const Trajectory gt = stamps(0, 100'000'000, 5);  // 10 Hz
  Trajectory est;
  est.add(98'000'000, Pose3());   // 2 ms before truth 1
  est.add(101'000'000, Pose3());  // 1 ms after truth 1: nearer, keeps it
  est.add(104'000'000, Pose3());  // 4 ms after: loses
  est.add(200'000'000, Pose3());
  AssociationOptions opt;
  opt.max_dt_ns = 20'000'000;
  const Association a = associate(gt, est, opt);
  EXPECT_EQ(a.gt_index, (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(a.est_index, (std::vector<std::size_t>{1, 3}));
}

// ---- statistics ----------------------------------------------------------------------------

TEST(ErrorStats, MatchesNumpyDefinitions) {
  const ErrorStats s = computeErrorStats({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population std
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(computeErrorStats({5.0, 1.0, 9.0}).median, 5.0);
  const ErrorStats none = computeErrorStats({});
  EXPECT_EQ(none.count, 0u);
  EXPECT_TRUE(std::isnan(none.rmse));
}

// ---- ATE -----------------------------------------------------------------------------------

TEST(Ate, ConstantOffsetWithoutAlignment) {
  const Trajectory gt = wobblyHelix(100);
  Trajectory est;
  for (std::size_t k = 0; k < gt.size(); ++k) {
    est.add(gt.t_ns[k], Pose3(gt.T_w_b[k].rotation(),
                              gt.T_w_b[k].translation() + Eigen::Vector3d(0.03, -0.04, 0.0)));
  }
  EvaluationOptions opt;
  opt.align = AlignmentType::kNone;
  const EvaluationResult r = evaluateTrajectory(gt, est, opt).value();
  EXPECT_EQ(r.t_ns.size(), 100u);
  EXPECT_NEAR(r.ate.translation.rmse, 0.05, 1e-12);
  EXPECT_NEAR(r.ate.translation.mean, 0.05, 1e-12);
  EXPECT_NEAR(r.ate.translation.median, 0.05, 1e-12);
  EXPECT_NEAR(r.ate.translation.max, 0.05, 1e-12);
  EXPECT_NEAR(r.ate.translation.std, 0.0, 1e-12);
  // Any rigid alignment removes a constant offset.
  opt.align = AlignmentType::kSe3;
  EXPECT_LT(evaluateTrajectory(gt, est, opt).value().ate.translation.rmse, 1e-10);
}

TEST(Ate, ZeroMeanOffsetsSurviveRigidAlignment) {
  // Each truth pose appears twice (two timestamps, same pose) and the estimate is +d and -d
  // along z at the two: the offsets have zero mean and are uncorrelated with the positions,
  // so the cross-covariance is the truth's own (symmetric, positive definite). SE(3) and
  // position+yaw alignment then stay at the identity and the ATE is d at every pose.
  const double d = 0.07;
  const Trajectory base = wobblyHelix(150);
  Trajectory gt, est;
  for (std::size_t k = 0; k < base.size(); ++k) {
    const Pose3& T = base.T_w_b[k];
    for (int s : {+1, -1}) {
      const std::int64_t t = base.t_ns[k] + (s > 0 ? 0 : 1'000'000);
      gt.add(t, T);
      est.add(t, Pose3(T.rotation(), T.translation() + Eigen::Vector3d(0, 0, s * d)));
    }
  }
  for (AlignmentType type : {AlignmentType::kSe3, AlignmentType::kPosYaw}) {
    EvaluationOptions opt;
    opt.align = type;
    opt.association.max_dt_ns = 100'000;
    const EvaluationResult r = evaluateTrajectory(gt, est, opt).value();
    EXPECT_EQ(r.t_ns.size(), 300u);
    EXPECT_NEAR(r.ate.translation.rmse, d, 1e-12) << toString(type);
    EXPECT_NEAR(r.ate.translation.min, d, 1e-12) << toString(type);
    EXPECT_NEAR(r.ate.translation.max, d, 1e-12) << toString(type);
    EXPECT_LT(r.ate.rotation.max, 1e-7) << toString(type);
  }
}

TEST(Ate, OrientationErrorIsTheAngleOfTheRelativeRotation) {
  // Positions exact, every attitude rotated in the body by 2 degrees about a fixed axis.
  const Trajectory gt = wobblyHelix(60);
  const Rot3 dR = Rot3::exp(Eigen::Vector3d(1, 2, -2).normalized() * (2.0 / kRadToDeg));
  Trajectory est;
  for (std::size_t k = 0; k < gt.size(); ++k) {
    est.add(gt.t_ns[k], Pose3(gt.T_w_b[k].rotation() * dR, gt.T_w_b[k].translation()));
  }
  EvaluationOptions opt;
  opt.align = AlignmentType::kSe3;
  const EvaluationResult r = evaluateTrajectory(gt, est, opt).value();
  EXPECT_LT(r.ate.translation.max, 1e-10);
  EXPECT_NEAR(r.ate.rotation.min, 2.0, 1e-9);
  EXPECT_NEAR(r.ate.rotation.max, 2.0, 1e-9);
}

// ---- RPE -----------------------------------------------------------------------------------

TEST(Rpe, SegmentLengthsAreTruncatedToCentimetres) {
  const std::vector<double> L = rpeLengths(57.369, RpeOptions{});
  ASSERT_EQ(L.size(), 5u);
  const double expected[] = {5.73, 11.47, 17.21, 22.94, 28.68};
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(L[k], expected[k], 1e-12) << k;
  RpeOptions fixed;
  fixed.lengths_m = {7.0, 8.0};
  EXPECT_EQ(rpeLengths(57.369, fixed), (std::vector<double>{7.0, 8.0}));
}

// Straight truth along x with step h; the estimate moves h forward in its own x and then
// yaws by κ at every step (a constant yaw-rate bias). Over n steps the estimate's relative
// pose is (Rz(nκ), h Σ_{m<n} (cos mκ, sin mκ, 0)) and the truth's (I, (n h, 0, 0)), so
//   rotation error = n κ,   translation error = h ‖(C_n - n, S_n)‖,
// with C_n = sin(nκ/2) cos((n-1)κ/2) / sin(κ/2), S_n = sin(nκ/2) sin((n-1)κ/2) / sin(κ/2).
TEST(Rpe, YawDriftGivesTheClosedFormError) {
  const double h = 0.125, kappa = 0.002;
  const int N = 1001;  // path 125 m: every length below is exact in binary
  Trajectory gt, est;
  Pose3 T_est;
  for (int k = 0; k < N; ++k) {
    const std::int64_t t = 1'000'000'000LL + k * 50'000'000LL;
    gt.add(t, Pose3(Rot3(), Eigen::Vector3d(k * h, 0, 0)));
    est.add(t, T_est);
    T_est = T_est * Pose3(Rot3(), Eigen::Vector3d(h, 0, 0)) *
            Pose3(Rot3::fromYawPitchRoll(kappa, 0, 0), Eigen::Vector3d::Zero());
  }
  const EvaluationResult r = evaluateTrajectory(gt, est).value();
  EXPECT_DOUBLE_EQ(r.path_length_m, 125.0);
  ASSERT_EQ(r.rpe.size(), 5u);
  for (const RpeSegment& seg : r.rpe) {
    const int n_full = static_cast<int>(std::lround(seg.length_m / h));
    EXPECT_DOUBLE_EQ(seg.length_m, n_full * h);
    // Every start with a full segment ahead pairs with exactly n_full steps; near the end the
    // partner may be up to 0.2 L short, as in rpg_trajectory_evaluation.
    std::size_t full = 0;
    ASSERT_GT(seg.pairs, 0u);
    for (std::size_t p = 0; p < seg.pairs; ++p) {
      const int n = static_cast<int>(seg.last[p] - seg.first[p]);
      if (static_cast<int>(seg.first[p]) + n_full <= N - 1) {
        EXPECT_EQ(n, n_full);
        ++full;
      } else {
        EXPECT_GT(n, 0.8 * n_full);
      }
      const double C =
          std::sin(n * kappa / 2) * std::cos((n - 1) * kappa / 2) / std::sin(kappa / 2);
      const double S =
          std::sin(n * kappa / 2) * std::sin((n - 1) * kappa / 2) / std::sin(kappa / 2);
      const double trans = h * std::hypot(C - n, S);
      EXPECT_NEAR(seg.translation_m[p], trans, 1e-9);
      EXPECT_NEAR(seg.translation_pct[p], 100.0 * trans / seg.length_m, 1e-8);
      EXPECT_NEAR(seg.rotation_deg[p], n * kappa * kRadToDeg, 1e-9);
    }
    EXPECT_EQ(full, static_cast<std::size_t>(N - n_full));
    // A start i without a full segment pairs with the last pose if that is less than 0.2 L
    // short (strictly): i < N - 1 - 0.8 n_full, so N - 1 - 0.8 n_full starts in all.
    EXPECT_EQ(seg.pairs, static_cast<std::size_t>(N - 1 - 4 * n_full / 5));
  }
}

TEST(Rpe, ScaleDriftIsAPercentageAndSim3ScaleIsApplied) {
  // The estimate is 2% too long: RPE is 2% of every full segment with a rigid alignment,
  // and zero after sim3, whose scale multiplies the estimate's relative translations.
  const Trajectory gt = wobblyHelix(800);
  Trajectory est;
  for (std::size_t k = 0; k < gt.size(); ++k) {
    est.add(gt.t_ns[k], Pose3(gt.T_w_b[k].rotation(), 1.02 * gt.T_w_b[k].translation()));
  }
  EvaluationOptions opt;
  opt.align = AlignmentType::kSe3;
  opt.rpe.lengths_m = {2.0, 4.0};
  opt.rpe.max_length_deviation = 0.02;  // keeps the segments within 2% of L
  const EvaluationResult rigid = evaluateTrajectory(gt, est, opt).value();
  for (const RpeSegment& seg : rigid.rpe) {
    ASSERT_GT(seg.pairs, 100u);
    for (std::size_t p = 0; p < seg.pairs; ++p) {
      const double chord =
          (gt.T_w_b[seg.last[p]].translation() - gt.T_w_b[seg.first[p]].translation()).norm();
      EXPECT_NEAR(seg.translation_m[p], 0.02 * chord, 1e-12);
      EXPECT_NEAR(seg.rotation_deg[p], 0.0, 1e-9);
    }
  }
  opt.align = AlignmentType::kSim3;
  const EvaluationResult sim3 = evaluateTrajectory(gt, est, opt).value();
  EXPECT_NEAR(sim3.alignment.scale, 1.0 / 1.02, 1e-12);
  for (const RpeSegment& seg : sim3.rpe) EXPECT_LT(seg.translation.max, 1e-12);
}

TEST(Rpe, RigidAlignmentDoesNotChangeRelativeErrors) {
  const Trajectory gt = wobblyHelix(400);
  Trajectory est;
  const Rot3 R = Rot3::exp(Eigen::Vector3d(0.1, 0.2, 0.3));
  for (std::size_t k = 0; k < gt.size(); ++k) {
    const Pose3 noisy(gt.T_w_b[k].rotation() * Rot3::exp(Eigen::Vector3d(0.01, 0, 0) * std::sin(k)),
                      gt.T_w_b[k].translation() + Eigen::Vector3d(0.02 * std::cos(0.3 * k), 0, 0));
    est.add(gt.t_ns[k], unalign(noisy, R, Eigen::Vector3d(1, 2, 3), 1.0));
  }
  EvaluationOptions a, b;
  a.align = AlignmentType::kSe3;
  b.align = AlignmentType::kNone;
  const EvaluationResult ra = evaluateTrajectory(gt, est, a).value();
  const EvaluationResult rb = evaluateTrajectory(gt, est, b).value();
  ASSERT_EQ(ra.rpe.size(), rb.rpe.size());
  for (std::size_t s = 0; s < ra.rpe.size(); ++s) {
    EXPECT_GT(ra.rpe[s].pairs, 0u);
    EXPECT_NEAR(ra.rpe[s].translation.rmse, rb.rpe[s].translation.rmse, 1e-12);
    EXPECT_NEAR(ra.rpe[s].rotation.rmse, rb.rpe[s].rotation.rmse, 1e-9);
  }
}

// ---- evaluation and report -----------------------------------------------------------------

TEST(Evaluation, FailsWithoutOverlap) {
  const Trajectory gt = wobblyHelix(10, 0);
  const Trajectory est = wobblyHelix(10, 100'000'000'000LL);
  const Expected<EvaluationResult> r = evaluateTrajectory(gt, est);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("0 of 10"), std::string::npos) << r.status().message();
}

// Minimal XML well-formedness: every element closes in order, attributes are quoted.
bool wellFormedXml(const std::string& s, std::string* why) {
  std::vector<std::string> open;
  std::size_t i = 0;
  while ((i = s.find('<', i)) != std::string::npos) {
    const std::size_t end = s.find('>', i);
    if (end == std::string::npos) return *why = "unterminated tag", false;
    const std::string tag = s.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.empty()) return *why = "empty tag", false;
    if (tag[0] == '?' || tag[0] == '!') continue;
    std::size_t quotes = 0;
    for (char c : tag) quotes += c == '"';
    if (quotes % 2 != 0) return *why = "unbalanced quotes in <" + tag + ">", false;
    if (tag[0] == '/') {
      if (open.empty() || open.back() != tag.substr(1)) return *why = "bad close " + tag, false;
      open.pop_back();
      continue;
    }
    if (tag.back() == '/') continue;
    open.push_back(tag.substr(0, tag.find_first_of(" \n")));
  }
  if (!open.empty()) return *why = "unclosed <" + open.back() + ">", false;
  return true;
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t i = s.find(what); i != std::string::npos; i = s.find(what, i + 1)) ++n;
  return n;
}

TEST(Report, JsonCsvAndSvgPlots) {
  const Trajectory gt = wobblyHelix(300);
  Trajectory est;
  for (std::size_t k = 0; k < gt.size(); ++k) {
    est.add(gt.t_ns[k] + 2'000'000,
            unalign(Pose3(gt.T_w_b[k].rotation(),
                          gt.T_w_b[k].translation() + Eigen::Vector3d(0, 0.001 * k, 0)),
                    Rot3::fromYawPitchRoll(0.5, 0, 0), Eigen::Vector3d(1, 1, 0), 1.0));
  }
  const EvaluationResult r = evaluateTrajectory(gt, est).value();
  ReportContext ctx;
  ctx.groundtruth_path = "gt \"quoted\".csv";
  const std::string json = summaryJson(r, ctx);
  for (const char* key :
       {"\"ate_rmse_m\": ", "\"ate_mean_m\": ", "\"ate_median_m\": ", "\"ate_max_m\": ",
        "\"pairs\": 300", "\"align\": \"posyaw\"", "\"rot_rmse_deg\": ",
        "\"rpe\": [{\"length_m\": ", "\"rpe_trans_mean_pct\": ", "\"gt \\\"quoted\\\".csv\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  EXPECT_EQ(json.front(), '{');
  EXPECT_EQ(json.back(), '}');
  EXPECT_EQ(count(json, "{"), count(json, "}"));
  EXPECT_EQ(json.find("nan"), std::string::npos);

  const std::string csv = perPoseCsv(r);
  EXPECT_EQ(count(csv, "\n"), 301u);
  std::istringstream rows(csv);
  std::string header, first;
  std::getline(rows, header);
  std::getline(rows, first);
  EXPECT_EQ(first.rfind(std::to_string(est.t_ns[0]) + ",", 0), 0u) << first;

  std::string why;
  const std::string top = topViewSvg(r);
  EXPECT_TRUE(wellFormedXml(top, &why)) << why;
  EXPECT_EQ(count(top, "<polyline"), 2u);
  EXPECT_NE(top.find("<svg xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
  const std::string err = errorOverTimeSvg(r);
  EXPECT_TRUE(wellFormedXml(err, &why)) << why;
  EXPECT_EQ(count(err, "<polyline"), 2u);  // the error and its RMSE line
  EXPECT_FALSE(wellFormedXml("<svg><g></svg>", &why));

  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "canopy_eval_report";
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(writeReport(r, ctx, (dir / "sub").string()).isOk());
  for (const char* f : {"summary.json", "errors.csv", "trajectory_top.svg", "error_over_time.svg",
                        "aligned_estimate.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "sub" / f)) << f;
  }
  // The aligned estimate file reads back onto the truth up to the constructed drift.
  const Expected<Trajectory> aligned =
      readTrajectory((dir / "sub" / "aligned_estimate.txt").string());
  ASSERT_TRUE(aligned.isOk()) << aligned.status().toString();
  EXPECT_EQ(aligned->size(), 300u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace canopy::eval
