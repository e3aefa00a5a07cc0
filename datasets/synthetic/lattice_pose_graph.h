// A synthetic 3D pose graph with local loop closures, in the spirit of the Manhattan-world
// benchmarks (Olson's M3500, the city/grid graphs): the body walks on a 3D lattice, one
// metre per step, mostly straight with random turns and climbs, and revisits lattice points
// as it wanders. Each pose has noisy odometry to the previous one and a loop closure to
// the most recent earlier pose at the same lattice point (if any, and not the previous
// pose). Ground truth is known; the vertices hold the dead-reckoned estimate.
#pragma once

#include <cstdint>
#include <vector>

#include "core/manifold/pose3.h"
#include "datasets/g2o/g2o_reader.h"

namespace canopy {

struct LatticePoseGraphOptions {
  int poses = 10000;
  int extent = 12;  // the walk stays within [-extent, extent]³ lattice cells
  double turn_probability = 0.25;
  double sigma_rotation = 0.005;    // rad, per axis, of each measurement
  double sigma_translation = 0.02;  // m, per axis
  std::uint32_t seed = 7;
};

struct LatticePoseGraph {
  PoseGraph3d graph;         // edges in the order a robot would produce them
  std::vector<Pose3> truth;  // truth[id]
};

LatticePoseGraph makeLatticePoseGraph(const LatticePoseGraphOptions& options);

}  // namespace canopy
