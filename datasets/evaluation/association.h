// Association of estimate poses with ground-truth poses by timestamp.
//
// Each estimate pose (its time shifted by `estimate_offset_ns`) is paired with the nearest
// ground-truth pose in time when they are at most `max_dt_ns` apart; a ground-truth pose is
// used at most once (of two estimates that pick the same one, the nearer in time keeps it).
// No interpolation: this is what rpg_trajectory_evaluation and evo do, so the numbers are
// comparable with theirs.
//
// Default tolerance 10 ms (evo's default t_max_diff): the EuRoC ground truth is at 200 Hz,
// so the nearest sample is at most 2.5 ms away, and 10 ms is well under half the period of a
// 20 Hz camera, so an estimate cannot be paired with the sample of a neighbouring frame.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "datasets/evaluation/trajectory_io.h"

namespace canopy::eval {

struct AssociationOptions {
  std::int64_t max_dt_ns = 10'000'000;
  // Added to every estimate timestamp before matching (clock offset estimate -> truth).
  std::int64_t estimate_offset_ns = 0;
};

// Pairs in increasing time: gt_index[k] is matched with est_index[k].
struct Association {
  std::vector<std::size_t> gt_index;
  std::vector<std::size_t> est_index;
  std::size_t size() const { return gt_index.size(); }
};

// Both trajectories must have strictly increasing timestamps (as the readers ensure).
Association associate(const Trajectory& groundtruth, const Trajectory& estimate,
                      const AssociationOptions& options = {});

}  // namespace canopy::eval
