#include "datasets/g2o/g2o_reader.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "core/common/quote.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"

namespace canopy {
namespace {

Status lineError(const std::string& name, int line, const std::string& what) {
  return Status(StatusCode::kParseError, name + ":" + std::to_string(line) + ": " + what);
}

// Reads `n` finite numbers from `ss` into `out`; false when fewer are there or any is not
// finite.
bool readNumbers(std::istringstream& ss, int n, double* out) {
  for (int k = 0; k < n; ++k) {
    if (!(ss >> out[k]) || !std::isfinite(out[k])) return false;
  }
  return true;
}

// A vertex id must fit a Key's index: X(2^56) would silently be X(0).
bool validId(long long id) { return id >= 0 && static_cast<std::uint64_t>(id) <= Key::kMaxIndex; }

bool hasTrailing(std::istringstream& ss) {
  std::string rest;
  return static_cast<bool>(ss >> rest);
}

// Pose from x y z qx qy qz qw; false for a zero or degenerate quaternion.
bool makePose(const double* v, Pose3* pose) {
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (!(q.norm() > 1e-9)) return false;
  *pose = Pose3(Rot3(q), Eigen::Vector3d(v[0], v[1], v[2]));
  return true;
}

// Upper-triangular g2o information (t, R) → symmetric 6x6 in (R, t) order.
Eigen::Matrix<double, 6, 6> informationFromG2o(const double* upper) {
  Eigen::Matrix<double, 6, 6> I_g2o;
  int k = 0;
  for (int r = 0; r < 6; ++r) {
    for (int c = r; c < 6; ++c) {
      I_g2o(r, c) = I_g2o(c, r) = upper[k++];
    }
  }
  Eigen::Matrix<double, 6, 6> I;
  I.topLeftCorner<3, 3>() = I_g2o.bottomRightCorner<3, 3>();
  I.bottomRightCorner<3, 3>() = I_g2o.topLeftCorner<3, 3>();
  I.topRightCorner<3, 3>() = I_g2o.bottomLeftCorner<3, 3>();
  I.bottomLeftCorner<3, 3>() = I_g2o.topRightCorner<3, 3>();
  return I;
}

}  // namespace

Expected<PoseGraph3d> parseG2o3d(std::istream& in, const std::string& name) {
  PoseGraph3d pg;
  std::unordered_set<std::uint64_t> vertex_ids;
  std::string text;
  int line = 0;
  while (std::getline(in, text)) {
    ++line;
    std::istringstream ss(text);
    std::string tag;
    if (!(ss >> tag) || tag[0] == '#') continue;
    if (tag == "VERTEX_SE3:QUAT") {
      long long id = -1;
      double v[7];
      if (!(ss >> id) || !validId(id) || !readNumbers(ss, 7, v)) {
        return lineError(
            name, line,
            "VERTEX_SE3:QUAT needs id (0 to 2^56-1) x y z qx qy qz qw (finite numbers)");
      }
      if (hasTrailing(ss)) return lineError(name, line, "extra fields after VERTEX_SE3:QUAT");
      PoseGraph3d::Vertex vertex;
      vertex.id = static_cast<std::uint64_t>(id);
      if (!makePose(v, &vertex.pose)) return lineError(name, line, "zero quaternion");
      if (!vertex_ids.insert(vertex.id).second) {
        return lineError(name, line, "vertex " + std::to_string(id) + " is defined twice");
      }
      pg.vertices.push_back(vertex);
    } else if (tag == "EDGE_SE3:QUAT") {
      long long i = -1, j = -1;
      double v[7];
      double info[21];
      if (!(ss >> i >> j) || !validId(i) || !validId(j) || !readNumbers(ss, 7, v)) {
        return lineError(
            name, line,
            "EDGE_SE3:QUAT needs i j (0 to 2^56-1) x y z qx qy qz qw and 21 information entries");
      }
      if (!readNumbers(ss, 21, info)) {
        return lineError(name, line, "EDGE_SE3:QUAT needs 21 finite information entries");
      }
      if (hasTrailing(ss)) return lineError(name, line, "extra fields after EDGE_SE3:QUAT");
      if (i == j)
        return lineError(name, line, "edge from vertex " + std::to_string(i) + " to itself");
      PoseGraph3d::Edge edge;
      edge.i = static_cast<std::uint64_t>(i);
      edge.j = static_cast<std::uint64_t>(j);
      if (!makePose(v, &edge.T_i_j)) return lineError(name, line, "zero quaternion");
      edge.information = informationFromG2o(info);
      Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(edge.information);
      if (llt.info() != Eigen::Success) {
        return lineError(name, line, "information matrix is not positive definite");
      }
      pg.edges.push_back(edge);
    } else if (tag.rfind("VERTEX_SE2", 0) == 0 || tag.rfind("EDGE_SE2", 0) == 0 ||
               tag == "VERTEX2" || tag == "EDGE2") {
      return lineError(name, line,
                       boundedQuote(tag) + " is a 2D record; this reader reads 3D graphs");
    } else {
      return lineError(name, line, "unknown record " + boundedQuote(tag));
    }
  }
  if (in.bad())
    return Status(StatusCode::kIoError, name + ": read error after line " + std::to_string(line));
  return pg;
}

Expected<PoseGraph3d> readG2o3d(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status(StatusCode::kIoError, "cannot open " + path);
  return parseG2o3d(in, path);
}

Status writeG2o3d(const PoseGraph3d& pg, const std::string& path) {
  std::ofstream out(path);
  if (!out) return Status(StatusCode::kIoError, "cannot write " + path);
  out << std::setprecision(17);
  auto writePose = [&out](const Pose3& T) {
    const Eigen::Quaterniond q = T.rotation().quaternion();
    const Eigen::Vector3d& t = T.translation();
    out << t.x() << ' ' << t.y() << ' ' << t.z() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z()
        << ' ' << q.w();
  };
  for (const auto& v : pg.vertices) {
    out << "VERTEX_SE3:QUAT " << v.id << ' ';
    writePose(v.pose);
    out << '\n';
  }
  for (const auto& e : pg.edges) {
    out << "EDGE_SE3:QUAT " << e.i << ' ' << e.j << ' ';
    writePose(e.T_i_j);
    // Back to g2o's (translation, rotation) order.
    Eigen::Matrix<int, 6, 1> perm;
    perm << 3, 4, 5, 0, 1, 2;
    for (int r = 0; r < 6; ++r) {
      for (int c = r; c < 6; ++c) out << ' ' << e.information(perm[r], perm[c]);
    }
    out << '\n';
  }
  if (!out) return Status(StatusCode::kIoError, "error writing " + path);
  return Status::ok();
}

Status buildPoseGraphProblem(const PoseGraph3d& pg, const PoseGraphBuildOptions& options,
                             FactorGraph* graph, Values* initial) {
  if (pg.edges.empty()) return Status(StatusCode::kInvalidArgument, "pose graph has no edges");
  std::unordered_map<std::uint64_t, Pose3> poses;
  for (const auto& v : pg.vertices) poses.emplace(v.id, v.pose);
  if (poses.empty()) poses.emplace(pg.edges.front().i, Pose3());
  // Chain edges from known vertices until nothing changes (one pass suffices for graphs
  // whose edges are listed in odometry order; more passes handle the rest).
  for (bool grew = true; grew;) {
    grew = false;
    for (const auto& e : pg.edges) {
      const bool has_i = poses.count(e.i) != 0, has_j = poses.count(e.j) != 0;
      if (has_i && !has_j) {
        poses.emplace(e.j, poses.at(e.i) * e.T_i_j);
        grew = true;
      } else if (has_j && !has_i) {
        poses.emplace(e.i, poses.at(e.j) * e.T_i_j.inverse());
        grew = true;
      }
    }
  }
  for (const auto& e : pg.edges) {
    Expected<NoiseModel> noise = NoiseModel::fromInformation(e.information);
    if (!noise.isOk()) {
      return Status(noise.status().code(), "edge " + std::to_string(e.i) + "-" +
                                               std::to_string(e.j) + ": " +
                                               noise.status().message());
    }
    if (poses.count(e.i) == 0 || poses.count(e.j) == 0) {
      return Status(StatusCode::kInvalidArgument,
                    "edge " + std::to_string(e.i) + "-" + std::to_string(e.j) +
                        " is not connected to any vertex with a pose");
    }
    graph->emplace<BetweenFactor<Pose3>>(X(e.i), X(e.j), e.T_i_j, std::move(noise).value());
  }
  for (const auto& [id, pose] : poses) initial->insertOrAssign(X(id), pose);
  if (options.add_prior) {
    const std::uint64_t first = pg.vertices.empty() ? pg.edges.front().i : pg.vertices.front().id;
    Eigen::Matrix<double, 6, 1> sigmas;
    sigmas << Eigen::Vector3d::Constant(options.prior_sigma_rotation),
        Eigen::Vector3d::Constant(options.prior_sigma_translation);
    Expected<NoiseModel> noise = NoiseModel::diagonal(sigmas);
    if (!noise.isOk()) return noise.status();
    graph->emplace<PriorFactor<Pose3>>(X(first), poses.at(first), std::move(noise).value());
  }
  return Status::ok();
}

}  // namespace canopy
