// The sensor.yaml readers of imu0, cam0 and tracks0 on one input (as a file: they take paths).
#include <cstddef>
#include <cstdint>
#include <string>

#include "datasets/euroc/sensor_yaml.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = canopy::fuzz::writeInputFile(data, size, "sensor.yaml");
  static_cast<void>(canopy::datasets::readImuSensorYaml(path));
  static_cast<void>(canopy::datasets::readCameraSensorYaml(path));
  static_cast<void>(canopy::datasets::readStereoTracksYaml(path));
  return 0;
}
