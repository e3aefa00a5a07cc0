#include "datasets/synthetic/sphere_pose_graph.h"

#include <cmath>
#include <random>

namespace canopy {
namespace {

// Pose k of the trajectory: on ring r = k / n at polar angle θ_r, longitude φ = 2π·(k mod n)/n,
// body x along the direction of travel (east), z outward.
Pose3 truePose(int k, const SpherePoseGraphOptions& o) {
  const int n = o.poses_per_ring;
  const int ring = k / n;
  const double theta = M_PI * (ring + 1.0) / (o.rings + 1.0);  // avoid the poles
  const double phi = 2.0 * M_PI * (k % n) / n;
  const Eigen::Vector3d out(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                            std::cos(theta));
  const Eigen::Vector3d east(-std::sin(phi), std::cos(phi), 0.0);
  Eigen::Matrix3d R;
  R.col(0) = east;
  R.col(2) = out;
  R.col(1) = out.cross(east);
  return Pose3(Rot3(R), o.radius * out);
}

}  // namespace

SpherePoseGraph makeSpherePoseGraph(const SpherePoseGraphOptions& o) {
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  auto noisy = [&](const Pose3& T) {
    Pose3::Tangent xi;
    for (int a = 0; a < 3; ++a) xi[a] = o.sigma_rotation * unit(rng);
    for (int a = 3; a < 6; ++a) xi[a] = o.sigma_translation * unit(rng);
    return T * Pose3::exp(xi);
  };
  Eigen::Matrix<double, 6, 1> info_diag;
  info_diag << Eigen::Vector3d::Constant(1.0 / (o.sigma_rotation * o.sigma_rotation)),
      Eigen::Vector3d::Constant(1.0 / (o.sigma_translation * o.sigma_translation));
  const Eigen::Matrix<double, 6, 6> information = info_diag.asDiagonal();

  SpherePoseGraph out;
  const int total = o.rings * o.poses_per_ring;
  out.truth.reserve(total);
  for (int k = 0; k < total; ++k) out.truth.push_back(truePose(k, o));

  auto addEdge = [&](int i, int j) {
    PoseGraph3d::Edge e;
    e.i = static_cast<std::uint64_t>(i);
    e.j = static_cast<std::uint64_t>(j);
    e.T_i_j = noisy(out.truth[i].inverse() * out.truth[j]);
    e.information = information;
    out.graph.edges.push_back(e);
    return e.T_i_j;
  };
  Pose3 dead_reckoned = out.truth[0];
  out.graph.vertices.push_back({0, dead_reckoned});
  for (int k = 1; k < total; ++k) {
    dead_reckoned = dead_reckoned * addEdge(k - 1, k);
    out.graph.vertices.push_back({static_cast<std::uint64_t>(k), dead_reckoned});
    if (k >= o.poses_per_ring) addEdge(k - o.poses_per_ring, k);
  }
  return out;
}

}  // namespace canopy
