// FeatureTracker and StereoMatcher on synthetic images: a smooth random texture translated by
// known sub-pixel shifts. Tracks must follow the shift, keep their ids, spread over the grid and
// never reuse an id; stereo matches must recover the disparity and honour the range check.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <opencv2/imgproc.hpp>
#include <set>

#include "vio/frontend/feature_tracker.h"
#include "vio/frontend/stereo_matcher.h"

namespace canopy::frontend {
namespace {

// A 8-bit texture with corners at several scales: blurred uniform noise at two scales.
cv::Mat texture(int width, int height) {
  cv::RNG rng(7);
  cv::Mat coarse(height, width, CV_32F), fine(height, width, CV_32F);
  rng.fill(coarse, cv::RNG::UNIFORM, 0.0, 255.0);
  rng.fill(fine, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(coarse, coarse, cv::Size(0, 0), 8.0);
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), 2.5);
  cv::Mat sum = 6.0 * (coarse - 127.5) + 4.0 * (fine - 127.5) + 127.5;
  cv::Mat out;
  sum.convertTo(out, CV_8U);
  return out;
}

// `base` sampled at (x + dx, y + dy): the scene moved by (-dx, -dy) in the image.
cv::Mat shifted(const cv::Mat& base, double dx, double dy, const cv::Size& size) {
  const cv::Matx23d A(1.0, 0.0, dx, 0.0, 1.0, dy);
  cv::Mat out;
  cv::warpAffine(base, out, A, size, cv::INTER_CUBIC | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  return out;
}

const cv::Size kSize(752, 480);
const PinholeIntrinsics kIntrinsics{436.0, 436.0, 364.0, 257.0};

TEST(FeatureTracker, FirstFrameSpreadsFeaturesOverTheGrid) {
  const cv::Mat base = texture(900, 600);
  TrackerParams p;
  FeatureTracker tracker(p, kIntrinsics);
  tracker.process(shifted(base, 50, 50, kSize));
  const std::vector<Feature>& f = tracker.features();
  ASSERT_GT(static_cast<int>(f.size()), p.max_features * 3 / 4);
  EXPECT_LE(static_cast<int>(f.size()), p.max_features);
  const int cells = p.grid_cols * p.grid_rows;
  const int budget = (p.max_features + cells - 1) / cells;
  std::vector<int> count(static_cast<std::size_t>(cells), 0);
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_EQ(f[i].id, static_cast<std::int64_t>(i));
    EXPECT_EQ(f[i].length, 1);
    EXPECT_TRUE(std::isnan(f[i].disparity));
    EXPECT_GE(f[i].px.x, p.border);
    EXPECT_GE(f[i].px.y, p.border);
    const int cx = static_cast<int>(f[i].px.x * p.grid_cols / kSize.width);
    const int cy = static_cast<int>(f[i].px.y * p.grid_rows / kSize.height);
    ++count[static_cast<std::size_t>(cy * p.grid_cols + cx)];
    for (std::size_t j = 0; j < i; ++j) {
      const cv::Point2f d = f[i].px - f[j].px;
      EXPECT_GE(std::sqrt(d.dot(d)), p.min_distance - 1e-4);
    }
  }
  int occupied = 0;
  for (int c : count) {
    EXPECT_LE(c, budget);
    occupied += c > 0;
  }
  EXPECT_GE(occupied, cells - 2) << "features must cover the grid";
}

TEST(FeatureTracker, FollowsTranslationWithStableNeverReusedIds) {
  const cv::Mat base = texture(1000, 700);
  FeatureTracker tracker(TrackerParams(), kIntrinsics);
  double ox = 100.0, oy = 100.0;
  tracker.process(shifted(base, ox, oy, kSize));
  std::set<std::int64_t> seen;
  for (const Feature& f : tracker.features()) seen.insert(f.id);
  int survivors_total = 0;
  std::vector<double> errors;
  for (int k = 1; k <= 12; ++k) {
    std::vector<Feature> before = tracker.features();
    const std::int64_t next_before = tracker.nextId();
    // Image content moves by (-dx, -dy); multiples of 1/32 px, the sub-pixel resolution of
    // cv::warpAffine's interpolation tables.
    const double dx = 2.25 + 0.125 * k, dy = -1.125;
    ox += dx;
    oy += dy;
    tracker.process(shifted(base, ox, oy, kSize));
    const std::vector<Feature>& after = tracker.features();
    for (const Feature& f : after) {
      auto it = std::find_if(before.begin(), before.end(),
                             [&](const Feature& b) { return b.id == f.id; });
      if (it == before.end()) {
        // A new track: an id never handed out before.
        EXPECT_GE(f.id, next_before);
        EXPECT_TRUE(seen.insert(f.id).second) << "id " << f.id << " reused";
        EXPECT_EQ(f.length, 1);
        continue;
      }
      ++survivors_total;
      errors.push_back(std::hypot(f.px.x - (it->px.x - dx), f.px.y - (it->px.y - dy)));

      EXPECT_EQ(f.length, it->length + 1);
    }
    EXPECT_TRUE(tracker.stats().ransac_run);
    EXPECT_EQ(tracker.stats().lost_ransac, 0);
    EXPECT_GE(tracker.stats().tracked, static_cast<int>(before.size()) * 8 / 10) << "frame " << k;
  }
  EXPECT_GT(survivors_total, 1000);
  // OpenCV's KLT works on 8-bit images with fixed-point interpolation weights: a few hundredths
  // of a pixel per frame, unbiased.
  std::sort(errors.begin(), errors.end());
  std::cout << "shift error median " << errors[errors.size() / 2] << " p99 "
            << errors[errors.size() * 99 / 100] << " max " << errors.back() << " px\n";
  EXPECT_LT(errors[errors.size() / 2], 0.08);
  EXPECT_LT(errors[errors.size() * 99 / 100], 0.2);
}

TEST(FeatureTracker, DropsFeaturesOfAnUnrelatedImage) {
  const cv::Mat base = texture(900, 600);
  FeatureTracker tracker(TrackerParams(), kIntrinsics);
  tracker.process(shifted(base, 20, 20, kSize));
  const std::int64_t first_ids = tracker.nextId();
  cv::Mat other = texture(900, 600);
  cv::flip(other, other, -1);
  tracker.process(shifted(other, 70, 40, kSize));
  // Nothing (or almost nothing) can survive the forward-backward check, and new ids start after
  // the old ones.
  EXPECT_LT(tracker.stats().tracked, static_cast<int>(first_ids) / 10);
  for (const Feature& f : tracker.features()) {
    if (f.length == 1) {
      EXPECT_GE(f.id, first_ids);
    }
  }
}

// The image moves by a few pixels (a small camera rotation), except three patches that move
// on their own in three different directions (independently moving objects). The patch features
// are tracked by KLT but cannot share the background's epipolar geometry: RANSAC drops them.
TEST(FeatureTracker, RansacDropsIndependentlyMovingPatches) {
  const cv::Mat base = texture(1000, 700);
  FeatureTracker tracker(TrackerParams(), kIntrinsics);
  const double ox = 100.0, oy = 100.0;
  tracker.process(shifted(base, ox, oy, kSize));
  cv::Mat next = shifted(base, ox + 3.0, oy, kSize);
  const cv::Rect patches[3] = {{40, 40, 170, 170}, {540, 60, 170, 170}, {290, 280, 170, 170}};
  const cv::Point2d extra[3] = {{0.0, 6.0}, {-6.0, -6.0}, {6.0, -3.0}};
  for (int k = 0; k < 3; ++k) {
    const cv::Mat moved = shifted(base, ox + 3.0 + extra[k].x, oy + extra[k].y, kSize);
    moved(patches[k]).copyTo(next(patches[k]));
  }
  auto inPatch = [&](const cv::Point2f& p, int margin) {
    for (const cv::Rect& r : patches) {
      if (p.x >= r.x + margin && p.y >= r.y + margin && p.x < r.x + r.width - margin &&
          p.y < r.y + r.height - margin) {
        return true;
      }
    }
    return false;
  };
  // Features well inside a patch (KLT windows entirely on the patch) and well outside.
  std::set<std::int64_t> patch_ids, background_ids;
  for (const Feature& f : tracker.features()) {
    if (inPatch(f.px, 12)) patch_ids.insert(f.id);
    if (!inPatch(f.px, -25)) background_ids.insert(f.id);
  }
  ASSERT_GE(patch_ids.size(), 15u);
  tracker.process(next);
  ASSERT_TRUE(tracker.stats().ransac_run);
  int patch_kept = 0, background_kept = 0;
  for (const Feature& f : tracker.features()) {
    patch_kept += patch_ids.count(f.id) ? 1 : 0;
    background_kept += background_ids.count(f.id) ? 1 : 0;
  }
  EXPECT_GT(tracker.stats().lost_ransac, 0);
  // At most one patch can happen to agree with the background's epipolar geometry.
  EXPECT_LT(patch_kept, static_cast<int>(patch_ids.size()) / 2)
      << patch_ids.size() << " patch features";
  EXPECT_GE(background_kept, static_cast<int>(background_ids.size()) * 9 / 10);
}

TEST(StereoMatcher, RecoversDisparityOfAShiftedImage) {
  const cv::Mat base = texture(900, 600);
  const cv::Mat left = shifted(base, 60, 40, kSize);
  const double disparity = 17.375;  // right(u) = left(u + d): a point at u_left is at u_left - d
  const cv::Mat right = shifted(base, 60 + disparity, 40, kSize);
  FeatureTracker tracker(TrackerParams(), kIntrinsics);
  tracker.process(left);
  std::vector<cv::Point2f> pts;
  for (const Feature& f : tracker.features()) pts.push_back(f.px);
  const std::vector<float> no_guess(pts.size(), std::numeric_limits<float>::quiet_NaN());
  StereoMatcher matcher(StereoMatcherParams{});
  std::vector<cv::Point2f> matched;
  matcher.match(tracker.pyramid(), right, pts, no_guess, &matched);
  ASSERT_EQ(matched.size(), pts.size());
  int ok = 0;
  std::vector<double> errors;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (std::isnan(matched[i].x)) {
      EXPECT_TRUE(std::isnan(matched[i].y));
      continue;
    }
    ++ok;
    errors.push_back(std::hypot(pts[i].x - matched[i].x - disparity, matched[i].y - pts[i].y));
    EXPECT_NEAR(pts[i].x - matched[i].x, disparity, 1.0);  // the fb check bounds gross errors
    EXPECT_NEAR(matched[i].y, pts[i].y, 1.0);
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.08);
  EXPECT_LT(errors[errors.size() * 95 / 100], 0.25);
  // Only features within d of the left border can be lost (they leave the right image).
  EXPECT_GE(ok, static_cast<int>(pts.size()) * 9 / 10);
  EXPECT_EQ(matcher.stats().matched, ok);

  // The same pair with a disparity range that excludes 17 px: nothing matches.
  StereoMatcherParams narrow;
  narrow.max_disparity = 10.0;
  narrow.default_disparity = 17.0;
  StereoMatcher strict(narrow);
  strict.match(tracker.pyramid(), right, pts, no_guess, &matched);
  EXPECT_EQ(strict.stats().matched, 0);
  EXPECT_GE(strict.stats().lost_disparity, ok * 9 / 10);
  for (const cv::Point2f& m : matched) EXPECT_TRUE(std::isnan(m.x));
}

}  // namespace
}  // namespace canopy::frontend
