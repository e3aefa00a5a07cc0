// Shared test scenes for the smart factor tests: a rectified stereo rig on a body with a
// non-trivial body-to-camera transform, and bodies around a landmark that all see it.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/graph/values.h"
#include "smart_factors/smart_stereo_factor.h"
#include "smart_factors/stereo_camera.h"
#include "tests/support/random.h"

namespace canopy::test {

inline StereoCalibration sceneCalibration() {
  return StereoCalibration::create(458.0, 457.0, 0.2, 367.0, 248.0, 0.11).value();
}

// EuRoC-like: the camera looks along the body's x axis.
inline Pose3 sceneBodyToCamera() {
  Eigen::Matrix3d R_b_c;
  R_b_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return Pose3(Rot3(R_b_c) * Rot3::exp(Eigen::Vector3d(0.01, -0.02, 0.015)),
               Eigen::Vector3d(0.06, -0.02, 0.01));
}

inline StereoCamera sceneCamera() { return StereoCamera(sceneCalibration(), sceneBodyToCamera()); }

struct Scene {
  StereoCamera camera = sceneCamera();
  Eigen::Vector3d landmark;
  std::vector<Pose3> T_w_b;                 // true body poses
  std::vector<StereoMeasurement> measured;  // noisy when pixel_noise > 0
};

// `n` bodies within about a metre of the origin whose cameras look at a landmark about 6 m
// ahead; views listed in `mono` lose their right pixel.
inline Scene makeScene(std::mt19937& rng, int n, double pixel_noise = 0.0,
                       const std::vector<int>& mono = {}) {
  Scene s;
  s.landmark = Eigen::Vector3d(0.2, -0.3, 0.4) + randomVector<3>(rng, 0.5);
  const Pose3 T_c_b = s.camera.bodyToCamera().inverse();
  for (int i = 0; i < n; ++i) {
    // A camera near the origin, looking roughly along +z of a world whose landmark sits at
    // about 6 m: the camera is rotated a little and placed about 6 m before the landmark.
    const Rot3 R_w_c = Rot3::exp(randomVector<3>(rng, 0.15));
    const Eigen::Vector3d p_c(uniform(rng, -0.5, 0.5), uniform(rng, -0.4, 0.4),
                              uniform(rng, 4.0, 8.0));
    const Eigen::Vector3d t_w_c = s.landmark - R_w_c.matrix() * p_c;
    const Pose3 T_w_c(R_w_c, t_w_c);
    s.T_w_b.push_back(T_w_c * T_c_b);
    StereoMeasurement z;
    const bool ok = s.camera.project(s.T_w_b.back(), s.landmark, &z);
    CANOPY_CHECK(ok) << "scene landmark behind camera " << i;
    for (int k = 0; k < 3; ++k) z[k] += pixel_noise * gaussian(rng);
    s.measured.push_back(z);
  }
  for (int i : mono) s.measured[i][1] = std::numeric_limits<double>::quiet_NaN();
  return s;
}

inline std::vector<StereoObservation> observationsOf(const Scene& s) {
  std::vector<StereoObservation> obs;
  for (std::size_t i = 0; i < s.measured.size(); ++i) obs.push_back({X(i), s.measured[i]});
  return obs;
}

// The true poses, each perturbed by up to `noise` (rad and m) when noise > 0.
inline Values poseValues(std::mt19937& rng, const Scene& s, double noise) {
  Values v;
  for (std::size_t i = 0; i < s.T_w_b.size(); ++i) {
    const Pose3 T = noise > 0.0 ? s.T_w_b[i].boxplus(randomVector<6>(rng, noise)) : s.T_w_b[i];
    CANOPY_CHECK(v.insert(X(i), T).isOk());
  }
  return v;
}

}  // namespace canopy::test
