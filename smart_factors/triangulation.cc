#include "smart_factors/triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/common/check.h"

namespace canopy {
namespace {

bool usesRight(const StereoMeasurement& z, const TriangulationParams& params) {
  return !isMono(z) && z[0] - z[1] >= params.min_disparity;
}

// Reprojection error of p_w in one view over the pixels it uses; false when behind.
bool reprojectionError(const StereoCalibration& K, const Pose3& T_w_c, const StereoMeasurement& z,
                       bool right, const Eigen::Vector3d& p_w, double* err) {
  StereoMeasurement zhat;
  const Eigen::Vector3d p_c = T_w_c.transformTo(p_w, nullptr, nullptr);
  if (!StereoCamera::projectCamera(K, p_c, &zhat)) return false;
  Eigen::Vector3d r = zhat - z;
  if (!right) r[1] = 0.0;
  *err = r.norm();
  return true;
}

TriangulationResult check(const StereoCalibration& K, const Pose3* T_w_c,
                          const StereoMeasurement* z, int n, const Eigen::Vector3d& p_w,
                          const TriangulationParams& params) {
  TriangulationResult result;
  result.point = p_w;
  double max_err = 0.0;
  for (int i = 0; i < n; ++i) {
    double err = 0.0;
    if (!reprojectionError(K, T_w_c[i], z[i], usesRight(z[i], params), p_w, &err)) {
      result.status = TriangulationStatus::kBehindCamera;
      return result;
    }
    max_err = std::max(max_err, err);
  }
  result.max_reprojection_error = max_err;
  for (int i = 0; i < n; ++i) {
    if ((p_w - T_w_c[i].translation()).norm() > params.landmark_distance_threshold) {
      result.status = TriangulationStatus::kFarPoint;
      return result;
    }
  }
  result.status = max_err > params.outlier_threshold ? TriangulationStatus::kOutlier
                                                     : TriangulationStatus::kValid;
  return result;
}

// Adds the plane nᵀX + d = 0 (n, d in the camera frame, before normalization) of one pixel
// coordinate to the normal equations of min Σ (n̂ᵀX + d̂)², in the world frame.
void addPlane(const Pose3& T_w_c, const Eigen::Vector3d& n_c, double d_c, Eigen::Matrix3d* NtN,
              Eigen::Vector3d* Ntd) {
  // nᵀ·p_c + d with p_c = Rᵀ(X - t): (R n)ᵀX + d - (R n)ᵀt.
  const double scale = 1.0 / n_c.norm();
  const Eigen::Vector3d n_w = scale * (T_w_c.rotation().matrix() * n_c);
  const double d_w = scale * d_c - n_w.dot(T_w_c.translation());
  NtN->noalias() += n_w * n_w.transpose();
  *Ntd += d_w * n_w;
}

// p in front of all n cameras (positive depth).
bool inFrontOfAll(const Pose3* T_w_c, int n, const Eigen::Vector3d& p) {
  for (int i = 0; i < n; ++i) {
    if (!(T_w_c[i].transformTo(p, nullptr, nullptr).z() > 0.0)) return false;
  }
  return true;
}

// Gauss-Newton on Σ‖π(p) - z‖² from p (modified in place); stops at a step that would put
// the point behind a camera, keeping the last point in front. True when it converged (a
// step below the tolerance). The start is in front of every camera (both callers check it);
// a step is checked where the next iteration projects its point (projectCamera fails behind
// a camera), the last one after the loop, so each iteration transforms the point into each
// camera once.
bool refine(const StereoCalibration& K, const Pose3* T_w_c, const StereoMeasurement* z, int n,
            const TriangulationParams& params, Eigen::Vector3d* p) {
  Eigen::Vector3d in_front = *p;  // the last point known to be in front of every camera
  for (int it = 0; it < params.max_iterations; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      Eigen::Matrix3d d_pc_d_pw;
      const Eigen::Vector3d p_c = T_w_c[i].transformTo(*p, nullptr, &d_pc_d_pw);
      StereoMeasurement zhat;
      Eigen::Matrix3d d_z_d_pc;
      if (!StereoCamera::projectCamera(K, p_c, &zhat, &d_z_d_pc)) {
        *p = in_front;
        return false;
      }
      Eigen::Matrix3d J = d_z_d_pc * d_pc_d_pw;
      Eigen::Vector3d r = zhat - z[i];
      if (!usesRight(z[i], params)) {
        J.row(1).setZero();
        r[1] = 0.0;
      }
      H.noalias() += J.transpose() * J;
      g.noalias() += J.transpose() * r;
    }
    in_front = *p;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
    if (ldlt.info() != Eigen::Success) return false;
    const Eigen::Vector3d step = -ldlt.solve(g);
    if (!step.allFinite()) return false;
    *p += step;
    if (step.norm() <= params.step_tolerance * (1.0 + p->norm())) {
      if (inFrontOfAll(T_w_c, n, *p)) return true;
      *p = in_front;
      return false;
    }
  }
  if (!inFrontOfAll(T_w_c, n, *p)) *p = in_front;
  return false;
}

// The normal equations of the planes of the pixel coordinates in the left camera frame
// (stereo_calibration.h):
//   u_left:  fx·x + skew·y + (cx - u_left)·z = 0
//   u_right: fx·x + skew·y + (cx - u_right)·z - fx·b = 0
//   v:       fy·y + (cy - v)·z = 0
void planeSystem(const StereoCalibration& K, const Pose3* T_w_c, const StereoMeasurement* z, int n,
                 const TriangulationParams& params, Eigen::Matrix3d* NtN, Eigen::Vector3d* Ntd) {
  NtN->setZero();
  Ntd->setZero();
  for (int i = 0; i < n; ++i) {
    addPlane(T_w_c[i], Eigen::Vector3d(K.fx, K.skew, K.cx - z[i][0]), 0.0, NtN, Ntd);
    addPlane(T_w_c[i], Eigen::Vector3d(0.0, K.fy, K.cy - z[i][2]), 0.0, NtN, Ntd);
    if (usesRight(z[i], params)) {
      addPlane(T_w_c[i], Eigen::Vector3d(K.fx, K.skew, K.cx - z[i][1]), -K.fxb(), NtN, Ntd);
    }
  }
}

// The rank test: singular values of the plane system are the square roots of NᵀN's
// eigenvalues, and σ_min / σ_max must reach rank_tolerance.
bool wellConditioned(const Eigen::Matrix3d& NtN, const TriangulationParams& params) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(NtN, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d& lambda = eig.eigenvalues();  // ascending
  return lambda[2] > 0.0 &&
         std::sqrt(std::max(lambda[0], 0.0) / lambda[2]) >= params.rank_tolerance;
}

}  // namespace

const char* toString(TriangulationStatus status) {
  switch (status) {
    case TriangulationStatus::kValid:
      return "valid";
    case TriangulationStatus::kDegenerate:
      return "degenerate";
    case TriangulationStatus::kBehindCamera:
      return "behind camera";
    case TriangulationStatus::kOutlier:
      return "outlier";
    case TriangulationStatus::kFarPoint:
      return "far point";
  }
  return "unknown";
}

TriangulationResult triangulateStereo(const StereoCalibration& K, const Pose3& T_w_c,
                                      const StereoMeasurement& z,
                                      const TriangulationParams& params) {
  Eigen::Vector3d p_c;
  if (!usesRight(z, params) || !StereoCamera::backprojectCamera(K, z, &p_c)) {
    return TriangulationResult{};  // kDegenerate
  }
  return check(K, &T_w_c, &z, 1, T_w_c * p_c, params);
}

TriangulationResult triangulate(const StereoCalibration& K, const std::vector<Pose3>& T_w_c,
                                const std::vector<StereoMeasurement>& z,
                                const TriangulationParams& params) {
  CANOPY_CHECK(T_w_c.size() == z.size())
      << "triangulate: " << T_w_c.size() << " poses but " << z.size() << " measurements";
  const int n = static_cast<int>(z.size());
  if (n == 0) return TriangulationResult{};
  if (n == 1) return triangulateStereo(K, T_w_c[0], z[0], params);

  Eigen::Matrix3d NtN;
  Eigen::Vector3d Ntd;
  planeSystem(K, T_w_c.data(), z.data(), n, params, &NtN, &Ntd);
  if (!wellConditioned(NtN, params)) return TriangulationResult{};  // kDegenerate
  Eigen::Vector3d p = NtN.ldlt().solve(-Ntd);
  if (!p.allFinite()) return TriangulationResult{};
  if (!inFrontOfAll(T_w_c.data(), n, p)) {
    TriangulationResult behind;
    behind.status = TriangulationStatus::kBehindCamera;
    behind.point = p;
    return behind;
  }
  refine(K, T_w_c.data(), z.data(), n, params, &p);
  return check(K, T_w_c.data(), z.data(), n, p, params);
}

TriangulationResult triangulateFrom(const StereoCalibration& K, const std::vector<Pose3>& T_w_c,
                                    const std::vector<StereoMeasurement>& z,
                                    const Eigen::Vector3d& p_initial,
                                    const TriangulationParams& params) {
  CANOPY_CHECK(T_w_c.size() == z.size())
      << "triangulateFrom: " << T_w_c.size() << " poses but " << z.size() << " measurements";
  const int n = static_cast<int>(z.size());
  if (n < 2) return triangulate(K, T_w_c, z, params);
  Eigen::Matrix3d NtN;
  Eigen::Vector3d Ntd;
  planeSystem(K, T_w_c.data(), z.data(), n, params, &NtN, &Ntd);
  if (!wellConditioned(NtN, params)) return TriangulationResult{};  // kDegenerate
  Eigen::Vector3d p = p_initial;
  if (!p.allFinite() || !inFrontOfAll(T_w_c.data(), n, p) || params.max_iterations == 0 ||
      !refine(K, T_w_c.data(), z.data(), n, params, &p)) {
    return triangulate(K, T_w_c, z, params);
  }
  return check(K, T_w_c.data(), z.data(), n, p, params);
}

TriangulationResult checkTriangulation(const StereoCalibration& K, const std::vector<Pose3>& T_w_c,
                                       const std::vector<StereoMeasurement>& z,
                                       const Eigen::Vector3d& p_w,
                                       const TriangulationParams& params) {
  CANOPY_CHECK(T_w_c.size() == z.size())
      << "checkTriangulation: " << T_w_c.size() << " poses but " << z.size() << " measurements";
  return check(K, T_w_c.data(), z.data(), static_cast<int>(z.size()), p_w, params);
}

}  // namespace canopy
