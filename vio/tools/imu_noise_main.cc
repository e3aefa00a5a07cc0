// canopy_imu_noise: the effective noise densities and bias random walks of a recorded IMU,
// measured against the recording's ground truth (vio/tools/imu_noise.h says how). Prints one
// JSON object per window length and one for the Allan deviation, then a sensor.yaml fragment.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/common/parse_number.h"
#include "datasets/simulator/simulation_writer.h"
#include "vio/tools/imu_noise.h"

namespace {

void usage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: canopy_imu_noise --imu FILE --groundtruth FILE [--windows S,S,...]\n"
      "  --imu FILE          recorded IMU, ASL imu0/data.csv (LF or CRLF)\n"
      "  --groundtruth FILE  ASL state csv on the IMU's clock (17 columns: pose,\n"
      "                      velocity, biases), e.g. state_groundtruth_estimate0/data.csv\n"
      "  --windows S,...     preintegration window lengths [s] (default 0.1,0.2,0.5,1,2)\n");
}

int fail(const std::string& message) {
  std::fprintf(stderr, "canopy_imu_noise: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string imu_file, truth_file;
  canopy::vio::ImuNoiseOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      usage(stdout);
      return 0;
    }
    if (arg != "--imu" && arg != "--groundtruth" && arg != "--windows") {
      usage(stderr);
      return fail("unknown option '" + arg + "'");
    }
    if (i + 1 >= argc) {
      usage(stderr);
      return fail("missing value after " + arg);
    }
    const std::string value = argv[++i];
    if (arg == "--imu") {
      imu_file = value;
    } else if (arg == "--groundtruth") {
      truth_file = value;
    } else {
      options.window_lengths_s.clear();
      std::size_t from = 0;
      while (from <= value.size()) {
        const std::size_t comma = std::min(value.find(',', from), value.size());
        const canopy::Expected<double> d =
            canopy::parseDouble(value.substr(from, comma - from), arg, 0.005, 600.0);
        if (!d.isOk()) return fail(d.status().message());
        options.window_lengths_s.push_back(*d);
        from = comma + 1;
      }
    }
  }
  if (imu_file.empty() || truth_file.empty()) {
    usage(stderr);
    return fail("--imu and --groundtruth are required");
  }
  canopy::Expected<std::vector<canopy::datasets::ImuSample>> imu =
      canopy::datasets::readImuFile(imu_file);
  if (!imu.isOk()) return fail(imu.status().toString());
  canopy::Expected<std::vector<canopy::datasets::GroundTruthState>> truth =
      canopy::datasets::readReferenceStates(truth_file);
  if (!truth.isOk()) return fail(truth.status().toString());
  if (truth->empty()) {
    return fail(truth_file +
                ": poses only; the estimate needs velocity and biases (an ASL state csv)");
  }
  canopy::Expected<canopy::vio::ImuNoiseEstimate> e =
      canopy::vio::estimateImuNoise(*imu, *truth, options);
  if (!e.isOk()) return fail(imu_file + ": " + e.status().toString());
  for (const canopy::vio::ImuNoiseWindows& w : e->lengths) {
    std::printf(
        "{\"window_s\": %g, \"windows\": %d, \"rot_rms_rad\": %.4e, \"vel_rms_mps\": %.4e, "
        "\"gyro_density_alone\": %.4e, \"acc_density_alone\": %.4e}\n",
        w.length_s, w.windows, std::sqrt(w.rot_sq_mean), std::sqrt(w.vel_sq_mean),
        w.gyro_density_alone, w.acc_density_alone);
  }
  std::printf(
      "{\"fit\": \"windows\", \"gyroscope_noise_density\": %.4e, \"gyroscope_random_walk\": %.4e, "
      "\"accelerometer_noise_density\": %.4e, \"accelerometer_random_walk\": %.4e, "
      "\"rot_floor_rad2\": %.3e, \"vel_floor_m2ps2\": %.3e}\n",
      e->gyro_noise_density, e->gyro_random_walk, e->accel_noise_density, e->accel_random_walk,
      e->rot_truth_floor, e->vel_truth_floor);
  if (e->allan.found) {
    std::printf(
        "{\"fit\": \"allan\", \"static_begin_ns\": %lld, \"static_end_ns\": %lld, \"samples\": %d, "
        "\"gyroscope_noise_density\": %.4e, \"accelerometer_noise_density\": %.4e}\n",
        static_cast<long long>(e->allan.begin_ns), static_cast<long long>(e->allan.end_ns),
        e->allan.samples, e->allan.gyro_noise_density, e->allan.accel_noise_density);
  } else {
    std::printf("{\"fit\": \"allan\", \"static_segment\": false}\n");
  }
  std::printf("%s", canopy::vio::sensorYamlFragment(
                        *e, "canopy_imu_noise: " + imu_file + " against " + truth_file)
                        .c_str());
  return 0;
}
