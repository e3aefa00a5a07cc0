// Simulator: IMU samples and rectified stereo feature tracks, with exact ground truth, from a
// SplineTrajectory (a recorded trajectory or a procedural one).
//
// IMU (200 Hz by default). Sample k is stamped t_k = start + k·Δt and holds over
// [t_k, t_k + Δt) (zero-order hold, as the back end integrates it): its value is the exact
// spline derivative at the middle of that interval, t_k + Δt/2,
//   ω = ω_b(t_k + Δt/2),  a = R_w_b(t_k + Δt/2)ᵀ (p̈_w(t_k + Δt/2) + g·e_z),
// which makes piecewise-constant integration second-order accurate (the midpoint rule).
// Measured = truth + bias_k + n, with n of standard deviation density/√Δt (the discrete form of
// EuRoC's continuous densities); the biases walk b_{k+1} = b_k + σ_rw·√Δt·n from the
// configured initial values. Ground-truth row k is the state at t_k with the biases b_k.
//
// Stereo (20 Hz by default, at every IMU-rate/camera-rate-th IMU timestamp). Landmarks lie
// uniformly on the six faces of the trajectory's bounding box grown by a margin. A landmark is
// visible when its depth in the left camera is within [min, max] and its left projection is
// inside the image; the right observation is NaN when its right projection is outside.
// Existing tracks continue while visible, shorter than the length cap and not randomly lost;
// new tracks start on randomly chosen visible untracked landmarks up to the per-frame cap.
// Every track gets a new id (ids are never reused: a landmark seen again gets a new track).
// Pixel noise is Gaussian on u_left, v_left and u_right; v_right = v_left, as a rectified
// matcher reports. An outlier observation is displaced by a random offset of
// outlier_min..outlier_max px in a random direction (both images, the right with its own
// extra disparity error of up to ±outlier_min px).
//
// Recorded IMU (createRecorded): the IMU samples are a real sensor's, taken as recorded, and
// the steps are at their timestamps: only the samples within the trajectory's span (and the
// duration) are used, a frame is made at every IMU-rate/camera-rate-th of them, from the
// spline pose at that time, so the back end meets a real IMU's noise, bias drift and vibration
// along the real trajectory. `imu_true` is then the spline's value (not what the sensor saw),
// and the ground-truth biases are those of the given reference states (ASL's batch estimates,
// interpolated linearly in time), zero when there are none.
//
// Deterministic: the same trajectory, config and seed give the same output bit for bit.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/common/expected.h"
#include "datasets/euroc/euroc_types.h"
#include "datasets/simulator/rng.h"
#include "datasets/simulator/simulator_config.h"
#include "datasets/simulator/spline_trajectory.h"

namespace canopy::datasets {

// What the simulator knows about one observation of a frame.
struct ObservationTruth {
  int landmark = -1;     // index into Simulator::landmarks()
  bool outlier = false;  // displaced on purpose
};

// One IMU period: the sample at t_k, the true state at t_k and, every few steps, a frame.
struct SimulationStep {
  ImuSample imu;           // as measured: truth + bias + white noise
  ImuSample imu_true;      // noise- and bias-free
  GroundTruthState state;  // at imu.t_ns, with the biases of this step
  bool has_frame = false;
  StereoFrame frame;                                     // valid when has_frame
  std::vector<ObservationTruth> truth;                   // parallel to frame.observations
  std::vector<std::pair<std::int64_t, int>> new_tracks;  // (track id, landmark) started here
};

struct SimulationStats {
  std::int64_t imu_samples = 0;
  std::int64_t frames = 0;
  std::int64_t empty_frames = 0;
  std::int64_t observations = 0;
  std::int64_t mono_observations = 0;
  std::int64_t outliers = 0;
  std::int64_t tracks = 0;              // track ids handed out
  std::int64_t ended_tracks = 0;        // tracks finished so far
  std::int64_t ended_track_frames = 0;  // summed length of the finished tracks
  int max_observations_in_frame = 0;
  int landmarks = 0;
  // Recorded IMU: samples left out because they lie before the trajectory's start, or after
  // its end (or the duration).
  std::int64_t imu_clipped_before = 0;
  std::int64_t imu_clipped_after = 0;

  double meanObservationsPerFrame() const {
    return frames > 0 ? static_cast<double>(observations) / static_cast<double>(frames) : 0.0;
  }
  double meanEndedTrackLength() const {
    return ended_tracks > 0
               ? static_cast<double>(ended_track_frames) / static_cast<double>(ended_tracks)
               : 0.0;
  }
};

class Simulator {
 public:
  // Bounds that keep a simulation's memory and files finite: at most kMaxDurationS of data
  // (720 000 IMU rows at 200 Hz), kMaxLandmarks landmarks (about 100 bytes each), a room of
  // at most kMaxRoomExtentM along each axis.
  static constexpr double kMaxDurationS = 3600.0;
  static constexpr double kMaxLandmarks = 2e6;
  static constexpr double kMaxRoomExtentM = 1e4;

  // `duration_s` ≤ 0 simulates the whole trajectory. kInvalidArgument on an invalid config,
  // a trajectory shorter than one IMU period, a non-finite duration, more than kMaxDurationS
  // to simulate, a room (the trajectory's bounding box) that is not finite or larger than
  // kMaxRoomExtentM, or more than kMaxLandmarks landmarks (density × room surface).
  static Expected<Simulator> create(SplineTrajectory trajectory, const SimulatorConfig& config,
                                    std::uint64_t seed, double duration_s);

  // The same with the IMU samples `recorded` (strictly increasing stamps) of the file
  // `recorded_path` (for messages and sensor.yaml) instead of simulated ones; see the top
  // comment. `bias_reference` (increasing stamps, may be empty) gives the ground-truth biases.
  // kInvalidArgument as create(), and naming `recorded_path` when its samples do not overlap
  // the trajectory (or fewer than one frame's worth of them do).
  static Expected<Simulator> createRecorded(SplineTrajectory trajectory,
                                            const SimulatorConfig& config, std::uint64_t seed,
                                            double duration_s, std::vector<ImuSample> recorded,
                                            const std::string& recorded_path,
                                            std::vector<GroundTruthState> bias_reference);

  // Fills the next step; false after the last one.
  bool next(SimulationStep* step);

  const SplineTrajectory& trajectory() const { return trajectory_; }
  const SimulatorConfig& config() const { return config_; }
  const std::vector<Eigen::Vector3d>& landmarks() const { return landmarks_; }
  // The room the landmarks lie on (world frame).
  const Eigen::Vector3d& roomMin() const { return room_min_; }
  const Eigen::Vector3d& roomMax() const { return room_max_; }
  std::int64_t startNs() const { return start_ns_; }
  std::int64_t imuPeriodNs() const { return period_ns_; }
  std::int64_t sampleCount() const { return sample_count_; }
  const SimulationStats& stats() const { return stats_; }
  std::uint64_t seed() const { return seed_; }

  bool recordedImu() const { return !recorded_.empty(); }
  StereoTracksCalibration tracksCalibration() const;
  // Simulated IMU: the configured densities. Recorded IMU: the ADIS16448 datasheet values of
  // EuRoC's imu0/sensor.yaml (SimulatorConfig's defaults), as EuRoC ships them.
  ImuSensorInfo imuSensorInfo() const;
  // What the ground-truth folder holds (its sensor.yaml comment).
  std::string groundTruthComment() const;

 private:
  struct Projection {
    bool visible = false;
    bool right_visible = false;
    double u_left = 0, v = 0, u_right = 0;
  };

  Simulator(SplineTrajectory trajectory, const SimulatorConfig& config, std::uint64_t seed);
  // The sample count of a duration (≤ 0: all `available`) and the duration checks of create().
  static Expected<std::int64_t> samplesFor(double duration_s, std::int64_t period_ns,
                                           std::int64_t available);
  Status placeLandmarks();
  // Simulated IMU: step->imu from step->imu_true, the biases into step->state, then the walk.
  void simulateImu(double dt, SimulationStep* step);
  // Recorded IMU: the reference biases at t (linear interpolation, clamped at the ends).
  void referenceBiases(std::int64_t t_ns, Eigen::Vector3d* gyro, Eigen::Vector3d* acc);
  void makeFrame(std::int64_t frame_index, const Pose3& T_w_b, SimulationStep* step);
  void endTrack(int landmark, std::int64_t frame_index);

  SplineTrajectory trajectory_;
  SimulatorConfig config_;
  std::uint64_t seed_;
  std::int64_t start_ns_ = 0;
  std::int64_t period_ns_ = 0;
  std::int64_t sample_count_ = 0;
  std::int64_t frame_stride_ = 1;
  std::int64_t k_ = 0;  // next step

  detail::SimRng rng_imu_noise_, rng_bias_, rng_pixels_, rng_tracks_;
  Eigen::Vector3d bias_gyro_, bias_acc_;

  std::vector<Eigen::Vector3d> landmarks_;
  Eigen::Vector3d room_min_ = Eigen::Vector3d::Zero(), room_max_ = Eigen::Vector3d::Zero();
  // Per landmark: its current track id (-1: none), the track's length in frames, and the frame
  // in which its last track ended (not re-detected in that same frame).
  std::vector<std::int64_t> track_of_;
  std::vector<int> track_length_;
  std::vector<std::int64_t> ended_in_frame_;
  std::vector<int> active_;  // landmarks with a track, in the order of their track ids
  std::vector<int> kept_, candidates_;
  std::vector<Projection> projections_;
  std::int64_t next_track_id_ = 0;
  SimulationStats stats_;

  // Recorded IMU (empty: simulated), its file, and the reference states for the biases.
  std::vector<ImuSample> recorded_;
  std::string recorded_path_;
  std::vector<GroundTruthState> bias_reference_;
  std::size_t bias_cursor_ = 0;
};

}  // namespace canopy::datasets
