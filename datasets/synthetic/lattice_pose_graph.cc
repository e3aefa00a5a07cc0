#include "datasets/synthetic/lattice_pose_graph.h"

#include <array>
#include <map>
#include <random>

namespace canopy {
namespace {

// The six axis directions; the body's x axis points along the direction of travel.
const std::array<Eigen::Vector3i, 6> kDirections = {
    Eigen::Vector3i(1, 0, 0),  Eigen::Vector3i(-1, 0, 0), Eigen::Vector3i(0, 1, 0),
    Eigen::Vector3i(0, -1, 0), Eigen::Vector3i(0, 0, 1),  Eigen::Vector3i(0, 0, -1)};

Rot3 facing(const Eigen::Vector3i& d) {
  const Eigen::Vector3d x = d.cast<double>();
  const Eigen::Vector3d helper =
      std::abs(x.z()) > 0.5 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d y = helper.cross(x).normalized();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = x.cross(y);
  return Rot3(R);
}

}  // namespace

LatticePoseGraph makeLatticePoseGraph(const LatticePoseGraphOptions& o) {
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 5);
  std::normal_distribution<double> unit(0.0, 1.0);

  LatticePoseGraph out;
  Eigen::Vector3i cell = Eigen::Vector3i::Zero();
  Eigen::Vector3i dir = kDirections[0];
  std::map<std::array<int, 3>, int> last_visit;
  for (int k = 0; k < o.poses; ++k) {
    if (k > 0) {
      // Turn at random, and whenever the next cell would leave the box.
      for (int tries = 0; tries < 20; ++tries) {
        const Eigen::Vector3i next = cell + dir;
        if (u01(rng) >= o.turn_probability && next.cwiseAbs().maxCoeff() <= o.extent) break;
        dir = kDirections[pick(rng)];
      }
      cell += dir;
    }
    out.truth.emplace_back(facing(dir), cell.cast<double>());
  }

  Eigen::Matrix<double, 6, 1> info;
  info << Eigen::Vector3d::Constant(1.0 / (o.sigma_rotation * o.sigma_rotation)),
      Eigen::Vector3d::Constant(1.0 / (o.sigma_translation * o.sigma_translation));
  auto measure = [&](int i, int j) {
    Pose3::Tangent xi;
    for (int a = 0; a < 3; ++a) xi[a] = o.sigma_rotation * unit(rng);
    for (int a = 3; a < 6; ++a) xi[a] = o.sigma_translation * unit(rng);
    PoseGraph3d::Edge e;
    e.i = static_cast<std::uint64_t>(i);
    e.j = static_cast<std::uint64_t>(j);
    e.T_i_j = out.truth[i].inverse() * out.truth[j] * Pose3::exp(xi);
    e.information = info.asDiagonal();
    out.graph.edges.push_back(e);
    return e.T_i_j;
  };
  Pose3 dead_reckoned = out.truth[0];
  out.graph.vertices.push_back({0, dead_reckoned});
  last_visit[{0, 0, 0}] = 0;
  for (int k = 1; k < o.poses; ++k) {
    dead_reckoned = dead_reckoned * measure(k - 1, k);
    out.graph.vertices.push_back({static_cast<std::uint64_t>(k), dead_reckoned});
    const Eigen::Vector3d p = out.truth[k].translation();
    const std::array<int, 3> key = {static_cast<int>(std::lround(p.x())),
                                    static_cast<int>(std::lround(p.y())),
                                    static_cast<int>(std::lround(p.z()))};
    auto it = last_visit.find(key);
    if (it != last_visit.end() && it->second < k - 1) measure(it->second, k);
    last_visit[key] = k;
  }
  return out;
}

}  // namespace canopy
