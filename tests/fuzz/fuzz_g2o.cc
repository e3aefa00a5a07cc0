// The g2o reader from memory, and the pose-graph problem built from what it read.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "core/graph/factor_graph.h"
#include "core/graph/values.h"
#include "datasets/g2o/g2o_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  canopy::Expected<canopy::PoseGraph3d> pg = canopy::parseG2o3d(in, "input.g2o");
  if (!pg.isOk()) return 0;
  canopy::FactorGraph graph;
  canopy::Values initial;
  static_cast<void>(
      canopy::buildPoseGraphProblem(*pg, canopy::PoseGraphBuildOptions(), &graph, &initial));
  return 0;
}
