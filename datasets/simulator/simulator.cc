#include "datasets/simulator/simulator.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace canopy::datasets {
namespace {

// RNG stream ids: each part of the simulation draws from its own stream, so changing e.g. the
// pixel noise does not change the IMU noise of the same seed.
enum Stream : std::uint64_t { kLandmarks = 1, kImuNoise, kBias, kPixels, kTracks };

}  // namespace

Simulator::Simulator(SplineTrajectory trajectory, const SimulatorConfig& config, std::uint64_t seed)
    : trajectory_(std::move(trajectory)),
      config_(config),
      seed_(seed),
      rng_imu_noise_(seed, kImuNoise),
      rng_bias_(seed, kBias),
      rng_pixels_(seed, kPixels),
      rng_tracks_(seed, kTracks),
      bias_gyro_(config.initial_gyro_bias),
      bias_acc_(config.initial_acc_bias) {}

Expected<std::int64_t> Simulator::samplesFor(double duration_s, std::int64_t period_ns,
                                             std::int64_t available) {
  if (!std::isfinite(duration_s)) {
    return Status(StatusCode::kInvalidArgument, "the duration must be finite");
  }
  if (duration_s > kMaxDurationS) {
    return Status(StatusCode::kInvalidArgument, "a duration of " + std::to_string(duration_s) +
                                                    " s: at most 3600 s are simulated");
  }
  std::int64_t count = available;
  if (duration_s > 0) {
    const auto wanted = static_cast<std::int64_t>(std::ceil(duration_s * 1e9 / period_ns));
    count = std::min(count, wanted);
  }
  const double simulated_s = static_cast<double>(count * period_ns) * 1e-9;
  if (simulated_s > kMaxDurationS + 1.0) {
    return Status(StatusCode::kInvalidArgument,
                  "the trajectory is " + std::to_string(simulated_s) +
                      " s long: at most 3600 s are simulated (give a duration)");
  }
  return count;
}

Expected<Simulator> Simulator::create(SplineTrajectory trajectory, const SimulatorConfig& config,
                                      std::uint64_t seed, double duration_s) {
  CANOPY_RETURN_IF_ERROR(config.validate());
  Simulator sim(std::move(trajectory), config, seed);
  sim.period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / config.imu_rate_hz));
  sim.frame_stride_ =
      static_cast<std::int64_t>(std::llround(config.imu_rate_hz / config.camera_rate_hz));
  sim.start_ns_ = sim.trajectory_.startNs();
  // Sample k needs the spline up to t_k + Δt (its interval and the next ground-truth state).
  const std::int64_t usable = sim.trajectory_.endNs() - sim.period_ns_ - sim.start_ns_;
  if (usable < 0) {
    return Status(StatusCode::kInvalidArgument, "the trajectory is shorter than one IMU period");
  }
  Expected<std::int64_t> count =
      samplesFor(duration_s, sim.period_ns_, usable / sim.period_ns_ + 1);
  if (!count.isOk()) return count.status();
  sim.sample_count_ = *count;
  CANOPY_RETURN_IF_ERROR(sim.placeLandmarks());
  return sim;
}

Expected<Simulator> Simulator::createRecorded(SplineTrajectory trajectory,
                                              const SimulatorConfig& config, std::uint64_t seed,
                                              double duration_s, std::vector<ImuSample> recorded,
                                              const std::string& recorded_path,
                                              std::vector<GroundTruthState> bias_reference) {
  CANOPY_RETURN_IF_ERROR(config.validate());
  Simulator sim(std::move(trajectory), config, seed);
  sim.period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / config.imu_rate_hz));
  sim.frame_stride_ =
      static_cast<std::int64_t>(std::llround(config.imu_rate_hz / config.camera_rate_hz));
  // A step at t needs the spline up to t + Δt (the midpoint of its interval, as simulated).
  const std::int64_t first_ns = sim.trajectory_.startNs();
  const std::int64_t last_ns = sim.trajectory_.endNs() - sim.period_ns_;
  const auto begin =
      std::lower_bound(recorded.begin(), recorded.end(), first_ns,
                       [](const ImuSample& s, std::int64_t t) { return s.t_ns < t; });
  const auto end = std::upper_bound(begin, recorded.end(), last_ns,
                                    [](std::int64_t t, const ImuSample& s) { return t < s.t_ns; });
  const auto overlap = static_cast<std::int64_t>(end - begin);
  if (overlap < sim.frame_stride_ + 1) {
    const std::string span = recorded.empty() ? std::string("no samples")
                                              : std::to_string(recorded.front().t_ns) + ".." +
                                                    std::to_string(recorded.back().t_ns) + " ns";
    return Status(StatusCode::kInvalidArgument,
                  recorded_path + ": the recorded IMU (" + span +
                      ") does not overlap the trajectory (" + std::to_string(first_ns) + ".." +
                      std::to_string(sim.trajectory_.endNs()) +
                      " ns) by one frame period: not the same recording or clock");
  }
  Expected<std::int64_t> count = samplesFor(duration_s, sim.period_ns_, overlap);
  if (!count.isOk()) return count.status();
  sim.stats_.imu_clipped_before = begin - recorded.begin();
  sim.stats_.imu_clipped_after =
      static_cast<std::int64_t>(recorded.size()) - sim.stats_.imu_clipped_before - *count;
  sim.recorded_.assign(begin, begin + *count);
  sim.recorded_path_ = recorded_path;
  sim.bias_reference_ = std::move(bias_reference);
  sim.sample_count_ = *count;
  sim.start_ns_ = sim.recorded_.front().t_ns;
  CANOPY_RETURN_IF_ERROR(sim.placeLandmarks());
  return sim;
}

void Simulator::referenceBiases(std::int64_t t_ns, Eigen::Vector3d* gyro, Eigen::Vector3d* acc) {
  const std::vector<GroundTruthState>& ref = bias_reference_;
  if (ref.empty()) {
    gyro->setZero();
    acc->setZero();
    return;
  }
  // The steps come in time order: the cursor only moves forward.
  while (bias_cursor_ + 1 < ref.size() && ref[bias_cursor_ + 1].t_ns <= t_ns) ++bias_cursor_;
  const GroundTruthState& a = ref[bias_cursor_];
  if (bias_cursor_ + 1 == ref.size() || t_ns <= a.t_ns) {
    *gyro = a.bias_gyro;
    *acc = a.bias_acc;
    return;
  }
  const GroundTruthState& b = ref[bias_cursor_ + 1];
  const double f = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  *gyro = a.bias_gyro + f * (b.bias_gyro - a.bias_gyro);
  *acc = a.bias_acc + f * (b.bias_acc - a.bias_acc);
}

Status Simulator::placeLandmarks() {
  // The room: the bounding box of the simulated part of the trajectory, grown by the margin.
  room_min_ = Eigen::Vector3d::Constant(1e300);
  room_max_ = Eigen::Vector3d::Constant(-1e300);
  const std::int64_t end =
      recorded_.empty() ? start_ns_ + sample_count_ * period_ns_ : recorded_.back().t_ns;
  const std::int64_t step = std::max<std::int64_t>(period_ns_, 50000000);
  for (std::int64_t t = start_ns_; t <= end; t += step) {
    const Eigen::Vector3d p =
        trajectory_.evaluate(std::min(t, trajectory_.endNs())).T_w_b.translation();
    room_min_ = room_min_.cwiseMin(p);
    room_max_ = room_max_.cwiseMax(p);
  }
  room_min_.array() -= config_.room_margin_m;
  room_max_.array() += config_.room_margin_m;

  const Eigen::Vector3d size = room_max_ - room_min_;
  if (!size.allFinite() || size.maxCoeff() > kMaxRoomExtentM) {
    return Status(StatusCode::kInvalidArgument,
                  "the trajectory's bounding box is not finite or larger than 10 km along an "
                  "axis (extent " +
                      std::to_string(size.maxCoeff()) + " m): not a trajectory to simulate");
  }
  const double surface = 2.0 * (size.x() * size.y() + size.y() * size.z() + size.z() * size.x());
  if (surface * config_.landmark_density_per_m2 > kMaxLandmarks) {
    return Status(StatusCode::kInvalidArgument,
                  "landmarks/density_per_m2 " + std::to_string(config_.landmark_density_per_m2) +
                      " on a room of " + std::to_string(surface) + " m² gives more than " +
                      std::to_string(static_cast<long long>(kMaxLandmarks)) + " landmarks");
  }
  detail::SimRng rng(seed_, kLandmarks);
  // Faces: the two faces normal to each axis (floor and ceiling for z).
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3;
    const int b = (axis + 2) % 3;
    const double area = size[a] * size[b];
    const auto count =
        static_cast<std::int64_t>(std::llround(area * config_.landmark_density_per_m2));
    for (int side = 0; side < 2; ++side) {
      for (std::int64_t i = 0; i < count; ++i) {
        Eigen::Vector3d p;
        p[axis] = side == 0 ? room_min_[axis] : room_max_[axis];
        p[a] = rng.uniform(room_min_[a], room_max_[a]);
        p[b] = rng.uniform(room_min_[b], room_max_[b]);
        landmarks_.push_back(p);
      }
    }
  }
  const std::size_t n = landmarks_.size();
  track_of_.assign(n, -1);
  track_length_.assign(n, 0);
  ended_in_frame_.assign(n, -1);
  projections_.resize(n);
  active_.reserve(static_cast<std::size_t>(config_.max_features_per_frame));
  kept_.reserve(static_cast<std::size_t>(config_.max_features_per_frame));
  candidates_.reserve(n);
  stats_.landmarks = static_cast<int>(n);
  return Status::ok();
}

bool Simulator::next(SimulationStep* step) {
  if (k_ >= sample_count_) return false;
  const bool recorded = !recorded_.empty();
  const std::int64_t t =
      recorded ? recorded_[static_cast<std::size_t>(k_)].t_ns : start_ns_ + k_ * period_ns_;
  const double dt = static_cast<double>(period_ns_) * 1e-9;
  const TrajectoryPoint mid = trajectory_.evaluate(t + period_ns_ / 2);
  const TrajectoryPoint now = trajectory_.evaluate(t);

  step->imu_true.t_ns = t;
  step->imu_true.gyro = mid.omega_b;
  step->imu_true.acc = mid.T_w_b.rotation().matrix().transpose() *
                       (mid.a_w + Eigen::Vector3d(0, 0, config_.gravity));

  step->state.t_ns = t;
  step->state.T_w_b = now.T_w_b;
  step->state.v_w = now.v_w;
  if (recorded) {
    step->imu = recorded_[static_cast<std::size_t>(k_)];
    referenceBiases(t, &step->state.bias_gyro, &step->state.bias_acc);
  } else {
    simulateImu(dt, step);
  }

  step->has_frame = k_ % frame_stride_ == 0;
  step->new_tracks.clear();
  if (step->has_frame) {
    step->frame.t_ns = t;
    makeFrame(k_ / frame_stride_, now.T_w_b, step);
  } else {
    step->frame.observations.clear();
    step->truth.clear();
  }
  ++stats_.imu_samples;
  ++k_;
  return true;
}

void Simulator::simulateImu(double dt, SimulationStep* step) {
  const double sigma_g = config_.gyro_noise_density / std::sqrt(dt);
  const double sigma_a = config_.acc_noise_density / std::sqrt(dt);
  step->imu.t_ns = step->imu_true.t_ns;
  for (int i = 0; i < 3; ++i) {
    step->imu.gyro[i] =
        step->imu_true.gyro[i] + bias_gyro_[i] + sigma_g * rng_imu_noise_.gaussian();
  }
  for (int i = 0; i < 3; ++i) {
    step->imu.acc[i] = step->imu_true.acc[i] + bias_acc_[i] + sigma_a * rng_imu_noise_.gaussian();
  }
  step->state.bias_gyro = bias_gyro_;
  step->state.bias_acc = bias_acc_;

  const double walk_g = config_.gyro_random_walk * std::sqrt(dt);
  const double walk_a = config_.acc_random_walk * std::sqrt(dt);
  for (int i = 0; i < 3; ++i) bias_gyro_[i] += walk_g * rng_bias_.gaussian();
  for (int i = 0; i < 3; ++i) bias_acc_[i] += walk_a * rng_bias_.gaussian();
}

void Simulator::endTrack(int landmark, std::int64_t frame_index) {
  ++stats_.ended_tracks;
  stats_.ended_track_frames += track_length_[static_cast<std::size_t>(landmark)];
  track_of_[static_cast<std::size_t>(landmark)] = -1;
  track_length_[static_cast<std::size_t>(landmark)] = 0;
  ended_in_frame_[static_cast<std::size_t>(landmark)] = frame_index;
}

void Simulator::makeFrame(std::int64_t frame_index, const Pose3& T_w_b, SimulationStep* step) {
  const SimulatorConfig& c = config_;
  const Pose3 T_c_w = (T_w_b * c.T_b_c).inverse();
  const Eigen::Matrix3d R_c_w = T_c_w.rotation().matrix();
  const Eigen::Vector3d t_c_w = T_c_w.translation();
  const double width = c.width;
  const double height = c.height;
  for (std::size_t i = 0; i < landmarks_.size(); ++i) {
    Projection& pr = projections_[i];
    const Eigen::Vector3d p = R_c_w * landmarks_[i] + t_c_w;
    pr.visible = false;
    if (!(p.z() >= c.min_depth_m && p.z() <= c.max_depth_m)) continue;
    const double inv_z = 1.0 / p.z();
    pr.u_left = c.fx * p.x() * inv_z + c.cx;
    pr.v = c.fy * p.y() * inv_z + c.cy;
    if (!(pr.u_left >= 0 && pr.u_left < width && pr.v >= 0 && pr.v < height)) continue;
    pr.u_right = c.fx * (p.x() - c.baseline) * inv_z + c.cx;
    pr.right_visible = pr.u_right >= 0 && pr.u_right < width;
    pr.visible = true;
  }

  // Continue the tracks that can be continued.
  kept_.clear();
  for (int lm : active_) {
    const std::size_t l = static_cast<std::size_t>(lm);
    const bool too_long =
        c.max_track_length_frames > 0 && track_length_[l] >= c.max_track_length_frames;
    const bool lost =
        c.track_loss_probability > 0 && rng_tracks_.uniform01() < c.track_loss_probability;
    if (projections_[l].visible && !too_long && !lost) {
      kept_.push_back(lm);
    } else {
      endTrack(lm, frame_index);
    }
  }
  active_.swap(kept_);

  // Start new tracks on visible, untracked landmarks, chosen at random, up to the cap.
  const auto cap = static_cast<std::size_t>(c.max_features_per_frame);
  if (frame_index % c.detect_every_n_frames == 0 && active_.size() < cap) {
    candidates_.clear();
    for (std::size_t i = 0; i < landmarks_.size(); ++i) {
      if (projections_[i].visible && track_of_[i] < 0 && ended_in_frame_[i] != frame_index) {
        candidates_.push_back(static_cast<int>(i));
      }
    }
    const std::size_t wanted = std::min(cap - active_.size(), candidates_.size());
    for (std::size_t j = 0; j < wanted; ++j) {  // partial Fisher-Yates shuffle
      const std::size_t pick = j + rng_tracks_.below(candidates_.size() - j);
      std::swap(candidates_[j], candidates_[pick]);
      const int lm = candidates_[j];
      track_of_[static_cast<std::size_t>(lm)] = next_track_id_;
      step->new_tracks.emplace_back(next_track_id_, lm);
      ++next_track_id_;
      active_.push_back(lm);
    }
  }

  // Observe.
  step->frame.observations.clear();
  step->truth.clear();
  for (int lm : active_) {
    const std::size_t l = static_cast<std::size_t>(lm);
    const Projection& pr = projections_[l];
    ++track_length_[l];
    StereoObservation o;
    o.track_id = track_of_[l];
    const double s = c.pixel_noise_sigma;
    o.u_left = pr.u_left + s * rng_pixels_.gaussian();
    o.v_left = pr.v + s * rng_pixels_.gaussian();
    const double right_noise = s * rng_pixels_.gaussian();
    if (pr.right_visible) {
      o.u_right = pr.u_right + right_noise;
      o.v_right = o.v_left;
    }
    ObservationTruth truth;
    truth.landmark = lm;
    if (c.outlier_fraction > 0 && rng_pixels_.uniform01() < c.outlier_fraction) {
      const double r = rng_pixels_.uniform(c.outlier_min_px, c.outlier_max_px);
      const double phi = rng_pixels_.uniform(0.0, 6.283185307179586);
      const double extra_disparity = rng_pixels_.uniform(-c.outlier_min_px, c.outlier_min_px);
      o.u_left += r * std::cos(phi);
      o.v_left += r * std::sin(phi);
      if (pr.right_visible) {
        o.u_right += r * std::cos(phi) + extra_disparity;
        o.v_right = o.v_left;
      }
      truth.outlier = true;
      ++stats_.outliers;
    }
    if (!o.hasRight()) ++stats_.mono_observations;
    step->frame.observations.push_back(o);
    step->truth.push_back(truth);
  }
  ++stats_.frames;
  if (active_.empty()) ++stats_.empty_frames;
  stats_.observations += static_cast<std::int64_t>(active_.size());
  stats_.max_observations_in_frame =
      std::max(stats_.max_observations_in_frame, static_cast<int>(active_.size()));
  stats_.tracks = next_track_id_;
}

StereoTracksCalibration Simulator::tracksCalibration() const {
  StereoTracksCalibration calib;
  calib.T_b_c = config_.T_b_c;
  calib.fx = config_.fx;
  calib.fy = config_.fy;
  calib.cx = config_.cx;
  calib.cy = config_.cy;
  calib.baseline = config_.baseline;
  calib.width = config_.width;
  calib.height = config_.height;
  calib.rate_hz = config_.camera_rate_hz;
  calib.pixel_noise_sigma = config_.pixel_noise_sigma;
  calib.comment = "canopy_simulate, seed " + std::to_string(seed_) + ": landmarks on the walls, " +
                  "floor and ceiling, up to " + std::to_string(config_.max_features_per_frame) +
                  " tracks per frame, pixel noise on u_left, v_left, u_right (v_right = v_left), " +
                  "outlier fraction " + std::to_string(config_.outlier_fraction);
  return calib;
}

ImuSensorInfo Simulator::imuSensorInfo() const {
  ImuSensorInfo info;
  info.rate_hz = config_.imu_rate_hz;
  if (!recorded_.empty()) {
    const SimulatorConfig datasheet;  // its defaults are the ADIS16448 datasheet values
    info.gyro_noise_density = datasheet.gyro_noise_density;
    info.gyro_random_walk = datasheet.gyro_random_walk;
    info.acc_noise_density = datasheet.acc_noise_density;
    info.acc_random_walk = datasheet.acc_random_walk;
    info.comment = "recorded IMU (ADIS16448), the samples of " + recorded_path_ +
                   " within the trajectory's span, as recorded; noise values: the ADIS16448 " +
                   "datasheet, as in EuRoC's imu0/sensor.yaml (the real sensor on the MAV is " +
                   "noisier: see canopy_imu_noise)";
    return info;
  }
  info.gyro_noise_density = config_.gyro_noise_density;
  info.gyro_random_walk = config_.gyro_random_walk;
  info.acc_noise_density = config_.acc_noise_density;
  info.acc_random_walk = config_.acc_random_walk;
  info.comment = "canopy_simulate, seed " + std::to_string(seed_) +
                 ": row t holds the value over [t, t + 1/rate_hz) (zero-order hold), the exact " +
                 "spline derivative at the middle of that interval; gravity " +
                 std::to_string(config_.gravity) + " m/s^2 along -z of the world frame";
  return info;
}

std::string Simulator::groundTruthComment() const {
  if (recorded_.empty()) {
    return "canopy_simulate ground truth: the spline state at every IMU timestamp, with the "
           "simulated biases";
  }
  return "canopy_simulate ground truth: the spline state at every recorded IMU timestamp, " +
         std::string(bias_reference_.empty()
                         ? "with zero biases (the trajectory file has none)"
                         : "with the biases of the trajectory file (ASL batch estimates), "
                           "interpolated in time");
}

}  // namespace canopy::datasets
