#include "datasets/evaluation/association.h"

#include "core/common/check.h"

namespace canopy::eval {
namespace {

std::int64_t absDiff(std::int64_t a, std::int64_t b) { return a > b ? a - b : b - a; }

}  // namespace

Association associate(const Trajectory& groundtruth, const Trajectory& estimate,
                      const AssociationOptions& options) {
  CANOPY_CHECK(options.max_dt_ns >= 0) << "negative association tolerance";
  Association out;
  const std::vector<std::int64_t>& tg = groundtruth.t_ns;
  if (tg.empty()) return out;
  out.gt_index.reserve(estimate.size());
  out.est_index.reserve(estimate.size());
  std::size_t g = 0;  // last ground-truth index at or before the current estimate time
  for (std::size_t e = 0; e < estimate.size(); ++e) {
    const std::int64_t t = estimate.t_ns[e] + options.estimate_offset_ns;
    // Both sequences increase, so the search pointer only moves forward: O(n + m).
    while (g + 1 < tg.size() && tg[g + 1] <= t) ++g;
    std::size_t best = g;
    if (g + 1 < tg.size() && absDiff(tg[g + 1], t) < absDiff(tg[g], t)) best = g + 1;
    const std::int64_t dt = absDiff(tg[best], t);
    if (dt > options.max_dt_ns) continue;
    if (!out.gt_index.empty() && out.gt_index.back() == best) {
      // Two estimates want the same truth sample: the nearer one keeps it.
      const std::size_t prev = out.est_index.back();
      if (absDiff(tg[best], estimate.t_ns[prev] + options.estimate_offset_ns) <= dt) continue;
      out.est_index.back() = e;
      continue;
    }
    out.gt_index.push_back(best);
    out.est_index.push_back(e);
  }
  return out;
}

}  // namespace canopy::eval
