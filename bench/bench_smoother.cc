// canopy_bench_smoother: the incremental fixed-lag smoother on a VIO-shaped synthetic graph
// (datasets/synthetic/vio_window_stream.h: pose/velocity/bias states, a 15-dim factor between
// consecutive states, 100 multi-pose factors alive at any time, each on 2–10 recent poses).
// For each lag, one JSON line: median, 99th percentile and maximum update time, and the
// process's peak resident memory. Each lag runs in its own process so that the peak is its
// own.
//
//   canopy_bench_smoother [--updates N] [--lags 5,10,25,50,100]
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/common/parse_number.h"
#include "datasets/synthetic/vio_window_stream.h"

namespace {

long statusKb(const char* field) {
  std::ifstream status("/proc/self/status");
  std::string line;
  const std::size_t n = std::strlen(field);
  while (std::getline(status, line)) {
    if (line.compare(0, n, field) == 0) return std::stol(line.substr(n + 1));
  }
  return 0;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const std::size_t i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

int run(int lag, int updates) {
  using namespace canopy;
  VioWindowStreamOptions so;
  so.lag_keyframes = lag;
  so.multi_pose_factors = 100;
  VioWindowStream stream(so);
  FixedLagSmootherOptions o;
  o.lag_ns = stream.lagNs();
  FixedLagSmoother smoother(o);
  std::vector<double> ms, marg_ms;
  double relin = 0.0, order = 0.0, elim = 0.0, back = 0.0;
  const int warmup = lag + 10;
  for (int k = 0; k < warmup + updates; ++k) {
    VioWindowStep step = stream.next();
    const auto t0 = std::chrono::steady_clock::now();
    const FixedLagResult r =
        smoother.update(std::move(step.factors), step.values, step.timestamps, step.remove);
    const double dt =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!r.status.isOk()) {
      std::fprintf(stderr, "lag %d, keyframe %d: %s\n", lag, k, r.status.toString().c_str());
      return 1;
    }
    stream.acknowledge(r.new_factor_slots);
    if (k < warmup) continue;
    ms.push_back(dt);
    marg_ms.push_back(1e3 * r.seconds_marginalize);
    relin += r.isam2.seconds_relinearize;
    order += r.isam2.seconds_ordering;
    elim += r.isam2.seconds_eliminate;
    back += r.isam2.seconds_backsubstitute;
  }
  const double n = static_cast<double>(updates);
  std::printf(
      "{\"bench\": \"fixed_lag_smoother\", \"lag_keyframes\": %d, \"multi_pose_factors\": 100, "
      "\"updates\": %d, \"update_ms_median\": %.4f, \"update_ms_p99\": %.4f, "
      "\"update_ms_max\": %.4f, \"marginalize_ms_median\": %.4f, \"relinearize_ms_mean\": %.4f, "
      "\"ordering_ms_mean\": %.4f, \"eliminate_ms_mean\": %.4f, \"backsubstitute_ms_mean\": %.4f, "
      "\"cliques\": %d, \"peak_rss_mb\": %.1f}\n",
      lag, updates, percentile(ms, 0.5), percentile(ms, 0.99), percentile(ms, 1.0),
      percentile(marg_ms, 0.5), 1e3 * relin / n, 1e3 * order / n, 1e3 * elim / n, 1e3 * back / n,
      smoother.isam2().bayesTree().numCliques(), statusKb("VmHWM:") / 1024.0);
  std::fflush(stdout);
  return 0;
}

int badUsage(const canopy::Status& st) {
  std::fprintf(stderr, "%s\n", st.message().c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  int updates = 300;
  std::vector<int> lags = {5, 10, 25, 50, 100};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--updates" && i + 1 < argc) {
      const canopy::Expected<std::int64_t> n = canopy::parseInteger(argv[++i], a, 1, 100000000);
      if (!n.isOk()) return badUsage(n.status());
      updates = static_cast<int>(*n);
    } else if (a == "--lags" && i + 1 < argc) {
      lags.clear();
      std::stringstream ss(argv[++i]);
      std::string item;
      while (std::getline(ss, item, ',')) {
        const canopy::Expected<std::int64_t> n = canopy::parseInteger(item, a, 2, 100000);
        if (!n.isOk()) return badUsage(n.status());
        lags.push_back(static_cast<int>(*n));
      }
    } else {
      std::fprintf(stderr, "unknown option or missing value: '%s'\n", a.c_str());
      std::fprintf(stderr, "usage: %s [--updates N] [--lags 5,10,25,50,100]\n", argv[0]);
      return 2;
    }
  }
  if (lags.empty()) return 2;
  int failed = 0;
  for (int lag : lags) {
    const pid_t pid = fork();
    if (pid == 0) _exit(run(lag, updates));
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) ++failed;
  }
  return failed == 0 ? 0 : 1;
}
