// canopy_bench_faults: the back end under each injected sensor fault (vio/tools/
// fault_scenarios.h) on a simulated sequence: ATE against the clean run, failed and
// re-initialized keyframes, keyframes on vision across IMU gaps, and the seconds from the end
// of the fault to normal tracking. One JSON object per line.
//
//   canopy_bench_faults [--duration S] [--seed N] [--trajectory NAME] [--config BACKEND_YAML]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "vio/tools/fault_scenarios.h"

namespace {

double number(const char* flag, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v)) {
    std::fprintf(stderr, "canopy_bench_faults: %s: not a finite number: '%.32s'\n", flag, text);
    std::exit(2);
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace canopy::vio;
  FaultRunOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "canopy_bench_faults: unknown or incomplete flag '%s'\n", argv[i]);
      return 2;
    }
    if (a == "--duration") {
      options.duration_s = number("--duration", argv[++i]);
    } else if (a == "--seed") {
      options.seed = static_cast<std::uint64_t>(number("--seed", argv[++i]));
    } else if (a == "--trajectory") {
      options.trajectory = argv[++i];
    } else if (a == "--config") {
      canopy::Expected<BackendParams> params = loadBackendParams(argv[++i]);
      if (!params.isOk()) {
        std::fprintf(stderr, "canopy_bench_faults: %s\n", params.status().toString().c_str());
        return 2;
      }
      options.params = *params;
    } else {
      std::fprintf(stderr, "canopy_bench_faults: unknown flag '%s'\n", argv[i]);
      return 2;
    }
  }
  double clean = std::nan("");
  int rc = 0;
  for (FaultScenario s : allFaultScenarios()) {
    canopy::Expected<FaultRunResult> r = runFaultScenario(s, options);
    if (!r.isOk()) {
      std::printf("{\"scenario\":\"%s\",\"error\":\"%s\"}\n", toString(s),
                  r.status().toString().c_str());
      rc = 1;
      continue;
    }
    if (s == FaultScenario::kClean) clean = r->ate_rmse_m;
    std::printf(
        "{\"scenario\":\"%s\",\"fault_s\":[%.2f,%.2f],\"ate_m\":%.5f,\"ate_clean_m\":%.5f,"
        "\"ate_ratio\":%.3f,\"keyframes\":%d,\"failed\":%d,\"failed_after_fault\":%d,"
        "\"reinitialized\":%d,\"imu_gap_keyframes\":%d,\"frames_without_imu\":%d,"
        "\"seconds_to_recover\":%.2f}\n",
        toString(s), r->fault_start_s, r->fault_end_s, r->ate_rmse_m, clean,
        r->ate_rmse_m / clean, r->keyframes, r->failed, r->failed_after_fault, r->reinitialized,
        r->imu_gap_keyframes, r->faults.frames_without_imu, r->seconds_to_recover);
    std::fflush(stdout);
  }
  return rc;
}
