// Isam2 on real pose-graph benchmarks from ../shared/data (skipped when absent), fed one
// edge per update in file order with a prior on vertex 0: the final best estimate must be
// within 1% of the error of batch Levenberg-Marquardt's optimum on the same graph. sphere2500
// is slow (thousands of updates): this executable is `realdata`, not `unit`.
#include <gtest/gtest.h>

#include <chrono>

#include "tests/isam2/pose_graph_feed.h"
#include "tests/support/data_path.h"

namespace canopy {
namespace {

void runFile(const std::string& relative, double expected_batch_error) {
  Expected<PoseGraph3d> pg = readG2o3d(test::dataPath(relative));
  ASSERT_TRUE(pg.isOk()) << pg.status().toString();
  const auto t0 = std::chrono::steady_clock::now();
  Isam2 isam;
  long relinearized = 0;
  ASSERT_TRUE(test::feedPoseGraph(*pg, &isam, -1, [&](long, const Isam2Result& r) {
    relinearized += r.variables_relinearized;
  }));
  const double seconds_isam = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(isam.bayesTree().checkInvariants(), "");

  Values batch;
  const BatchSummary s = test::batchOptimum(*pg, &batch);
  ASSERT_TRUE(s.status.isOk()) << s.status.toString();
  if (expected_batch_error > 0.0) {
    EXPECT_NEAR(s.final_error, expected_batch_error, 1e-3 * expected_batch_error);
  }
  const FactorGraph graph = test::batchGraph(*pg);
  const double e_isam = test::graphError(graph, isam.calculateBestEstimate());
  const double e_batch = test::graphError(graph, batch);
  EXPECT_LE(e_isam, 1.01 * e_batch) << "iSAM2 " << e_isam << ", batch LM " << e_batch;
  std::cout << "  " << relative << ": " << pg->edges.size() << " edges, iSAM2 error " << e_isam
            << " (" << seconds_isam << " s, " << relinearized << " relinearizations), batch LM "
            << e_batch << " (" << s.toString() << ")\n";
}

TEST(Isam2RealData, SmallGrid3DEdgeByEdge) {
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/smallGrid3D.g2o");
  runFile("sesync_pose_graphs/smallGrid3D.g2o", 0.0);
}

TEST(Isam2RealData, Sphere2500EdgeByEdge) {
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/sphere2500.g2o");
  runFile("sesync_pose_graphs/sphere2500.g2o", 675.7010);
}

}  // namespace
}  // namespace canopy
