// A synthetic 3D pose graph with known ground truth, so the demo and tests need no external
// data: poses on a sphere, visited ring by ring (circles of latitude) like the classic
// sphere2500 benchmark, with noisy odometry between consecutive poses and loop closures
// between each pose and the one below it on the previous ring. The initial estimate is the
// dead-reckoned chain of noisy odometry, which drifts far from the truth.
#pragma once

#include <cstdint>
#include <vector>

#include "core/manifold/pose3.h"
#include "datasets/g2o/g2o_reader.h"

namespace canopy {

struct SpherePoseGraphOptions {
  int rings = 25;
  int poses_per_ring = 100;
  double radius = 50.0;             // m
  double sigma_rotation = 0.01;     // rad, per axis, of each measurement
  double sigma_translation = 0.05;  // m, per axis
  std::uint32_t seed = 7;
};

struct SpherePoseGraph {
  PoseGraph3d graph;         // vertices: dead-reckoned initial estimate; edges: measurements
  std::vector<Pose3> truth;  // truth[id] for vertex id
};

SpherePoseGraph makeSpherePoseGraph(const SpherePoseGraphOptions& options);

}  // namespace canopy
