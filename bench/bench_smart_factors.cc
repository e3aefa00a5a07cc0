// canopy_bench_smart_factors: microseconds to linearize one smart stereo factor with 2, 5,
// 10 and 20 views in each mode (Schur-complement Hessian, null-space Jacobian), with and
// without re-triangulation, and to freeze one. One JSON object per line.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "smart_factors/smart_stereo_factor.h"

namespace {

using namespace canopy;
using Clock = std::chrono::steady_clock;

double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

struct Problem {
  StereoCamera camera{StereoCalibration::create(458.0, 457.0, 0.0, 367.0, 248.0, 0.11).value()};
  std::vector<StereoObservation> observations;
  Values a, b;  // two nearby sets of poses, alternated so each call re-evaluates
};

Problem makeProblem(int views, std::mt19937& rng) {
  Problem p;
  const Eigen::Vector3d landmark(0.3, -0.2, 6.0);
  for (int i = 0; i < views; ++i) {
    const Eigen::Vector3d w(uniform(rng, -0.1, 0.1), uniform(rng, -0.1, 0.1),
                            uniform(rng, -0.1, 0.1));
    const Pose3 T(Rot3::exp(w), Eigen::Vector3d(0.1 * i, uniform(rng, -0.2, 0.2), 0.05 * i));
    StereoMeasurement z;
    if (!p.camera.project(T, landmark, &z)) continue;
    z += Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
    p.observations.push_back({X(i), z});
    (void)p.a.insert(X(i), T);
    Eigen::Matrix<double, 6, 1> d;
    for (int k = 0; k < 6; ++k) d[k] = uniform(rng, -1e-3, 1e-3);
    (void)p.b.insert(X(i), T.boxplus(d));
  }
  return p;
}

template <class F>
double medianMicros(int reps, F f) {
  std::vector<double> t;
  for (int r = 0; r < 7; ++r) {
    const auto t0 = Clock::now();
    for (int i = 0; i < reps; ++i) f(i);
    t.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / reps);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main() {
  std::mt19937 rng(1);
  for (int views : {2, 5, 10, 20}) {
    const Problem p = makeProblem(views, rng);
    for (const bool retriangulate : {true, false}) {
      SmartStereoParams params;
      // Retriangulating: the poses alternate by ~1e-3, above the threshold. Cached: a large
      // threshold keeps the point (the cost of the Schur complement alone).
      params.triangulation.retriangulation_threshold = retriangulate ? 1e-5 : 1.0;
      const auto factor = SmartStereoFactor::create(p.observations, p.camera, params).value();
      HessianFactor h;
      JacobianFactor j;
      int failures = 0;
      const int reps = 20000 / views;
      const double us_h = medianMicros(reps, [&](int i) {
        failures += factor->linearizeHessian(i % 2 ? p.a : p.b, &h).isOk() ? 0 : 1;
      });
      const double us_j = medianMicros(reps, [&](int i) {
        failures += factor->linearize(i % 2 ? p.a : p.b, &j).isOk() ? 0 : 1;
      });
      const double us_e = medianMicros(reps, [&](int i) {
        double e = 0.0;
        failures += factor->error(i % 2 ? p.a : p.b, &e).isOk() ? 0 : 1;
      });
      std::printf(
          "{\"bench\": \"smart_stereo_linearize\", \"views\": %d, \"retriangulate\": %s, "
          "\"hessian_us\": %.3f, \"jacobian_us\": %.3f, \"error_us\": %.3f, \"state\": \"%s\", "
          "\"failures\": %d}\n",
          views, retriangulate ? "true" : "false", us_h, us_j, us_e, toString(factor->state()),
          failures);
    }
    const auto factor = SmartStereoFactor::create(p.observations, p.camera).value();
    int failures = 0;
    const double us_freeze = medianMicros(
        2000 / views, [&](int i) { failures += factor->freeze(i % 2 ? p.a : p.b).isOk() ? 0 : 1; });
    std::printf(
        "{\"bench\": \"smart_stereo_freeze\", \"views\": %d, \"freeze_us\": %.3f, "
        "\"failures\": %d}\n",
        views, us_freeze, failures);
  }
  return 0;
}
