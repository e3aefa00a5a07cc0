// `sensor.yaml` files of the EuRoC layout (read with core/io/yaml.h, which accepts EuRoC's
// `%YAML:1.0` first line) and of `tracks0/` (DESIGN.md). The writers produce EuRoC-style
// files (`%YAML:1.0`, T_BS as {cols, rows, data}) that these readers, and EuRoC tooling,
// read back; numbers are written exactly.
#pragma once

#include <string>

#include "core/common/expected.h"
#include "core/io/yaml.h"
#include "core/manifold/pose3.h"
#include "datasets/euroc/euroc_types.h"

namespace canopy::datasets {

// imu0/sensor.yaml: T_BS, rate_hz, gyroscope_noise_density, gyroscope_random_walk,
// accelerometer_noise_density, accelerometer_random_walk (all required, rate and densities
// > 0, random walks ≥ 0).
Expected<ImuSensorInfo> readImuSensorYaml(const std::string& path);
Status writeImuSensorYaml(const ImuSensorInfo& info, const std::string& path);

// cam0/sensor.yaml: T_BS, rate_hz, resolution [w, h], camera_model, intrinsics [fu fv cu cv],
// distortion_model, distortion_coefficients.
Expected<CameraSensorInfo> readCameraSensorYaml(const std::string& path);
Status writeCameraSensorYaml(const CameraSensorInfo& info, const std::string& path);

// tracks0/sensor.yaml: sensor_type stereo_tracks, T_BS, rate_hz, resolution, intrinsics
// [fx fy cx cy], baseline > 0, optional pixel_noise_sigma.
Expected<StereoTracksCalibration> readStereoTracksYaml(const std::string& path);
Status writeStereoTracksYaml(const StereoTracksCalibration& calib, const std::string& path);

// state_groundtruth_estimate0/sensor.yaml with an identity T_BS.
Status writeGroundTruthSensorYaml(const std::string& comment, const std::string& path);

// T_BS of a sensor.yaml as a Pose3; the rotation block must be orthonormal within 1e-6
// (it is then projected onto SO(3)) and the last row (0 0 0 1).
Expected<Pose3> readTbs(const io::YamlDocument& doc);

}  // namespace canopy::datasets
