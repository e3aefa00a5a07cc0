// Reader and writer of 3D pose graphs in the g2o text format:
//   VERTEX_SE3:QUAT id x y z qx qy qz qw
//   EDGE_SE3:QUAT i j x y z qx qy qz qw I11 I12 … I16 I22 … I66
// The 21 numbers are the upper triangle of the measurement's information matrix, row by
// row, in g2o's (translation, rotation) order; PoseGraph3d holds it permuted to Canopy's
// Pose3 tangent order (rotation, translation). Blank lines and lines starting with '#' are
// skipped; any other record is an error naming the file and the line. Quaternions are
// Hamilton, normalized on reading (a zero or non-finite one is an error).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "core/graph/factor_graph.h"
#include "core/graph/values.h"
#include "core/manifold/pose3.h"

namespace canopy {

struct PoseGraph3d {
  struct Vertex {
    std::uint64_t id = 0;
    Pose3 pose;  // T_w_i
  };
  struct Edge {
    std::uint64_t i = 0, j = 0;
    Pose3 T_i_j;                              // measured T_w_i⁻¹·T_w_j
    Eigen::Matrix<double, 6, 6> information;  // (rotation, translation) order
  };
  std::vector<Vertex> vertices;
  std::vector<Edge> edges;
};

Expected<PoseGraph3d> readG2o3d(const std::string& path);
// `name` is used in error messages in place of a file name.
Expected<PoseGraph3d> parseG2o3d(std::istream& in, const std::string& name);
Status writeG2o3d(const PoseGraph3d& graph, const std::string& path);

struct PoseGraphBuildOptions {
  // A prior on the first vertex at its initial pose fixes the gauge (the solution of the
  // edges alone is defined only up to a global transform). Its sigmas: rotation, translation.
  bool add_prior = true;
  double prior_sigma_rotation = 1e-3;
  double prior_sigma_translation = 1e-3;
};

// One BetweenFactor<Pose3> per edge on keys X(i), X(j); initial values from the vertices,
// and for vertices that have no VERTEX line, by composing edges from a known vertex (the
// first edge's i is the origin when there are no vertices at all). Fails on an edge whose
// information is not positive definite, or on a vertex no edge reaches.
Status buildPoseGraphProblem(const PoseGraph3d& pg, const PoseGraphBuildOptions& options,
                             FactorGraph* graph, Values* initial);

}  // namespace canopy
