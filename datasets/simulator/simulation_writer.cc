#include "datasets/simulator/simulation_writer.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "datasets/euroc/csv.h"
#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/euroc_writer.h"
#include "datasets/euroc/sensor_yaml.h"
#include "datasets/evaluation/trajectory_io.h"

namespace canopy::datasets {
namespace {

template <class T>
Status take(Expected<T> e, std::optional<T>* out) {
  if (!e.isOk()) return e.status();
  out->emplace(std::move(e).value());
  return Status::ok();
}

}  // namespace

Expected<std::vector<StampedPose>> readTrajectoryFile(const std::string& path) {
  eval::ReadOptions options;
  options.format = std::filesystem::path(path).extension() == ".csv"
                       ? eval::TrajectoryFormat::kEurocCsv
                       : eval::TrajectoryFormat::kTum;
  options.time_unit = options.format == eval::TrajectoryFormat::kEurocCsv
                          ? eval::TimeUnit::kNanoseconds
                          : eval::TimeUnit::kSeconds;
  Expected<eval::Trajectory> read = eval::readTrajectory(path, options);
  if (!read.isOk()) return read.status();
  if (read->size() < 2) {
    return Status(StatusCode::kInvalidArgument, path + ": fewer than 2 poses");
  }
  std::vector<StampedPose> poses(read->size());
  for (std::size_t i = 0; i < poses.size(); ++i) poses[i] = {read->t_ns[i], read->T_w_b[i]};
  return poses;
}

Expected<std::vector<ImuSample>> readImuFile(const std::string& path) {
  Expected<ImuCsvReader> reader = ImuCsvReader::open(path);
  if (!reader.isOk()) return reader.status();
  std::vector<ImuSample> samples;
  ImuSample s;
  for (;;) {
    Expected<bool> got = reader.value().next(&s);
    if (!got.isOk()) return got.status();
    if (!*got) break;
    if (samples.size() >= kMaxImuFileSamples) {
      return Status(StatusCode::kInvalidArgument,
                    path + ": more than " + std::to_string(kMaxImuFileSamples) +
                        " IMU samples (over 3600 s at 200 Hz): not a file to simulate with");
    }
    samples.push_back(s);
  }
  return samples;
}

Expected<std::vector<GroundTruthState>> readReferenceStates(const std::string& path) {
  std::vector<GroundTruthState> states;
  if (!isGroundTruthStateCsv(path)) return states;
  Expected<GroundTruthCsvReader> reader = GroundTruthCsvReader::open(path);
  if (!reader.isOk()) return reader.status();
  GroundTruthState s;
  for (;;) {
    Expected<bool> got = reader.value().next(&s);
    if (!got.isOk()) return got.status();
    if (!*got) break;
    states.push_back(s);
  }
  return states;
}

Expected<Simulator> simulateRecording(const std::string& truth_file, const std::string& imu_file,
                                      const SimulatorConfig& config, std::uint64_t seed,
                                      double duration_s, bool* poses_only) {
  Expected<std::vector<StampedPose>> poses = readTrajectoryFile(truth_file);
  if (!poses.isOk()) return poses.status();
  const double spacing_s = std::min(config.knot_spacing_s, kRecordedKnotSpacingS);
  Expected<SplineTrajectory> traj =
      SplineTrajectory::fit(*poses, static_cast<std::int64_t>(std::llround(spacing_s * 1e9)),
                            static_cast<std::int64_t>(config.max_gap_s * 1e9));
  if (!traj.isOk()) {
    return Status(traj.status().code(), truth_file + ": " + traj.status().message());
  }
  Expected<std::vector<ImuSample>> imu = readImuFile(imu_file);
  if (!imu.isOk()) return imu.status();
  Expected<std::vector<GroundTruthState>> biases = readReferenceStates(truth_file);
  if (!biases.isOk()) return biases.status();
  if (poses_only != nullptr) *poses_only = biases->empty();
  return Simulator::createRecorded(std::move(traj).value(), config, seed, duration_s,
                                   std::move(imu).value(), imu_file, std::move(biases).value());
}

Expected<SimulationStats> writeSimulationEuroc(Simulator* sim, const std::string& out_dir) {
  const std::string mav0 = out_dir + "/mav0";
  const std::string imu_dir = mav0 + "/imu0";
  const std::string tracks_dir = mav0 + "/tracks0";
  const std::string gt_dir = mav0 + "/state_groundtruth_estimate0";
  const std::string sim_dir = mav0 + "/simulation0";

  CANOPY_RETURN_IF_ERROR(writeImuSensorYaml(sim->imuSensorInfo(), imu_dir + "/sensor.yaml"));
  CANOPY_RETURN_IF_ERROR(
      writeStereoTracksYaml(sim->tracksCalibration(), tracks_dir + "/sensor.yaml"));
  CANOPY_RETURN_IF_ERROR(
      writeGroundTruthSensorYaml(sim->groundTruthComment(), gt_dir + "/sensor.yaml"));

  // Landmarks, written once.
  {
    Expected<detail::TextFileWriter> opened =
        detail::TextFileWriter::create(sim_dir + "/landmarks.csv");
    if (!opened.isOk()) return opened.status();
    detail::TextFileWriter file = std::move(opened).value();
    file.buffer() = "#landmark_id,x [m],y [m],z [m]\n";
    for (std::size_t i = 0; i < sim->landmarks().size(); ++i) {
      detail::appendInt(&file.buffer(), static_cast<std::int64_t>(i));
      for (int a = 0; a < 3; ++a) {
        file.buffer().push_back(',');
        detail::appendDouble(&file.buffer(), sim->landmarks()[i][a]);
      }
      file.buffer().push_back('\n');
      CANOPY_RETURN_IF_ERROR(file.maybeFlush());
    }
    CANOPY_RETURN_IF_ERROR(file.close());
  }

  std::optional<ImuCsvWriter> imu;
  std::optional<GroundTruthCsvWriter> gt;
  std::optional<TracksCsvWriter> tracks;
  std::optional<detail::TextFileWriter> track_map, outliers;
  CANOPY_RETURN_IF_ERROR(take(ImuCsvWriter::create(imu_dir + "/data.csv"), &imu));
  CANOPY_RETURN_IF_ERROR(take(GroundTruthCsvWriter::create(gt_dir + "/data.csv"), &gt));
  CANOPY_RETURN_IF_ERROR(take(TracksCsvWriter::create(tracks_dir + "/data.csv"), &tracks));
  CANOPY_RETURN_IF_ERROR(take(detail::TextFileWriter::create(sim_dir + "/tracks.csv"), &track_map));
  CANOPY_RETURN_IF_ERROR(
      take(detail::TextFileWriter::create(sim_dir + "/outliers.csv"), &outliers));
  track_map->buffer() = "#track_id,landmark_id\n";
  outliers->buffer() = "#timestamp [ns],track_id\n";

  SimulationStep step;
  while (sim->next(&step)) {
    CANOPY_RETURN_IF_ERROR(imu->write(step.imu));
    CANOPY_RETURN_IF_ERROR(gt->write(step.state));
    if (!step.has_frame) continue;
    CANOPY_RETURN_IF_ERROR(tracks->writeFrame(step.frame));
    for (const auto& [track_id, landmark] : step.new_tracks) {
      detail::appendInt(&track_map->buffer(), track_id);
      track_map->buffer().push_back(',');
      detail::appendInt(&track_map->buffer(), landmark);
      track_map->buffer().push_back('\n');
    }
    for (std::size_t i = 0; i < step.truth.size(); ++i) {
      if (!step.truth[i].outlier) continue;
      detail::appendInt(&outliers->buffer(), step.frame.t_ns);
      outliers->buffer().push_back(',');
      detail::appendInt(&outliers->buffer(), step.frame.observations[i].track_id);
      outliers->buffer().push_back('\n');
    }
    CANOPY_RETURN_IF_ERROR(track_map->maybeFlush());
    CANOPY_RETURN_IF_ERROR(outliers->maybeFlush());
  }
  CANOPY_RETURN_IF_ERROR(imu->close());
  CANOPY_RETURN_IF_ERROR(gt->close());
  CANOPY_RETURN_IF_ERROR(tracks->close());
  CANOPY_RETURN_IF_ERROR(track_map->close());
  CANOPY_RETURN_IF_ERROR(outliers->close());
  return sim->stats();
}

}  // namespace canopy::datasets
