// g2o 3D reader: the parsed values, the (t, R) -> (R, t) information permutation, and a
// ParseError naming the file and line for every kind of malformed line.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "core/graph/between_factor.h"
#include "datasets/g2o/g2o_reader.h"

namespace canopy {
namespace {

const char* kIdentityInfo = "1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1";

Expected<PoseGraph3d> parse(const std::string& text) {
  std::istringstream in(text);
  return parseG2o3d(in, "test.g2o");
}

TEST(G2oReader, ParsesVerticesAndEdges) {
  const std::string text = std::string("# a comment\n\nVERTEX_SE3:QUAT 0 1 2 3 0 0 0 1\n") +
                           "VERTEX_SE3:QUAT 1 0 0 0 0 0 0.7071067811865476 0.7071067811865476\n" +
                           "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 2 " + kIdentityInfo + "\n";
  Expected<PoseGraph3d> pg = parse(text);
  ASSERT_TRUE(pg.isOk()) << pg.status().toString();
  ASSERT_EQ(pg->vertices.size(), 2u);
  ASSERT_EQ(pg->edges.size(), 1u);
  EXPECT_TRUE(pg->vertices[0].pose.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  const Eigen::Vector3d w = pg->vertices[1].pose.rotation().log();
  EXPECT_NEAR(w.z(), M_PI / 2, 1e-12);
  // The quaternion (0,0,0,2) is normalized to the identity.
  EXPECT_TRUE(pg->edges[0].T_i_j.rotation().isApprox(Rot3(), 1e-12));
  EXPECT_TRUE(pg->edges[0].information.isApprox(Eigen::Matrix<double, 6, 6>::Identity()));
}

TEST(G2oReader, PermutesInformationToRotationFirst) {
  // Diagonal (t: 1 2 3, R: 4 5 6) and a translation-rotation coupling I(0, 3) = 0.5 in g2o
  // order: in Canopy order the rotation block comes first and the coupling moves to (3, 0).
  std::string info = "1 0 0 0.5 0 0  2 0 0 0 0  3 0 0 0  4 0 0  5 0  6";
  Expected<PoseGraph3d> pg = parse("EDGE_SE3:QUAT 3 4 0 0 0 0 0 0 1 " + info + "\n");
  ASSERT_TRUE(pg.isOk()) << pg.status().toString();
  const auto& I = pg->edges[0].information;
  Eigen::Matrix<double, 6, 1> diag;
  diag << 4, 5, 6, 1, 2, 3;
  EXPECT_TRUE(I.diagonal().isApprox(diag));
  EXPECT_DOUBLE_EQ(I(3, 0), 0.5);
  EXPECT_DOUBLE_EQ(I(0, 3), 0.5);
  EXPECT_DOUBLE_EQ(I(0, 1), 0.0);
}

void expectParseError(const std::string& text, int line, const std::string& fragment) {
  Expected<PoseGraph3d> pg = parse(text);
  ASSERT_FALSE(pg.isOk()) << "accepted: " << text;
  EXPECT_EQ(pg.status().code(), StatusCode::kParseError);
  const std::string where = "test.g2o:" + std::to_string(line) + ":";
  EXPECT_NE(pg.status().message().find(where), std::string::npos) << pg.status().message();
  EXPECT_NE(pg.status().message().find(fragment), std::string::npos) << pg.status().message();
}

TEST(G2oReader, MalformedLinesNameFileAndLine) {
  const std::string v0 = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n";
  expectParseError(v0 + "VERTEX_SE3:QUAT 1 0 0\n", 2, "VERTEX_SE3:QUAT needs");
  expectParseError(v0 + "VERTEX_SE3:QUAT 1 nan 0 0 0 0 0 1\n", 2, "finite");
  expectParseError(v0 + "VERTEX_SE3:QUAT 1 0 0 0 0 0 0 0\n", 2, "zero quaternion");
  expectParseError(v0 + "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n", 2, "defined twice");
  expectParseError(v0 + "VERTEX_SE3:QUAT -3 0 0 0 0 0 0 1\n", 2, "VERTEX_SE3:QUAT needs");
  expectParseError(v0 + "VERTEX_SE3:QUAT 1 0 0 0 0 0 0 1 7\n", 2, "extra fields");
  expectParseError(v0 + "EDGE_SE3:QUAT 0 1 0 0 0 0 0 0 1 1 0 0\n", 2, "21 finite information");
  expectParseError(v0 + "EDGE_SE3:QUAT 0 1 0 0 0 0 0 0 1 " + kIdentityInfo + " 9\n", 2, "extra fields");
  expectParseError(v0 + "EDGE_SE3:QUAT 0 0 0 0 0 0 0 0 1 " + kIdentityInfo + "\n", 2, "to itself");
  expectParseError(v0 + "\n\nEDGE_SE3:QUAT 0 1 0 0 0 0 0 0 1 -1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n",
                   4, "not positive definite");
  expectParseError(v0 + "VERTEX_SE2 1 0 0 0\n", 2, "2D record");
  expectParseError(v0 + "FOO 1 2\n", 2, "unknown record 'FOO'");
}

TEST(G2oReader, MissingFileIsAnIoError) {
  Expected<PoseGraph3d> pg = readG2o3d("/nonexistent/graph.g2o");
  ASSERT_FALSE(pg.isOk());
  EXPECT_EQ(pg.status().code(), StatusCode::kIoError);
  EXPECT_NE(pg.status().message().find("/nonexistent/graph.g2o"), std::string::npos);
}

TEST(G2oReader, WriteReadRoundTrip) {
  PoseGraph3d pg;
  pg.vertices.push_back({0, Pose3()});
  pg.vertices.push_back({5, Pose3(Rot3::exp(Eigen::Vector3d(0.1, -0.2, 0.3)), Eigen::Vector3d(1, 2, 3))});
  PoseGraph3d::Edge e;
  e.i = 0;
  e.j = 5;
  e.T_i_j = pg.vertices[1].pose;
  e.information.setIdentity();
  e.information(0, 4) = e.information(4, 0) = 0.25;
  e.information(2, 2) = 7.0;
  pg.edges.push_back(e);
  const std::string path =
      (std::filesystem::temp_directory_path() / "canopy_g2o_round_trip.g2o").string();
  ASSERT_TRUE(writeG2o3d(pg, path).isOk());
  Expected<PoseGraph3d> back = readG2o3d(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  ASSERT_EQ(back->vertices.size(), 2u);
  EXPECT_EQ(back->vertices[1].id, 5u);
  EXPECT_TRUE(back->vertices[1].pose.isApprox(pg.vertices[1].pose, 1e-15));
  EXPECT_TRUE(back->edges[0].information.isApprox(e.information, 1e-15));
}

TEST(G2oReader, BuildChainsOdometryForMissingVertices) {
  PoseGraph3d pg;
  const Pose3 step(Rot3::exp(Eigen::Vector3d(0, 0, 0.5)), Eigen::Vector3d(1, 0, 0));
  for (std::uint64_t k = 0; k < 3; ++k) {
    PoseGraph3d::Edge e;
    e.i = k;
    e.j = k + 1;
    e.T_i_j = step;
    e.information.setIdentity();
    pg.edges.push_back(e);
  }
  FactorGraph graph;
  Values values;
  ASSERT_TRUE(buildPoseGraphProblem(pg, PoseGraphBuildOptions(), &graph, &values).isOk());
  EXPECT_EQ(graph.size(), 4u);  // three edges and the prior
  ASSERT_EQ(values.size(), 4u);
  EXPECT_TRUE(values.at<Pose3>(X(3)).isApprox(step * step * step, 1e-12));
  double error = -1.0;
  ASSERT_TRUE(graph.error(values, &error).isOk());
  EXPECT_NEAR(error, 0.0, 1e-20);
}

TEST(G2oReader, BuildRejectsDisconnectedEdges) {
  PoseGraph3d pg;
  pg.vertices.push_back({0, Pose3()});
  pg.vertices.push_back({1, Pose3()});
  PoseGraph3d::Edge e;
  e.information.setIdentity();
  e.i = 0;
  e.j = 1;
  pg.edges.push_back(e);
  e.i = 7;
  e.j = 8;
  pg.edges.push_back(e);
  FactorGraph graph;
  Values values;
  const Status st = buildPoseGraphProblem(pg, PoseGraphBuildOptions(), &graph, &values);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("7-8"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace canopy
