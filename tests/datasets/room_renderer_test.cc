// RoomRenderer: pixels against the texture at hit points computed here, stereo disparity of a
// fronto-parallel wall, sub-pixel consistency (what KLT needs), determinism, contrast, and
// corners at several scales (a small structure-tensor corner count, no OpenCV).
#include "datasets/simulator/room_renderer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <vector>

namespace canopy::datasets {
namespace {

const Eigen::Vector3d kRoomMin(0.0, 0.0, 0.0);
const Eigen::Vector3d kRoomMax(4.0, 6.0, 3.0);

RenderCamera testCamera() {
  RenderCamera c = renderCameraOf(SimulatorConfig());
  c.T_b_c = Pose3();
  return c;
}

// Camera looking along world +x (its x axis along world -y, y along world -z) at `p`.
Pose3 lookingAlongX(const Eigen::Vector3d& p) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, -1, 0);
  R.col(1) = Eigen::Vector3d(0, 0, -1);
  R.col(2) = Eigen::Vector3d(1, 0, 0);
  return Pose3(Rot3::fromApproximateMatrix(R), p);
}

RoomRenderer makeRenderer(const RoomRendererConfig& config, std::uint64_t seed = 7) {
  Expected<RoomRenderer> r = RoomRenderer::create(kRoomMin, kRoomMax, testCamera(), config, seed);
  EXPECT_TRUE(r.isOk()) << r.status().toString();
  return std::move(r).value();
}

RoomRendererConfig noiseless() {
  RoomRendererConfig c;
  c.noise_sigma = 0.0;
  c.vignetting = 0.0;
  return c;
}

// The hit of pixel (u, v) of camera T_w_c on the box, by intersecting all six planes.
struct Hit {
  int face = -1;
  double a = 0, b = 0, footprint = 0;
  double margin = 0;  // relative gap to the second nearest plane
};

Hit castRay(const RenderCamera& cam, const Pose3& T_w_c, double u, double v) {
  const Eigen::Vector3d d =
      T_w_c.rotation().matrix() * Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1);
  const Eigen::Vector3d o = T_w_c.translation();
  double best = 1e300, second = 1e300;
  Hit h;
  for (int face = 0; face < 6; ++face) {
    const int axis = face / 2;
    const double plane = face % 2 == 0 ? kRoomMin[axis] : kRoomMax[axis];
    if (d[axis] == 0.0) continue;
    const double t = (plane - o[axis]) / d[axis];
    if (t <= 0) continue;
    if (t < best) {
      second = best;
      best = t;
      h.face = face;
    } else if (t < second) {
      second = t;
    }
  }
  const int axis = h.face / 2;
  const Eigen::Vector3d p = o + best * d;
  h.a = p[(axis + 1) % 3] - kRoomMin[(axis + 1) % 3];
  h.b = p[(axis + 2) % 3] - kRoomMin[(axis + 2) % 3];
  h.footprint = best * d.norm() / (std::min(cam.fx, cam.fy) * std::abs(d[axis]));
  h.margin = (second - best) / best;
  return h;
}

std::vector<Pose3> testPoses() {
  return {
      lookingAlongX(Eigen::Vector3d(2.0, 3.0, 1.5)),
      // Looking down at the floor from 2.5 m.
      Pose3(Rot3::fromApproximateMatrix(
                (Eigen::Matrix3d() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished()),
            Eigen::Vector3d(1.0, 4.0, 2.5)),
      // Oblique, close to a corner: several faces and footprints in one image.
      Pose3(lookingAlongX(Eigen::Vector3d(1.0, 1.0, 1.0)).rotation() *
                Rot3::fromYawPitchRoll(0.6, -0.3, 0.2),
            Eigen::Vector3d(3.2, 1.0, 1.0)),
  };
}

TEST(RoomRenderer, PixelsEqualTheTextureAtTheHitPoint) {
  RoomRenderer r = makeRenderer(noiseless());
  const RenderCamera cam = r.camera();
  GrayImage img;
  int checked = 0;
  double max_err = 0.0;
  std::vector<int> faces_seen(6, 0);
  for (const Pose3& T_w_c : testPoses()) {
    ASSERT_TRUE(r.renderCamera(T_w_c, &img).isOk());
    ASSERT_EQ(img.width, cam.width);
    ASSERT_EQ(img.height, cam.height);
    for (int v = 0; v < cam.height; v += 7) {
      for (int u = 0; u < cam.width; u += 5) {
        const Hit h = castRay(cam, T_w_c, u, v);
        if (h.margin < 1e-4) continue;  // on a room edge: float and double may disagree
        const double expected =
            std::clamp(r.faceIntensity(h.face, h.a, h.b, h.footprint), 0.0, 255.0);
        const double err = std::abs(img.at(u, v) - expected);
        max_err = std::max(max_err, err);
        EXPECT_LE(err, 1.0) << "pixel " << u << ", " << v << " face " << h.face;
        ++checked;
        ++faces_seen[static_cast<std::size_t>(h.face)];
      }
    }
  }
  std::printf("{\"test\": \"renderer_vs_texture\", \"pixels\": %d, \"max_error_grey\": %.3f}\n",
              checked, max_err);
  EXPECT_GT(checked, 20000);
  EXPECT_GE(std::count_if(faces_seen.begin(), faces_seen.end(), [](int n) { return n > 100; }), 3);

  // One hit worked out by hand: the ray of pixel (367, 248) from (2, 3, 1.5) along +x reaches
  // the wall x = 4 (face 1) 2 m away, at y = 3 - 2 (367 - cx)/fx, z = 1.5 - 2 (248 - cy)/fy.
  ASSERT_TRUE(r.renderCamera(testPoses()[0], &img).isOk());
  const double a = 3.0 - 2.0 * (367 - cam.cx) / cam.fx;
  const double b = 1.5 - 2.0 * (248 - cam.cy) / cam.fy;
  const double footprint =
      2.0 * std::hypot(std::hypot((367 - cam.cx) / cam.fx, (248 - cam.cy) / cam.fy), 1.0) /
      std::min(cam.fx, cam.fy);
  EXPECT_NEAR(img.at(367, 248), std::clamp(r.faceIntensity(1, a, b, footprint), 0.0, 255.0), 1.0);
}

// Sum of squared differences between a left patch at (u, v) and the right one at u - disparity
// (linear interpolation between columns).
double ssd(const GrayImage& left, const GrayImage& right, int u, int v, double disparity,
           int half) {
  double s = 0.0;
  for (int dv = -half; dv <= half; ++dv) {
    for (int du = -half; du <= half; ++du) {
      const double x = u + du - disparity;
      const int x0 = static_cast<int>(std::floor(x));
      const double f = x - x0;
      const double rv = (1 - f) * right.at(x0, v + dv) + f * right.at(x0 + 1, v + dv);
      const double e = left.at(u + du, v + dv) - rv;
      s += e * e;
    }
  }
  return s;
}

TEST(RoomRenderer, StereoPairOfAFrontoParallelWallIsShiftedByTheDisparity) {
  RoomRendererConfig config;  // with noise and vignetting
  RoomRenderer r = makeRenderer(config);
  const RenderCamera cam = r.camera();
  GrayImage left, right;
  // renderStereo with T_b_c = identity: the left camera is the body.
  ASSERT_TRUE(r.renderStereo(lookingAlongX(Eigen::Vector3d(2.0, 3.0, 1.5)), &left, &right).isOk());
  const double expected = cam.fx * cam.baseline / 2.0;  // the wall is 2 m away
  std::vector<double> estimates;
  for (int v = 40; v < cam.height - 40; v += 40) {
    for (int u = 80; u < cam.width - 40; u += 40) {
      // Integer search, then a parabola through the best three.
      int best = 0;
      double best_ssd = 1e300;
      for (int d = 0; d <= 60; ++d) {
        const double s = ssd(left, right, u, v, d, 10);
        if (s < best_ssd) best_ssd = s, best = d;
      }
      ASSERT_GT(best, 0);
      ASSERT_LT(best, 60);
      const double sm = ssd(left, right, u, v, best - 1, 10);
      const double sp = ssd(left, right, u, v, best + 1, 10);
      const double sub = best + 0.5 * (sm - sp) / (sm - 2 * best_ssd + sp);
      // Refine by golden-section-free bisection on the interpolated SSD around it.
      double lo = sub - 0.5, hi = sub + 0.5;
      for (int it = 0; it < 30; ++it) {
        const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
        if (ssd(left, right, u, v, m1, 10) < ssd(left, right, u, v, m2, 10)) {
          hi = m2;
        } else {
          lo = m1;
        }
      }
      estimates.push_back(0.5 * (lo + hi));
    }
  }
  std::sort(estimates.begin(), estimates.end());
  const double median = estimates[estimates.size() / 2];
  double max_err = 0.0;
  for (double e : estimates) max_err = std::max(max_err, std::abs(e - expected));
  std::printf(
      "{\"test\": \"renderer_disparity\", \"expected_px\": %.4f, \"median_px\": %.4f, "
      "\"max_error_px\": %.4f, \"patches\": %zu}\n",
      expected, median, max_err, estimates.size());
  EXPECT_GT(estimates.size(), 80u);
  EXPECT_NEAR(median, expected, 0.05);
  EXPECT_LT(max_err, 0.25);
}

// Separable binomial blur [1 4 6 4 1] / 16 (σ = 1 px), as KLT's image pyramid smooths.
std::vector<double> blurred(const GrayImage& img) {
  const int w = img.width, h = img.height;
  const double k[5] = {1 / 16.0, 4 / 16.0, 6 / 16.0, 4 / 16.0, 1 / 16.0};
  std::vector<double> tmp(img.pixels.size(), 0.0), out(img.pixels.size(), 0.0);
  for (int y = 0; y < h; ++y) {
    for (int x = 2; x < w - 2; ++x) {
      double s = 0;
      for (int i = -2; i <= 2; ++i) s += k[i + 2] * img.at(x + i, y);
      tmp[static_cast<std::size_t>(y * w + x)] = s;
    }
  }
  for (int y = 2; y < h - 2; ++y) {
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -2; i <= 2; ++i) s += k[i + 2] * tmp[static_cast<std::size_t>((y + i) * w + x)];
      out[static_cast<std::size_t>(y * w + x)] = s;
    }
  }
  return out;
}

// A sub-pixel sideways move of the camera in front of a wall shifts the image by the same
// sub-pixel amount, as a least-squares (Lucas-Kanade) estimate on the smoothed images sees it:
// the anti-aliasing makes the image a smooth function of the pose. (Point-sampled texture
// would move in whole-pixel jumps where edges cross pixel centres.)
TEST(RoomRenderer, SubPixelMotionGivesSubPixelImageShift) {
  RoomRenderer r = makeRenderer(noiseless());
  const RenderCamera cam = r.camera();
  const Pose3 base = lookingAlongX(Eigen::Vector3d(2.0, 3.0, 1.5));
  GrayImage i0, i1;
  ASSERT_TRUE(r.renderCamera(base, &i0).isOk());
  const std::vector<double> b0 = blurred(i0);
  const int w = cam.width;
  for (double shift_px : {0.1, 0.25, 0.5}) {
    // Moving the camera by +δ along its x axis moves the image by -fx δ / depth.
    const double delta = shift_px * 2.0 / cam.fx;
    ASSERT_TRUE(r.renderCamera(base * Pose3(Rot3(), Eigen::Vector3d(delta, 0, 0)), &i1).isOk());
    const std::vector<double> b1 = blurred(i1);
    double num = 0.0, den = 0.0;
    for (int v = 20; v < cam.height - 20; ++v) {
      for (int u = 20; u < cam.width - 20; ++u) {
        const std::size_t i = static_cast<std::size_t>(v * w + u);
        const double gx = 0.5 * (b0[i + 1] - b0[i - 1]);
        // I1(u) = I0(u + s) ≈ I0(u) + s gx.
        num += (b1[i] - b0[i]) * gx;
        den += gx * gx;
      }
    }
    const double estimate = num / den;
    std::printf("{\"test\": \"renderer_subpixel\", \"shift_px\": %.3f, \"estimate_px\": %.4f}\n",
                shift_px, estimate);
    EXPECT_NEAR(estimate, shift_px, 0.05 * shift_px + 0.005);
  }
}

TEST(RoomRenderer, IsDeterministic) {
  const Pose3 pose = testPoses()[2];
  RoomRenderer a = makeRenderer(RoomRendererConfig(), 11);
  RoomRenderer b = makeRenderer(RoomRendererConfig(), 11);
  RoomRenderer c = makeRenderer(RoomRendererConfig(), 12);
  GrayImage ia, ib, ic, ia2;
  ASSERT_TRUE(a.renderCamera(pose, &ia).isOk());
  ASSERT_TRUE(b.renderCamera(pose, &ib).isOk());
  ASSERT_TRUE(c.renderCamera(pose, &ic).isOk());
  EXPECT_EQ(ia.pixels, ib.pixels);
  EXPECT_NE(ia.pixels, ic.pixels);
  // The next image of the same renderer has new noise, the same texture.
  ASSERT_TRUE(a.renderCamera(pose, &ia2).isOk());
  EXPECT_NE(ia.pixels, ia2.pixels);
  double diff = 0.0;
  for (std::size_t i = 0; i < ia.pixels.size(); ++i) {
    diff += std::abs(static_cast<double>(ia.pixels[i]) - ia2.pixels[i]);
  }
  diff /= static_cast<double>(ia.pixels.size());
  EXPECT_LT(diff, 2.5);  // E|n1 - n2| = 2 σ / √π ≈ 1.7 for σ = 1.5
  EXPECT_GT(diff, 1.0);
  // Without noise, the same pose gives the same image.
  RoomRenderer n = makeRenderer(noiseless());
  GrayImage n1, n2;
  ASSERT_TRUE(n.renderCamera(pose, &n1).isOk());
  ASSERT_TRUE(n.renderCamera(pose, &n2).isOk());
  EXPECT_EQ(n1.pixels, n2.pixels);
}

TEST(RoomRenderer, ImagesHaveContrastAndStayInRange) {
  RoomRenderer r = makeRenderer(RoomRendererConfig());
  GrayImage img;
  for (const Pose3& pose : testPoses()) {
    ASSERT_TRUE(r.renderCamera(pose, &img).isOk());
    double sum = 0.0, sum2 = 0.0;
    int saturated = 0;
    for (std::uint8_t p : img.pixels) {
      sum += p;
      sum2 += static_cast<double>(p) * p;
      saturated += p == 0 || p == 255 ? 1 : 0;
    }
    const double n = static_cast<double>(img.pixels.size());
    const double mean = sum / n;
    const double sd = std::sqrt(sum2 / n - mean * mean);
    EXPECT_GT(mean, 80.0);
    EXPECT_LT(mean, 176.0);
    EXPECT_GT(sd, 20.0);
    EXPECT_LT(saturated, n / 100);
  }
}

// Shi-Tomasi response (smaller eigenvalue of the 5x5 structure tensor of central differences)
// at its 7x7 local maxima above `threshold`.
int countCorners(const std::vector<float>& img, int w, int h, double threshold) {
  std::vector<double> gxx(img.size()), gyy(img.size()), gxy(img.size()), score(img.size(), 0.0);
  auto at = [&](int x, int y) {
    return static_cast<double>(img[static_cast<std::size_t>(y * w + x)]);
  };
  for (int y = 1; y < h - 1; ++y) {
    for (int x = 1; x < w - 1; ++x) {
      const double gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
      const double gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
      const std::size_t i = static_cast<std::size_t>(y * w + x);
      gxx[i] = gx * gx;
      gyy[i] = gy * gy;
      gxy[i] = gx * gy;
    }
  }
  for (int y = 3; y < h - 3; ++y) {
    for (int x = 3; x < w - 3; ++x) {
      double a = 0, b = 0, c = 0;
      for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
          const std::size_t i = static_cast<std::size_t>((y + dy) * w + x + dx);
          a += gxx[i];
          b += gxy[i];
          c += gyy[i];
        }
      }
      score[static_cast<std::size_t>(y * w + x)] =
          0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    }
  }
  int count = 0;
  for (int y = 6; y < h - 6; ++y) {
    for (int x = 6; x < w - 6; ++x) {
      const double s = score[static_cast<std::size_t>(y * w + x)];
      if (s < threshold) continue;
      bool is_max = true;
      for (int dy = -3; dy <= 3 && is_max; ++dy) {
        for (int dx = -3; dx <= 3; ++dx) {
          if ((dx != 0 || dy != 0) && score[static_cast<std::size_t>((y + dy) * w + x + dx)] >= s) {
            is_max = false;
            break;
          }
        }
      }
      count += is_max ? 1 : 0;
    }
  }
  return count;
}

TEST(RoomRenderer, HasCornersAtSeveralScales) {
  RoomRenderer r = makeRenderer(RoomRendererConfig());
  GrayImage img;
  ASSERT_TRUE(r.renderCamera(testPoses()[0], &img).isOk());
  std::vector<float> level(img.pixels.begin(), img.pixels.end());
  int w = img.width, h = img.height;
  // Noise alone (σ = 1.5 grey) gives responses of ~25 (25 · σ²/2); corners need 10x that.
  constexpr double kThreshold = 300.0;
  for (int l = 0; l < 4; ++l) {
    const int corners = countCorners(level, w, h, kThreshold);
    std::printf(
        "{\"test\": \"renderer_corners\", \"level\": %d, \"size\": \"%dx%d\", "
        "\"corners\": %d}\n",
        l, w, h, corners);
    EXPECT_GE(corners, l < 3 ? 100 : 30) << "pyramid level " << l;
    // 2x2 box down-sampling.
    const int w2 = w / 2, h2 = h / 2;
    std::vector<float> next(static_cast<std::size_t>(w2 * h2));
    for (int y = 0; y < h2; ++y) {
      for (int x = 0; x < w2; ++x) {
        auto p = [&](int xx, int yy) { return level[static_cast<std::size_t>(yy * w + xx)]; };
        next[static_cast<std::size_t>(y * w2 + x)] =
            0.25f *
            (p(2 * x, 2 * y) + p(2 * x + 1, 2 * y) + p(2 * x, 2 * y + 1) + p(2 * x + 1, 2 * y + 1));
      }
    }
    level.swap(next);
    w = w2;
    h = h2;
  }
}

TEST(RoomRenderer, RefusesBadInput) {
  RoomRendererConfig bad;
  bad.octaves = 0;
  EXPECT_FALSE(RoomRenderer::create(kRoomMin, kRoomMax, testCamera(), bad, 1).isOk());
  EXPECT_FALSE(
      RoomRenderer::create(kRoomMax, kRoomMin, testCamera(), RoomRendererConfig(), 1).isOk());
  RoomRendererConfig huge;
  huge.octaves = 12;
  EXPECT_FALSE(RoomRenderer::create(kRoomMin, kRoomMax, testCamera(), huge, 1).isOk());
  RoomRenderer r = makeRenderer(RoomRendererConfig());
  GrayImage img;
  const Status outside = r.renderCamera(lookingAlongX(Eigen::Vector3d(5.0, 3.0, 1.5)), &img);
  EXPECT_EQ(outside.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(outside.message().find("not inside the room"), std::string::npos) << outside.toString();
}

// Rendering speed, printed (never asserted): one stereo pair of 752x480.
TEST(RoomRenderer, ReportsRenderTime) {
  RoomRenderer r = makeRenderer(RoomRendererConfig());
  GrayImage left, right;
  const std::vector<Pose3> poses = testPoses();
  ASSERT_TRUE(r.renderStereo(poses[0], &left, &right).isOk());  // first use allocates
  constexpr int kPairs = 10;
  const std::clock_t c0 = std::clock();
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kPairs; ++i) {
    ASSERT_TRUE(
        r.renderStereo(poses[static_cast<std::size_t>(i) % poses.size()], &left, &right).isOk());
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const double cpu_ms = 1e3 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  std::printf(
      "{\"test\": \"renderer_speed\", \"ms_per_stereo_pair\": %.3f, \"cpu_ms_per_stereo_pair\": "
      "%.3f, \"size\": \"%dx%d\"}\n",
      ms / kPairs, cpu_ms / kPairs, left.width, left.height);
}

}  // namespace
}  // namespace canopy::datasets
