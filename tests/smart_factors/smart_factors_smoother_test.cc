// Smart factors in the fixed-lag smoother (needs core/smoother): smart factors on leaving
// poses taken into the prior by the marginalization, and the GTSAM #595 class of
// degenerate smart factors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <unordered_set>
#include <vector>

#include "core/batch/batch_solver.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/smoother/fixed_lag_smoother.h"
#include "smart_factors/smart_stereo_factor.h"
#include "smart_factors/stereo_projection_factor.h"
#include "tests/smart_factors/scene.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

constexpr std::int64_t kSecond = 1000000000;

// Every key of every live factor still has an estimate, and none was marginalized.
::testing::AssertionResult noReferenceToMarginalizedKeys(const FixedLagSmoother& smoother,
                                                         const std::unordered_set<Key>& gone) {
  const Values estimate = smoother.calculateEstimate();
  const FactorGraph& g = smoother.factors();
  for (FactorSlot s = 0; s < g.numSlots(); ++s) {
    const NonlinearFactor* f = g.at(s);
    if (f == nullptr) continue;
    for (Key k : f->keys()) {
      if (gone.count(k) != 0 || !estimate.exists(k))
        return ::testing::AssertionFailure() << "slot " << s << " references " << k;
    }
  }
  return ::testing::AssertionSuccess();
}

// A landmark seen by every keyframe while the window (4 keyframes) slides over 12: its smart
// factor grows by one observation per keyframe; when one of its poses is about to leave it
// is not extended (the marginalization takes it whole into the prior) and a new one starts.
// The result must stay close to the batch solution with the landmark as an explicit
// variable.
TEST(SmartFactorsSmoother, SmartFactorsLeaveWithTheWindow) {
  for (auto mode :
       {SmartStereoParams::Linearization::kHessian, SmartStereoParams::Linearization::kJacobian}) {
    SCOPED_TRACE(mode == SmartStereoParams::Linearization::kHessian ? "hessian" : "jacobian");
    std::mt19937 rng(51);
    constexpr int kN = 12;
    const test::Scene scene = test::makeScene(rng, kN, 0.5);
    const Values initial = test::poseValues(rng, scene, 0.01);
    const NoiseModel odo_noise = NoiseModel::isotropic(6, 0.01).value();
    std::vector<Pose3> odometry;
    for (int k = 1; k < kN; ++k) {
      odometry.push_back(Pose3::between(scene.T_w_b[k - 1], scene.T_w_b[k])
                             .boxplus(test::randomVector<6>(rng, 0.005)));
    }
    SmartStereoParams params;
    params.linearization = mode;

    FixedLagSmootherOptions options;
    options.lag_ns = 3 * kSecond;
    FixedLagSmoother smoother(options);
    std::unordered_set<Key> gone;
    FactorSlot live = 0;
    bool has_live = false;
    int frozen = 0;
    std::vector<int> segment(kN, 0);  // which smart factor observed keyframe k
    int segments = 0;
    for (int k = 0; k < kN; ++k) {
      const KeyTimestamps stamp = {{X(k), k * kSecond}};
      FactorGraph new_factors;
      std::vector<FactorSlot> remove;
      const std::vector<Key> leaving = smoother.keysLeaving(stamp);
      bool live_leaves = false;
      if (has_live) {
        for (Key key : smoother.factors().at(live)->keys()) {
          live_leaves = live_leaves || std::count(leaving.begin(), leaving.end(), key) > 0;
        }
      }
    const StereoObservation obs{X(k), scene.measured[k]};
      std::unique_ptr<SmartStereoFactor> smart;
      if (has_live && !live_leaves) {
        const auto* f = static_cast<const SmartStereoFactor*>(smoother.factors().at(live));
        smart = f->withObservation(obs).value();
        remove.push_back(live);
      } else {
        smart = SmartStereoFactor::create({obs}, scene.camera, params).value();
        ++segments;
      }
      segment[k] = segments - 1;
      const std::size_t smart_index = new_factors.size();
      new_factors.add(std::move(smart));
      if (k == 0) {
        new_factors.emplace<PriorFactor<Pose3>>(X(0), initial.at<Pose3>(X(0)), odo_noise);
      } else {
        new_factors.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), odometry[k - 1], odo_noise);
      }
      // The new pose is predicted by odometry from the current estimate, as a back end would.
      Values new_values;
      Pose3 predicted = initial.at<Pose3>(X(0));
      if (k > 0) {
        Pose3 previous;
        ASSERT_TRUE(smoother.calculateEstimate(X(k - 1), &previous).isOk());
        predicted = previous * odometry[k - 1];
      }
      ASSERT_TRUE(new_values.insert(X(k), predicted).isOk());
      const FixedLagResult r = smoother.update(std::move(new_factors), new_values, stamp, remove);
      ASSERT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
      if (live_leaves) {
        // The factor that was not extended went with its pose.
        EXPECT_EQ(std::count(r.removed_factor_slots.begin(), r.removed_factor_slots.end(), live), 1)
            << "keyframe " << k;
        ++frozen;
      }
      live = r.new_factor_slots[smart_index];
      has_live = true;
      for (Key key : r.marginalized_keys) gone.insert(key);
      EXPECT_EQ(std::vector<Key>(r.marginalized_keys), leaving) << "keyframe " << k;
      ASSERT_TRUE(noReferenceToMarginalizedKeys(smoother, gone)) << "keyframe " << k;
    }
    EXPECT_EQ(gone.size(), static_cast<std::size_t>(kN - 4));
    EXPECT_GE(frozen, 2);

    // Batch references: (a) one explicit landmark, as the issue asks; (b) one explicit
    // landmark per smart factor segment, the problem the smoother actually solves (a track
    // whose factor left with the window continues as a new, independent smart factor).
    const Values estimate = smoother.calculateEstimate();
    for (const bool split : {false, true}) {
      FactorGraph batch;
      Values batch_values = initial;
      batch.emplace<PriorFactor<Pose3>>(X(0), initial.at<Pose3>(X(0)), odo_noise);
      for (int k = 0; k < kN; ++k) {
        if (k > 0) batch.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), odometry[k - 1], odo_noise);
        const Key l = L(split ? segment[k] : 0);
        if (!batch_values.exists(l)) {
          const Eigen::Vector3d p0 = scene.landmark + Eigen::Vector3d(0.05, -0.05, 0.1);
          ASSERT_TRUE(batch_values.insert(l, p0).isOk());
        }
        batch.emplace<StereoProjectionFactor>(X(k), l, scene.measured[k], scene.camera,
                                              NoiseModel::isotropic(3, 1.0).value());
      }
      BatchOptions bo;
      bo.relative_error_tol = 1e-12;
      bo.absolute_error_tol = 1e-12;
      const BatchSummary bs = optimizeBatch(batch, bo, &batch_values);
      ASSERT_TRUE(bs.status.isOk()) << bs.toString();
      double max_dt = 0.0, max_dR = 0.0, truth_dt = 0.0;
      for (int k = kN - 4; k < kN; ++k) {
        const Pose3& a = estimate.at<Pose3>(X(k));
        const Pose3& b = batch_values.at<Pose3>(X(k));
        max_dt = std::max(max_dt, (a.translation() - b.translation()).norm());
        max_dR = std::max(max_dR, a.rotation().boxminus(b.rotation()).norm());
        truth_dt = std::max(truth_dt, (scene.T_w_b[k].translation() - b.translation()).norm());
      }
      std::printf(
          "{\"test\": \"freeze_marginalize\", \"mode\": \"%s\", \"reference\": \"%s\", "
          "\"frozen\": %d, \"max_translation_diff_m\": %.3g, "
          "\"max_rotation_diff_rad\": %.3g, \"batch_vs_truth_m\": %.3g}\n",
          mode == SmartStereoParams::Linearization::kHessian ? "hessian" : "jacobian",
          split ? "landmark per segment" : "one landmark", frozen, max_dt, max_dR, truth_dt);
      if (split) {
        // Only the fixed linearization points of the marginal factors differ.
        EXPECT_LT(max_dt, 5e-4);
        EXPECT_LT(max_dR, 2e-4);
      } else {
        // Splitting the track loses the constraint between segments: well within the
        // estimate's own error against the truth.
        EXPECT_LT(max_dt, 0.5 * truth_dt);
        EXPECT_LT(max_dt, 0.02);
        EXPECT_LT(max_dR, 0.01);
      }
    }
  }
}

// The landmark of SmartFactorsLeaveWithTheWindow kept through the window edge (issue 16 §1,
// the back end's landmark_continuity): when a pose of its smart factor is about to leave,
// the factor becomes the explicit landmark L(0) (SmartStereoFactor::addProjectionFactors, at
// the factor's triangulation) in the same update that removes it; later observations are
// projection factors on L(0), which is re-stamped with each. One landmark, as in the batch
// reference: the smoother must agree with it to well under a millimetre (the split track
// above is 1.1 cm from it), with only the marginals' linearization points between them.
TEST(SmartFactorsSmoother, LandmarkThroughTheWindowEdgeEqualsOneLandmarkBatch) {
  for (auto mode :
       {SmartStereoParams::Linearization::kHessian, SmartStereoParams::Linearization::kJacobian}) {
    SCOPED_TRACE(mode == SmartStereoParams::Linearization::kHessian ? "hessian" : "jacobian");
    std::mt19937 rng(51);
    constexpr int kN = 12;
    const test::Scene scene = test::makeScene(rng, kN, 0.5);
    const Values initial = test::poseValues(rng, scene, 0.01);
    const NoiseModel odo_noise = NoiseModel::isotropic(6, 0.01).value();
    std::vector<Pose3> odometry;
    for (int k = 1; k < kN; ++k) {
      odometry.push_back(Pose3::between(scene.T_w_b[k - 1], scene.T_w_b[k])
                             .boxplus(test::randomVector<6>(rng, 0.005)));
    }
    SmartStereoParams params;
    params.linearization = mode;
    params.robust = RobustLoss::huber(2.0);
    const NoiseModel pixel = observationNoise(params).value();

    FixedLagSmootherOptions options;
    options.lag_ns = 3 * kSecond;
    options.isam2.relinearize_threshold = 1e-3;
    options.isam2.relinearize_skip = 1;
    // Relinearized freely: frozen, L stays at its triangulation of the window edge (5 mm from
    // the batch point here, and the poses 1.7 mm); this test is about the structure (one
    // landmark), not the marginal linearization policy.
    options.marginal_linearization = MarginalLinearization::kFree;
    FixedLagSmoother smoother(options);
    std::optional<FactorSlot> smart_slot;
    bool converted = false;
    for (int k = 0; k < kN; ++k) {
      const std::int64_t t = k * kSecond;
      KeyTimestamps stamp = {{X(k), t}};
      FactorGraph new_factors;
      Values new_values;
      std::vector<FactorSlot> remove;
      const std::vector<Key> leaving = smoother.keysLeaving(stamp);
      const StereoObservation obs{X(k), scene.measured[k]};
      if (converted) {
        new_factors.emplace<StereoProjectionFactor>(X(k), L(0), scene.measured[k], scene.camera,
                                                    pixel);
        stamp[L(0)] = t;
      } else if (smart_slot) {
        const auto* f = static_cast<const SmartStereoFactor*>(smoother.factors().at(*smart_slot));
        const bool at_edge = std::any_of(f->keys().begin(), f->keys().end(), [&](Key key) {
          return std::count(leaving.begin(), leaving.end(), key) > 0;
        });
        if (at_edge) {
          ASSERT_EQ(f->triangulate(smoother.estimate()).value(), SmartStereoFactor::State::kValid);
          ASSERT_TRUE(new_values.insert(L(0), f->point()).isOk());
          f->addProjectionFactors(L(0), &new_factors);
          new_factors.emplace<StereoProjectionFactor>(X(k), L(0), scene.measured[k], scene.camera,
                                                      pixel);
          stamp[L(0)] = t;
          remove.push_back(*smart_slot);
          converted = true;
        } else {
          new_factors.add(f->withObservation(obs).value());
          remove.push_back(*smart_slot);
        }
      } else {
        new_factors.add(SmartStereoFactor::create({obs}, scene.camera, params).value());
      }
      const bool smart_added = !converted;
      if (k == 0) {
        new_factors.emplace<PriorFactor<Pose3>>(X(0), initial.at<Pose3>(X(0)), odo_noise);
      } else {
        new_factors.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), odometry[k - 1], odo_noise);
      }
      Pose3 predicted = initial.at<Pose3>(X(0));
      if (k > 0) predicted = smoother.estimate().at<Pose3>(X(k - 1)) * odometry[k - 1];
      ASSERT_TRUE(new_values.insert(X(k), predicted).isOk());
      const FixedLagResult r = smoother.update(std::move(new_factors), new_values, stamp, remove);
      ASSERT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
      EXPECT_FALSE(r.forced_leaves) << "keyframe " << k;
      // No smart factor ever goes into the marginal: its pose leaves after the conversion.
      EXPECT_TRUE(r.removed_factor_slots.empty() || converted) << "keyframe " << k;
      if (smart_added) smart_slot = r.new_factor_slots[0];
      EXPECT_EQ(std::count(r.marginalized_keys.begin(), r.marginalized_keys.end(), L(0)), 0);
    }
    ASSERT_TRUE(converted);
    EXPECT_EQ(smoother.timestamps().at(L(0)), (kN - 1) * kSecond);

    // The batch reference: the whole track on one explicit landmark.
    FactorGraph batch;
    Values batch_values = initial;
    batch.emplace<PriorFactor<Pose3>>(X(0), initial.at<Pose3>(X(0)), odo_noise);
    const Eigen::Vector3d p0 = scene.landmark + Eigen::Vector3d(0.05, -0.05, 0.1);
    ASSERT_TRUE(batch_values.insert(L(0), p0).isOk());
    for (int k = 0; k < kN; ++k) {
      if (k > 0) batch.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), odometry[k - 1], odo_noise);
      batch.emplace<StereoProjectionFactor>(X(k), L(0), scene.measured[k], scene.camera, pixel);
    }
    BatchOptions bo;
    bo.relative_error_tol = 1e-12;
    bo.absolute_error_tol = 1e-12;
    const BatchSummary bs = optimizeBatch(batch, bo, &batch_values);
    ASSERT_TRUE(bs.status.isOk()) << bs.toString();
    const Values& estimate = smoother.estimate();
    double max_dt = 0.0, max_dR = 0.0;
    for (int k = kN - 4; k < kN; ++k) {
      const Pose3& a = estimate.at<Pose3>(X(k));
      const Pose3& b = batch_values.at<Pose3>(X(k));
      max_dt = std::max(max_dt, (a.translation() - b.translation()).norm());
      max_dR = std::max(max_dR, a.rotation().boxminus(b.rotation()).norm());
    }
    const double dl =
        (estimate.at<Eigen::Vector3d>(L(0)) - batch_values.at<Eigen::Vector3d>(L(0))).norm();
    std::printf(
        "{\"test\": \"landmark_continuity\", \"mode\": \"%s\", \"max_translation_diff_m\": "
        "%.3g, \"max_rotation_diff_rad\": %.3g, \"landmark_diff_m\": %.3g}\n",
        mode == SmartStereoParams::Linearization::kHessian ? "hessian" : "jacobian", max_dt,
        max_dR, dl);
    EXPECT_LT(max_dt, 1e-3);
    EXPECT_LT(max_dR, 5e-4);
    EXPECT_LT(dl, 1e-3);
  }
}

// A smart factor's projection factors are its explicit-landmark problem: at the triangulated
// point their errors sum to the factor's error (same measurement rule, noise and robust
// loss), mono and small-disparity observations included.
TEST(SmartFactorsSmoother, ProjectionFactorsSumToTheSmartFactorError) {
  std::mt19937 rng(54);
  const test::Scene scene = test::makeScene(rng, 6, 0.5);
  std::vector<StereoObservation> obs;
  for (int k = 0; k < 6; ++k) obs.push_back({X(k), scene.measured[k]});
  obs[1].z[1] = std::numeric_limits<double>::quiet_NaN();  // mono
  obs[2].z[1] = obs[2].z[0] - 0.2;                         // below min_disparity: used as mono
  obs[3].z += Eigen::Vector3d(3.0, 3.0, -2.0);             // in the Huber tail
  SmartStereoParams params;
  params.robust = RobustLoss::huber(1.0);
  const auto f = SmartStereoFactor::create(obs, scene.camera, params).value();
  const Values poses = test::poseValues(rng, scene, 0.002);
  ASSERT_EQ(f->triangulate(poses).value(), SmartStereoFactor::State::kValid);
  double smart_error = 0.0;
  ASSERT_TRUE(f->error(poses, &smart_error).isOk());
  FactorGraph g;
  f->addProjectionFactors(L(7), &g);
  ASSERT_EQ(g.size(), obs.size());
  Values values = poses;
  ASSERT_TRUE(values.insert(L(7), f->point()).isOk());
  double sum = 0.0;
  for (FactorSlot s = 0; s < g.numSlots(); ++s) {
    EXPECT_EQ(g.at(s)->keys(), (std::vector<Key>{obs[s].pose, L(7)}));
    double e = 0.0;
    ASSERT_TRUE(g.at(s)->error(values, &e).isOk());
    sum += e;
  }
  EXPECT_GT(smart_error, 1.0);  // the Huber tail is reached
  EXPECT_NEAR(sum, smart_error, 1e-12 * smart_error);
}

// GTSAM #595 (InconsistentEliminationRequested from Marginals after smart factors without
// measurements were added to the fixed-lag smoother): a smart factor without observations
// is refused at creation; ones with a single observation (mono: degenerate; stereo: no pose
// information) carry no information, so the update must succeed and every marginal
// covariance must be computed, and equal what it was before they were added.
std::string stateOf(const FixedLagSmoother& smoother) {
  std::ostringstream out;
  smoother.writeState(&out);
  return out.str();
}

// A track extended in place each keyframe (SmartStereoFactor::addObservation, named in the
// update's extended_factor_keys) gives what swapping in the extended factor through
// remove/add gives, up to the order of floating-point sums (slots differ); a failed update
// with an extension, taken back, leaves the smoother bit for bit as it was, and so does a
// refused extension.
TEST(SmartFactorsSmoother, ExtensionInPlaceEqualsRemoveAndAdd) {
  std::mt19937 rng(53);
  constexpr int kN = 10;
  const test::Scene scene = test::makeScene(rng, kN, 0.5);
  const Values initial = test::poseValues(rng, scene, 0.01);
  const NoiseModel odo_noise = NoiseModel::isotropic(6, 0.01).value();
  std::vector<Pose3> odometry;
  for (int k = 1; k < kN; ++k) {
    odometry.push_back(Pose3::between(scene.T_w_b[k - 1], scene.T_w_b[k])
                           .boxplus(test::randomVector<6>(rng, 0.005)));
  }
  FixedLagSmootherOptions options;
  options.lag_ns = 100 * kSecond;  // the track never leaves
  FixedLagSmoother swapped(options), in_place(options);
  FactorSlot swapped_slot = 0, in_place_slot = 0;
  for (int k = 0; k < kN; ++k) {
    const KeyTimestamps stamp = {{X(k), k * kSecond}};
    const StereoObservation obs{X(k), scene.measured[k]};
    auto common = [&](FactorGraph* g, Values* v, const FixedLagSmoother& sm) {
      Pose3 predicted = initial.at<Pose3>(X(0));
      if (k == 0) {
        g->emplace<PriorFactor<Pose3>>(X(0), predicted, odo_noise);
      } else {
        g->emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), odometry[k - 1], odo_noise);
        predicted = sm.estimate().at<Pose3>(X(k - 1)) * odometry[k - 1];
      }
      ASSERT_TRUE(v->insert(X(k), predicted).isOk());
    };
    // The reference: the extended factor swapped in.
    FactorGraph g1;
    Values v1;
    common(&g1, &v1, swapped);
    std::vector<FactorSlot> remove;
    if (k == 0) {
      g1.add(SmartStereoFactor::create({obs}, scene.camera).value());
    } else {
      const auto* f = static_cast<const SmartStereoFactor*>(swapped.factors().at(swapped_slot));
      g1.add(f->withObservation(obs).value());
      remove.push_back(swapped_slot);
    }
    const FixedLagResult r1 = swapped.update(std::move(g1), v1, stamp, remove);
    ASSERT_TRUE(r1.status.isOk()) << "keyframe " << k << ": " << r1.status.toString();
    swapped_slot = r1.new_factor_slots[1];

    // In place.
    if (k == 0) {
      FactorGraph g2;
      Values v2;
      common(&g2, &v2, in_place);
      g2.add(SmartStereoFactor::create({obs}, scene.camera).value());
      const FixedLagResult r2 = in_place.update(std::move(g2), v2, stamp);
      ASSERT_TRUE(r2.status.isOk()) << r2.status.toString();
      in_place_slot = r2.new_factor_slots[1];
      continue;
    }
    auto* f = static_cast<SmartStereoFactor*>(in_place.mutableFactor(in_place_slot));
    const std::vector<std::pair<FactorSlot, Key>> extended = {{in_place_slot, X(k)}};
    if (k == 5) {
      // A failing update (a new factor on a key without a value) with the extension.
      const std::string before = stateOf(in_place);
      FactorGraph bad;
      Values v2;
      common(&bad, &v2, in_place);
      bad.emplace<BetweenFactor<Pose3>>(X(k), X(99), odometry[0], odo_noise);
      ASSERT_TRUE(f->addObservation(obs).isOk());
      const FixedLagResult r = in_place.update(std::move(bad), v2, stamp, {}, extended);
      EXPECT_EQ(r.status.code(), StatusCode::kNotFound) << r.status.toString();
      f->undoAddObservation();
      EXPECT_EQ(stateOf(in_place), before);
      // Refused extensions: a key the factor already had, and one it does not have.
      FactorGraph g3;
      Values v3;
      common(&g3, &v3, in_place);
      const FixedLagResult r3 =
          in_place.update(std::move(g3), v3, stamp, {}, {{in_place_slot, X(0)}});
      EXPECT_EQ(r3.status.code(), StatusCode::kInvalidArgument) << r3.status.toString();
      FactorGraph g4;
      Values v4;
      common(&g4, &v4, in_place);
      const FixedLagResult r4 = in_place.update(std::move(g4), v4, stamp, {}, extended);
      EXPECT_EQ(r4.status.code(), StatusCode::kInvalidArgument) << r4.status.toString();
      EXPECT_EQ(stateOf(in_place), before);
    }
    FactorGraph g2;
    Values v2;
    common(&g2, &v2, in_place);
    ASSERT_TRUE(f->addObservation(obs).isOk());
    const FixedLagResult r2 = in_place.update(std::move(g2), v2, stamp, {}, extended);
    ASSERT_TRUE(r2.status.isOk()) << "keyframe " << k << ": " << r2.status.toString();
    EXPECT_EQ(in_place.factors().at(in_place_slot)->keys(),
              swapped.factors().at(swapped_slot)->keys());
    for (int j = 0; j <= k; ++j) {
      const Pose3& a = swapped.estimate().at<Pose3>(X(j));
      const Pose3& b = in_place.estimate().at<Pose3>(X(j));
      EXPECT_LT(a.boxminus(b).norm(), 1e-9) << "keyframe " << k << ", pose " << j;
    }
    EXPECT_EQ(r2.isam2.variables_reeliminated, r1.isam2.variables_reeliminated) << k;
    EXPECT_EQ(r2.isam2.factors_recalculated, r1.isam2.factors_recalculated) << k;
  }
  EXPECT_EQ(in_place.factors().at(in_place_slot)->keys().size(), static_cast<std::size_t>(kN));
}

TEST(SmartFactorsSmoother, EmptyAndSingleObservationSmartFactors) {
  for (auto degeneracy : {SmartStereoParams::Degeneracy::kZeroFactor,
                          SmartStereoParams::Degeneracy::kNoInformation}) {
    for (auto mode : {SmartStereoParams::Linearization::kHessian,
                      SmartStereoParams::Linearization::kJacobian}) {
      SCOPED_TRACE(std::string(degeneracy == SmartStereoParams::Degeneracy::kZeroFactor
                                   ? "zero factor"
                                   : "no information") +
                   (mode == SmartStereoParams::Linearization::kHessian ? ", Hessian" : ", Jacobian"));
      SmartStereoParams params;
      params.degeneracy = degeneracy;
      params.linearization = mode;
      std::mt19937 rng(52);
      const test::Scene scene = test::makeScene(rng, 3, 0.5, {1});
      FixedLagSmootherOptions options;
      options.lag_ns = 10 * kSecond;
      FixedLagSmoother smoother(options);
      const NoiseModel noise = NoiseModel::isotropic(6, 0.05).value();
      FactorGraph g0;
      g0.emplace<PriorFactor<Pose3>>(X(0), scene.T_w_b[0], noise);
      g0.emplace<BetweenFactor<Pose3>>(X(0), X(1), Pose3::between(scene.T_w_b[0], scene.T_w_b[1]),
                                       noise);
      Values v0;
      ASSERT_TRUE(v0.insert(X(0), scene.T_w_b[0]).isOk());
      ASSERT_TRUE(v0.insert(X(1), scene.T_w_b[1]).isOk());
      ASSERT_TRUE(smoother.update(std::move(g0), v0, {{X(0), 0}, {X(1), kSecond}}).status.isOk());
      std::map<Key, Eigen::MatrixXd> before;
      for (Key k : {X(0), X(1)}) ASSERT_TRUE(smoother.marginalCovariance(k, &before[k]).isOk());

      // No observations: refused at creation with a status, so it never reaches the smoother.
      const auto empty = SmartStereoFactor::create({}, scene.camera, params);
      ASSERT_FALSE(empty.isOk());
      EXPECT_EQ(empty.status().code(), StatusCode::kInvalidArgument);
      FactorGraph g1;
      g1.add(SmartStereoFactor::create({{X(1), scene.measured[1]}}, scene.camera, params).value());
      g1.add(SmartStereoFactor::create({{X(0), scene.measured[0]}}, scene.camera, params).value());
      const FixedLagResult r = smoother.update(std::move(g1), Values(), {});
      ASSERT_TRUE(r.status.isOk()) << r.status.toString();
      EXPECT_EQ(smoother.isam2().checkInvariants(), "");
      for (Key k : {X(0), X(1)}) {
        Eigen::MatrixXd cov;
        const Status st = smoother.marginalCovariance(k, &cov);
        ASSERT_TRUE(st.isOk()) << k << ": " << st.toString();
        ASSERT_EQ(cov.rows(), 6);
        EXPECT_TRUE(cov.allFinite()) << k;
        EXPECT_GT(cov.diagonal().minCoeff(), 0.0) << k;
        EXPECT_LT((cov - before[k]).norm(), 1e-9 * before[k].norm()) << k;
      }
      // Still usable: a further keyframe goes in.
      FactorGraph g2;
      g2.emplace<BetweenFactor<Pose3>>(X(1), X(2), Pose3::between(scene.T_w_b[1], scene.T_w_b[2]),
                                       noise);
      Values v2;
      ASSERT_TRUE(v2.insert(X(2), scene.T_w_b[2]).isOk());
      const FixedLagResult r2 = smoother.update(std::move(g2), v2, {{X(2), 2 * kSecond}});
      EXPECT_TRUE(r2.status.isOk()) << r2.status.toString();
      Eigen::MatrixXd cov;
      EXPECT_TRUE(smoother.marginalCovariance(X(2), &cov).isOk());
    }
  }
}

}  // namespace
}  // namespace canopy
