#include "vio/backend/backend.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "core/common/timing.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "smart_factors/stereo_projection_factor.h"
#include "vio/imu/bias_between_factor.h"
#include "vio/imu/combined_imu_factor.h"
#include "vio/imu/constant_velocity_factor.h"

namespace canopy::vio {
namespace {

using Clock = SteadyClock;

std::string ns(std::int64_t t) { return std::to_string(t) + " ns"; }

NoiseModel diagonalNoise(std::initializer_list<std::pair<int, double>> blocks) {
  int dim = 0;
  for (const auto& b : blocks) dim += b.first;
  Eigen::VectorXd sigmas(dim);
  int row = 0;
  for (const auto& [n, sigma] : blocks) {
    sigmas.segment(row, n).setConstant(sigma);
    row += n;
  }
  return NoiseModel::diagonal(sigmas).value();  // sigmas are validated positive
}

bool finite(const NavState& s) {
  return s.attitude().matrix().allFinite() && s.position().allFinite() && s.velocity().allFinite();
}

}  // namespace

const char* toString(KeyframeStatus status) {
  switch (status) {
    case KeyframeStatus::kTracking:
      return "tracking";
    case KeyframeStatus::kImuOnly:
      return "imu_only";
    case KeyframeStatus::kZeroMotion:
      return "zero_motion";
    case KeyframeStatus::kRecovered:
      return "recovered";
    case KeyframeStatus::kImuGap:
      return "imu_gap";
    case KeyframeStatus::kReinitialized:
      return "reinitialized";
    case KeyframeStatus::kFailed:
      return "failed";
  }
  return "unknown";
}

Expected<std::unique_ptr<Backend>> Backend::create(const BackendParams& params,
                                                   const ImuParams& imu,
                                                   const StereoCamera& camera) {
  CANOPY_RETURN_IF_ERROR(params.validate());
  const ImuParams inflated = params.inflate(imu);
  CANOPY_RETURN_IF_ERROR(inflated.validate());
  const StereoCalibration& K = camera.calibration();
  Expected<StereoCalibration> calib =
      StereoCalibration::create(K.fx, K.fy, K.skew, K.cx, K.cy, K.baseline);
  if (!calib.isOk()) return calib.status();
  if (K.width < 0 || K.height < 0) {
    return Status(StatusCode::kInvalidArgument,
                  "Backend::create: image size " + std::to_string(K.width) + "x" +
                      std::to_string(K.height) + " (0 for unknown, else positive)");
  }
  // A NaN in T_b_c would make every projection fail: the run would go on IMU-only, silently.
  if (!camera.bodyToCamera().matrix().allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "Backend::create: the camera extrinsics T_b_c are not finite");
  }
  return std::unique_ptr<Backend>(new Backend(params, inflated, camera));
}

Backend::Backend(const BackendParams& params, const ImuParams& imu, const StereoCamera& camera)
    : params_(params),
      imu_(imu),
      camera_(camera),
      smart_params_(params.smartParams()),
      landmark_noise_(observationNoise(smart_params_).value()),  // params validated by create()
      keyframe_policy_(params.keyframeCriteria(), camera.calibration(),
                       camera.bodyToCamera().rotation()),
      kf_rotation_pim_(imu, ImuBias(), ImuPreintegrator::Mode::kConstantBias),
      pim_(imu, ImuBias(), ImuPreintegrator::Mode::kCombined),
      rate_(imu, params.imu_interpolation,
            static_cast<std::int64_t>(params.imu_max_gap_s * 1e9)) {
  FixedLagSmootherOptions& options = smoother_options_;
  options.lag_ns = params.smootherLag();
  options.marginal_linearization = params.marginal_linearization;
  options.isam2.relinearize_skip = params.relinearize_skip;
  options.isam2.wildfire_threshold = params.wildfire_threshold;
  options.isam2.threads = params.threads;
  Eigen::VectorXd tx(6), tv(3), tb(6);
  tx << Eigen::Vector3d::Constant(params.relin_rotation),
      Eigen::Vector3d::Constant(params.relin_translation);
  tv.setConstant(params.relin_velocity);
  tb.setConstant(params.relin_bias);
  // Landmarks (landmark_continuity) relinearize at the poses' translation threshold.
  const Eigen::VectorXd tl = Eigen::Vector3d::Constant(params.relin_translation);
  options.isam2.relinearize_thresholds = {{'x', tx}, {'v', tv}, {'b', tb}, {'l', tl}};
  newSmoother();
}

void Backend::newSmoother() {
  smoother_ = std::make_unique<FixedLagSmoother>(smoother_options_);
  // The factors the smoother deletes: smart and IMU factors back to their pools, whose
  // storage the next keyframe's create() reuses; anything else is destroyed.
  smoother_->setRemovedFactorSink([](std::unique_ptr<NonlinearFactor> f) {
    if (dynamic_cast<const CombinedImuFactor*>(f.get()) != nullptr) {
      CombinedImuFactor::recycle(std::move(f));
    } else {
      SmartStereoFactor::recycle(std::move(f));
    }
  });
}

Status Backend::initialize(std::int64_t t_ns, const NavState& state, const ImuBias& bias) {
  if (initialized_ || static_init_) {
    return Status(StatusCode::kFailedPrecondition, "Backend::initialize: already initialized");
  }
  if (!finite(state) || !bias.vector().allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "Backend::initialize: non-finite state at " + ns(t_ns));
  }
  initialized_ = true;
  init_t_ns_ = t_ns;
  init_state_ = state;
  init_bias_ = bias;
  start_sigmas_ = {params_.init_rotation_sigma, params_.init_position_sigma,
                   params_.init_velocity_sigma, params_.init_accel_bias_sigma,
                   params_.init_gyro_bias_sigma};
  processReadyFrames();
  return Status::ok();
}

Status Backend::initializeStatic() {
  if (initialized_ || static_init_) {
    return Status(StatusCode::kFailedPrecondition,
                  "Backend::initializeStatic: already initialized");
  }
  static_init_ = true;
  processReadyFrames();
  return Status::ok();
}

Status Backend::addImu(const ImuSample& sample) {
  if (!sample.acc.allFinite() || !sample.gyro.allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "Backend::addImu: non-finite IMU sample at " + ns(sample.t_ns));
  }
  if (sample.acc.lpNorm<Eigen::Infinity>() > kMaxImuAcceleration ||
      sample.gyro.lpNorm<Eigen::Infinity>() > kMaxImuAngularRate) {
    char values[96];
    std::snprintf(values, sizeof(values), " (largest |a| %.3g m/s^2, |w| %.3g rad/s)",
                  sample.acc.lpNorm<Eigen::Infinity>(), sample.gyro.lpNorm<Eigen::Infinity>());
    return Status(StatusCode::kInvalidArgument, "Backend::addImu: IMU sample at " +
                                                    ns(sample.t_ns) + " is beyond any IMU's range" +
                                                    values);
  }
  if (!imu_buffer_.empty()) {
    const std::int64_t last = imu_buffer_.back().t_ns;
    if (sample.t_ns == last) {
      return Status(StatusCode::kAlreadyExists,
                    "Backend::addImu: repeated IMU timestamp " + ns(sample.t_ns));
    }
    if (sample.t_ns < last) {
      return Status(StatusCode::kInvalidArgument, "Backend::addImu: IMU sample at " +
                                                      ns(sample.t_ns) +
                                                      " is older than the last one, " + ns(last));
    }
  }
  imu_buffer_.push_back(sample);
  if (imu_buffer_.size() >= 2) {
    // Checked above (finite, increasing): cannot fail.
    (void)rate_.integrate(imu_buffer_[imu_buffer_.size() - 2], sample);
  }
  if (!initialized_) {
    // Before initialization only the recent past matters (the static window).
    const auto keep = static_cast<std::int64_t>((params_.static_duration_s + 1.0) * 1e9);
    if (!static_init_ && has_frame_) {
      // Given-state initialization pending: keep what the queued frames may need.
    } else {
      trimImu(sample.t_ns - keep);
    }
  }
  processReadyFrames();
  return Status::ok();
}

Status Backend::validateFrame(const StereoFrame& frame) {
  std::vector<std::int64_t>& ids = id_scratch_;
  ids.clear();
  for (const TrackObservation& o : frame.observations) {
    if (!std::isfinite(o.u_left) || !std::isfinite(o.v_left) || std::isinf(o.u_right)) {
      return Status(StatusCode::kInvalidArgument, "Backend::addFrame: frame " + ns(frame.t_ns) +
                                                      ", track " + std::to_string(o.track_id) +
                                                      ": non-finite pixel");
    }
    if (o.track_id < 0) {
      return Status(StatusCode::kInvalidArgument, "Backend::addFrame: frame " + ns(frame.t_ns) +
                                                      ": negative track id " +
                                                      std::to_string(o.track_id));
    }
    ids.push_back(o.track_id);
  }
  std::sort(ids.begin(), ids.end());
  const auto twice = std::adjacent_find(ids.begin(), ids.end());
  if (twice != ids.end()) {
    return Status(StatusCode::kInvalidArgument, "Backend::addFrame: frame " + ns(frame.t_ns) +
                                                    ": track " + std::to_string(*twice) +
                                                    " observed twice");
  }
  return Status::ok();
}

void Backend::screenObservations(StereoFrame* frame, BackendStats* stats) const {
  const StereoCalibration& K = camera_.calibration();
  std::vector<TrackObservation>& obs = frame->observations;
  std::size_t kept = 0;
  for (TrackObservation& o : obs) {
    if (!K.inImage(o.u_left, o.v_left)) {
      ++stats->outside_image_observations;
      continue;
    }
    if (!std::isnan(o.u_right)) {
      if (!K.inImage(o.u_right, o.v_left)) {
        ++stats->outside_image_observations;
        o.u_right = std::numeric_limits<double>::quiet_NaN();
      } else if (!(o.u_left - o.u_right > 0.0)) {
        ++stats->mono_disparity_observations;
        o.u_right = std::numeric_limits<double>::quiet_NaN();
      }
    }
    obs[kept++] = o;
  }
  obs.resize(kept);
}

Status Backend::addFrame(const StereoFrame& frame) {
  if (!initialized_ && !static_init_) {
    return Status(StatusCode::kFailedPrecondition,
                  "Backend::addFrame: frame " + ns(frame.t_ns) +
                      " before initialization (call initialize() or initializeStatic())");
  }
  if (initialized_ && frame.t_ns < init_t_ns_) {
    return Status(StatusCode::kFailedPrecondition, "Backend::addFrame: frame " + ns(frame.t_ns) +
                                                       " is before the initialization time " +
                                                       ns(init_t_ns_));
  }
  if (has_frame_ && frame.t_ns == last_frame_t_) {
    return Status(StatusCode::kAlreadyExists,
                  "Backend::addFrame: repeated frame timestamp " + ns(frame.t_ns));
  }
  if (has_frame_ && frame.t_ns < last_frame_t_) {
    return Status(StatusCode::kInvalidArgument, "Backend::addFrame: frame " + ns(frame.t_ns) +
                                                    " is older than the last one, " +
                                                    ns(last_frame_t_));
  }
  CANOPY_RETURN_IF_ERROR(validateFrame(frame));
  frames_.push(frame);
  has_frame_ = true;
  last_frame_t_ = frame.t_ns;
  processReadyFrames();
  return Status::ok();
}

bool Backend::popOutput(KeyframeOutput* out) {
  if (outputs_.empty()) return false;
  outputs_.popFront(out);
  return true;
}

void Backend::trimImu(std::int64_t keep_from_ns) {
  // Keep the sample that holds at keep_from_ns (the one straddling it).
  std::size_t first = 0;
  while (first + 1 < imu_buffer_.size() && imu_buffer_[first + 1].t_ns <= keep_from_ns) ++first;
  if (first > 0) imu_buffer_.erase(imu_buffer_.begin(), imu_buffer_.begin() + first);
}

std::int64_t Backend::keyStamp(std::uint64_t k, std::int64_t t_ns) const {
  return params_.lag_keyframes > 0 ? static_cast<std::int64_t>(k) : t_ns;
}

bool Backend::imuMeans(std::int64_t t_begin, std::int64_t t_end, std::int64_t block_ns,
                       Eigen::Vector3d* mean_acc, Eigen::Vector3d* mean_gyro) const {
  Eigen::Vector3d sa = Eigen::Vector3d::Zero(), sg = Eigen::Vector3d::Zero();
  int n = 0;
  for (const ImuSample& s : imu_buffer_) {
    if (s.t_ns < t_begin || s.t_ns >= t_end) continue;
    sa += s.acc;
    sg += s.gyro;
    ++n;
  }
  if (n < 2) return false;
  *mean_acc = sa / n;
  *mean_gyro = sg / n;
  // Blocks of block_ns from t_begin (the last one may be shorter).
  block_ns = std::max<std::int64_t>(1, block_ns);
  const auto block_still = [&](const Eigen::Vector3d& acc_sum, const Eigen::Vector3d& gyro_sum,
                               int count) {
    return count == 0 ||
           ((acc_sum / count - *mean_acc).cwiseAbs().maxCoeff() <= params_.static_max_acc_spread &&
            (gyro_sum / count - *mean_gyro).cwiseAbs().maxCoeff() <= params_.static_max_gyro_spread);
  };
  std::int64_t block = 0;
  sa.setZero();
  sg.setZero();
  n = 0;
  for (const ImuSample& s : imu_buffer_) {
    if (s.t_ns < t_begin || s.t_ns >= t_end) continue;
    const std::int64_t b = (s.t_ns - t_begin) / block_ns;
    if (b != block) {
      if (!block_still(sa, sg, n)) return false;
      block = b;
      sa.setZero();
      sg.setZero();
      n = 0;
    }
    sa += s.acc;
    sg += s.gyro;
    ++n;
  }
  return block_still(sa, sg, n);
}

bool Backend::tryStaticInit(std::int64_t t_ns) {
  const auto window = static_cast<std::int64_t>(params_.static_duration_s * 1e9);
  if (imu_buffer_.empty() || imu_buffer_.front().t_ns > t_ns - window) return false;
  Eigen::Vector3d acc, gyro;
  const auto block = static_cast<std::int64_t>(std::llround(params_.static_block_s * 1e9));
  if (!imuMeans(t_ns - window, t_ns, block, &acc, &gyro)) return false;
  // At rest the specific force is -g: rotate the (body-frame) mean force onto the world's up
  // axis by the smallest rotation (yaw is unobservable and left at that choice).
  const Eigen::Vector3d f_b = imu_.T_b_s.rotation() * acc;
  const Eigen::Vector3d up = -imu_.gravity_w.normalized();
  const Rot3 R_w_b(Eigen::Quaterniond::FromTwoVectors(f_b, up));
  initialized_ = true;
  static_init_ = false;
  init_t_ns_ = t_ns;
  init_state_ = NavState(R_w_b, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  init_bias_ = ImuBias(Eigen::Vector3d::Zero(), gyro);
  // The tilt from the accelerometer is off by about the unknown accelerometer bias over g.
  start_sigmas_ = {
      std::max(params_.init_rotation_sigma, params_.init_accel_bias_sigma / imu_.gravity_w.norm()),
      params_.init_position_sigma, params_.zero_velocity_sigma, params_.init_accel_bias_sigma,
      params_.init_gyro_bias_sigma};
  return true;
}

KeyframeDecision Backend::decideKeyframe(const StereoFrame& frame) {
  if (startsWindow()) {
    KeyframeDecision d;
    d.reason = KeyframeReason::kWindowStart;
    return d;
  }
  const std::int64_t dt_ns = frame.t_ns - last_kf_t_;
  // The body rotation since the keyframe from the gyro (at the keyframe's bias estimate), only
  // when a rule looks at it; identity when the IMU does not cover the interval.
  Rot3 R_kf_now;
  if (keyframe_policy_.needsRotation(dt_ns)) {
    kf_rotation_pim_.reset(last_bias_);
    if (kf_rotation_pim_
            .integrateInterval(imu_buffer_, last_kf_t_, frame.t_ns, params_.imu_interpolation)
            .isOk()) {
      R_kf_now = kf_rotation_pim_.deltaR();
    }
  }
  return keyframe_policy_.decide(frame.observations, last_kf_pixels_, R_kf_now, dt_ns);
}

void Backend::finish() {
  const std::size_t pending = frames_.size();
  processReadyFrames(pending);
}

void Backend::processReadyFrames(std::size_t force) {
  while (!frames_.empty()) {
    const bool covered = !imu_buffer_.empty() && imu_buffer_.back().t_ns >= frames_.front().t_ns;
    // Beyond max_pending_frames (or at finish()) the IMU is not waited for any longer.
    const bool overflow = frames_.size() > static_cast<std::size_t>(params_.max_pending_frames);
    if (!covered && !overflow && force == 0) break;
    if (force > 0) --force;
    if (!covered) ++faults_.frames_without_imu;
    frames_.popFront(&ready_frame_);
    StereoFrame& frame = ready_frame_;
    if (!initialized_) {
      if (!tryStaticInit(frame.t_ns)) {
        ++frames_before_init_;
        continue;
      }
    }
    if (frame.t_ns < init_t_ns_) {
      ++frames_before_init_;
      continue;
    }
    BackendStats screened;
    screenObservations(&frame, &screened);
    const KeyframeDecision decision = decideKeyframe(frame);
    if (!decision.keyframe()) continue;
    KeyframeOutput out = processKeyframe(frame);
    out.keyframe_decision = decision;
    out.stats.mono_disparity_observations = screened.mono_disparity_observations;
    out.stats.outside_image_observations = screened.outside_image_observations;
    pushOutput(std::move(out));
  }
}

void Backend::pushOutput(KeyframeOutput out) {
  if (outputs_.size() >= static_cast<std::size_t>(params_.max_outputs)) {
    outputs_.popFront();
    ++faults_.outputs_dropped;
  }
  outputs_.push(std::move(out));
}

void Backend::reset() { *this = Backend(params_, imu_, camera_); }

void Backend::restartWindow(const StartSigmas& sigmas) {
  newSmoother();
  // The landmarks go with the smoother that held them: the new window starts on smart factors.
  track_nodes_.clear(&tracks_);
  slot_nodes_.clear(&slot_track_);
  live_landmarks_ = 0;
  last_kf_pixels_.clear();
  plan_.triangulation_poses.clear();  // poses of the old window
  window_start_ = next_index_;
  start_sigmas_ = sigmas;
}

void Backend::addPriors(std::uint64_t k, const NavState& state, const ImuBias& bias,
                        const StartSigmas& sigmas, FactorGraph* graph) const {
  graph->emplace<PriorFactor<Pose3>>(X(k), state.pose(),
                                     diagonalNoise({{3, sigmas.rotation}, {3, sigmas.position}}));
  graph->emplace<PriorFactor<Eigen::Vector3d>>(V(k), state.velocity(),
                                               diagonalNoise({{3, sigmas.velocity}}));
  graph->emplace<PriorFactor<ImuBias>>(
      B(k), bias, diagonalNoise({{3, sigmas.accel_bias}, {3, sigmas.gyro_bias}}));
}

Status Backend::addGapFactors(std::uint64_t k, double dt_s, FactorGraph* graph) const {
  // A weak constant-velocity model over dt: the attitude held and the positions following
  // the velocities (ConstantVelocityFactor), the velocities and the biases each up to their
  // random walk.
  const double sq = std::sqrt(dt_s);
  const double sv = params_.imu_gap_velocity_sigma * sq;
  Expected<std::unique_ptr<ConstantVelocityFactor>> motion = ConstantVelocityFactor::create(
      X(k - 1), V(k - 1), X(k), V(k), dt_s, params_.imu_gap_rotation_sigma * sq, 0.5 * sv * dt_s);
  if (!motion.isOk()) return motion.status();
  graph->add(std::move(motion).value());
  graph->emplace<BetweenFactor<Eigen::Vector3d>>(V(k - 1), V(k), Eigen::Vector3d::Zero(),
                                                 diagonalNoise({{3, sv}}));
  Expected<std::unique_ptr<BiasBetweenFactor>> bias =
      BiasBetweenFactor::create(B(k - 1), B(k), imu_, dt_s);
  if (!bias.isOk()) return bias.status();
  graph->add(std::move(bias).value());
  return Status::ok();
}

void Backend::addZeroMotion(std::uint64_t k, FactorGraph* graph) const {
  graph->emplace<PriorFactor<Eigen::Vector3d>>(V(k), Eigen::Vector3d::Zero(),
                                               diagonalNoise({{3, params_.zero_velocity_sigma}}));
  graph->emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), Pose3(),
                                       diagonalNoise({{3, params_.zero_motion_rotation_sigma},
                                                      {3, params_.zero_motion_translation_sigma}}));
}

void Backend::Plan::clear() {
  graph.clear();
  values.clear();
  timestamp_nodes.clear(&timestamps);
  added.clear();
  extended.clear();
  extended_keys.clear();
  pending.clear();
  frozen.clear();
  converted.clear();
  remove.clear();
  landmark_observations.clear();
  rejected.clear();
  gated = 0;
  zero_motion = false;
  observations.clear();
  poses.clear();
}

void Backend::Plan::stamp(Key key, std::int64_t t) {
  timestamp_nodes.tryEmplace(&timestamps, key).first->second = t;
}

Backend::Track& Backend::findOrAddTrack(std::int64_t id) {
  Track& t = track_nodes_.findOrInsert(&tracks_, id, &Track::reset);
  // A track's pending observations: fewer than min_track_observations, or the newest
  // 2 * min_track_observations of a degenerate one (plan()).
  t.pending.reserve(static_cast<std::size_t>(2 * params_.min_track_observations));
  return t;
}

Status Backend::plan(const StereoFrame& frame, bool recovery, Plan* p) const {
  const std::uint64_t k = next_index_;
  const std::int64_t stamp = keyStamp(k, frame.t_ns);
  p->stamp(X(k), stamp);
  p->stamp(V(k), stamp);
  p->stamp(B(k), stamp);

  // Smart factors on a pose about to leave the window are not extended. With
  // landmark_continuity an observed track's factor becomes its landmark L(track) instead
  // (planLandmarkObservation). Otherwise the marginalization takes each of them whole into
  // the prior on the remaining window (Isam2::marginalizeLeaves deletes every factor on a
  // marginalized key and keeps its information, linearized at the current estimate, in the
  // marginal), and its track continues as a new factor. The smoother's own rule says which
  // keys leave; a factor's oldest pose is its first key.
  smoother_->keysLeaving(p->timestamps, &p->leaving);
  const std::vector<Key>& leaving = p->leaving;
  auto leaves = [&](Key key) { return std::binary_search(leaving.begin(), leaving.end(), key); };

  // The smoother's estimate of the window (not copied), and the prediction of X(k).
  const Values& estimate = smoother_->estimate();
  const Pose3& T_pred = current_prediction_.pose();
  for (const TrackObservation& o : frame.observations) {
    auto it = tracks_.find(o.track_id);
    const Track* track = it == tracks_.end() ? nullptr : &it->second;
    if (track != nullptr && track->rejected) continue;
    const StereoObservation obs{X(k), StereoMeasurement(o.u_left, o.u_right, o.v_left)};
    if (track != nullptr && track->landmark) {
      const Eigen::Vector3d& p_w = estimate.at<Eigen::Vector3d>(L(o.track_id));
      if (!planLandmarkObservation(o.track_id, obs, p_w, p)) ++p->gated;
      continue;
    }
    const SmartStereoFactor* f = nullptr;
    if (track != nullptr && track->slot) {
      f = dynamic_cast<const SmartStereoFactor*>(smoother_->factors().at(*track->slot));
      CANOPY_CHECK(f != nullptr) << "slot " << *track->slot << " of track " << o.track_id;
      if (std::any_of(f->keys().begin(), f->keys().end(), leaves)) {
        // At the window edge: the landmark, triangulated at the current estimate, becomes a
        // variable (with the new observation when it passes the gate). A factor without a
        // valid landmark leaves as without continuity, and so does one whose poses all leave
        // (its landmark would leave too).
        if (params_.landmark_continuity && !track->landmark_gone &&
            !std::all_of(f->keys().begin(), f->keys().end(), leaves)) {
          Expected<SmartStereoFactor::State> state = f->triangulate(estimate);
          if (state.isOk() && *state == SmartStereoFactor::State::kValid) {
            const Key l = L(o.track_id);
            CANOPY_RETURN_IF_ERROR(p->values.insert(l, f->point()));
            f->addProjectionFactors(l, &p->graph);
            p->remove.push_back(*track->slot);
            const std::size_t first = p->poses.size();
            p->poses.insert(p->poses.end(), f->keys().begin(), f->keys().end());
            p->converted.push_back({o.track_id, *track->slot, {first, p->poses.size()}});
            if (!planLandmarkObservation(o.track_id, obs, f->point(), p)) ++p->gated;
            continue;
          }
        }
        p->frozen.push_back(o.track_id);
        f = nullptr;
      }
    }
    if (f != nullptr) {
      // The gate needs a good prediction: none across an IMU gap (the triangulation's
      // outlier test still applies).
      if (f->state() == SmartStereoFactor::State::kValid && !passesGate(f->point(), obs.z)) {
        ++p->gated;
        continue;
      }
      p->extended.push_back({o.track_id, *track->slot, obs});
      continue;
    }
    std::vector<StereoObservation>& pending = p->candidate;
    pending.clear();
    if (track != nullptr && !track->slot) {
      for (const StereoObservation& q : track->pending) {
        if (!leaves(q.pose) && estimate.exists(q.pose)) pending.push_back(q);
      }
    }
    pending.push_back(obs);
    if (static_cast<int>(pending.size()) >= params_.min_track_observations) {
      Expected<std::unique_ptr<SmartStereoFactor>> f =
          SmartStereoFactor::create(pending, camera_, smart_params_);
      if (f.isOk()) {
        // The poses of the observations: the estimate's, and the prediction for X(k).
        Values& poses = p->triangulation_poses;
        for (const StereoObservation& q : pending) {
          if (q.pose == X(k)) {
            poses.insertOrAssign(q.pose, T_pred);
          } else {
            poses.insertOrAssign(q.pose, *estimate.findValue(q.pose));
          }
        }
        Expected<SmartStereoFactor::State> state = (*f)->triangulate(poses);
        if (state.isOk() && *state == SmartStereoFactor::State::kValid) {
          const std::size_t first = p->observations.size();
          p->observations.insert(p->observations.end(), pending.begin(), pending.end());
          p->added.push_back(
              {o.track_id, p->graph.add(std::move(f).value()), {first, p->observations.size()}});
          continue;
        }
        // Not added: the factor's storage goes back to the pool for the next new track.
        const bool rejected = state.isOk() && *state != SmartStereoFactor::State::kDegenerate;
        SmartStereoFactor::recycle(std::move(f).value());
        if (rejected) {
          p->rejected.push_back(o.track_id);
          continue;
        }
      }
      // Degenerate for now (too little parallax): keep the newest observations only.
      const auto cap = static_cast<std::size_t>(2 * params_.min_track_observations);
      if (pending.size() > cap) pending.erase(pending.begin(), pending.end() - cap);
    }
    const std::size_t first = p->observations.size();
    p->observations.insert(p->observations.end(), pending.begin(), pending.end());
    p->pending.push_back({o.track_id, {first, p->observations.size()}});
  }
  // The leaving poses are never read again (a pending observation of one is dropped above).
  for (Key key : leaving) p->triangulation_poses.erase(key);

  // (a walk over the tracks: only when there are landmarks to stamp)
  if (live_landmarks_ > 0 || !p->converted.empty()) stampLandmarks(leaves, stamp, p);

  // Inertial factors, priors.
  if (startsWindow()) {
    addPriors(k, current_prediction_, current_bias_, start_sigmas_, &p->graph);
  } else {
    if (interval_.imu_gap) {
      CANOPY_RETURN_IF_ERROR(addGapFactors(k, interval_.dt_s, &p->graph));
    } else {
      Expected<std::unique_ptr<CombinedImuFactor>> imu =
          CombinedImuFactor::create(X(k - 1), V(k - 1), B(k - 1), X(k), V(k), B(k), pim_);
      if (!imu.isOk()) return imu.status();
      p->graph.add(std::move(imu).value());
    }
    if (p->zero_motion) addZeroMotion(k, &p->graph);
    if (recovery) addPriors(k, current_prediction_, current_bias_, recoverySigmas(), &p->graph);
  }
  CANOPY_RETURN_IF_ERROR(p->values.insert(X(k), current_prediction_.pose()));
  CANOPY_RETURN_IF_ERROR(p->values.insert(V(k), current_prediction_.velocity()));
  CANOPY_RETURN_IF_ERROR(p->values.insert(B(k), current_bias_));
  return Status::ok();
}

bool Backend::passesGate(const Eigen::Vector3d& p_w, const StereoMeasurement& z) const {
  if (interval_.imu_gap) return true;
  StereoMeasurement zhat;
  if (!camera_.project(current_prediction_.pose(), p_w, &zhat)) return false;
  Eigen::Vector3d d = zhat - z;
  if (isMono(z)) d[1] = 0.0;
  return d.norm() <= params_.prediction_gate_px;
}

bool Backend::planLandmarkObservation(std::int64_t id, const StereoObservation& obs,
                                      const Eigen::Vector3d& p_w, Plan* p) const {
  if (!passesGate(p_w, obs.z)) return false;
  p->graph.emplace<StereoProjectionFactor>(
      obs.pose, L(id), usedMeasurement(obs.z, smart_params_.triangulation.min_disparity),
      camera_, landmark_noise_);
  p->landmark_observations.emplace_back(id, obs);
  return true;
}

template <class Leaves>
void Backend::stampLandmarks(const Leaves& leaves, std::int64_t stamp, Plan* p) const {
  const KeyTimestamps& stamps = smoother_->timestamps();
  const auto observed_now = [&](std::int64_t id) {
    return std::any_of(p->landmark_observations.begin(), p->landmark_observations.end(),
                       [id](const auto& o) { return o.first == id; });
  };
  // `poses`: [first, last).
  const auto restamp = [&](std::int64_t id, const Key* first, const Key* last, bool is_new) {
    std::optional<std::int64_t> t;
    for (const Key* pose = first; pose != last; ++pose) {
      if (!leaves(*pose)) {
        t = stamps.at(*pose);
        break;
      }
    }
    if (!t && observed_now(id)) t = stamp;
    // A new landmark has a pose that stays (plan() checked it).
    if (!t) return;
    if (is_new || stamps.at(L(id)) != *t) p->stamp(L(id), *t);
  };
  for (const Plan::Converted& c : p->converted) {
    restamp(c.track, p->poses.data() + c.poses.begin, p->poses.data() + c.poses.end, true);
  }
  for (const auto& [id, track] : tracks_) {
    if (track.landmark) {
      const std::vector<Key>& poses = track.landmark_poses;
      restamp(id, poses.data(), poses.data() + poses.size(), false);
    }
  }
}

KeyframeOutput Backend::processKeyframe(const StereoFrame& frame) {
  const Clock::time_point t_start = Clock::now();
  KeyframeOutput out;
  out.t_ns = frame.t_ns;
  out.index = next_index_;
  auto fail = [&](const Status& st) {
    out.status = st;
    out.keyframe_status = KeyframeStatus::kFailed;
    out.stats.seconds_total = secondsSince(t_start);
    ++faults_.failed_keyframes;
    // A failed keyframe changed nothing. After max_consecutive_failures of them the next
    // keyframe starts a new window from the last good state (a window that keeps failing
    // would otherwise fail forever).
    if (++consecutive_failures_ >= params_.max_consecutive_failures && !startsWindow()) {
      restart_reason_ = std::to_string(consecutive_failures_) +
                        " consecutive failed keyframes, the last: " + st.message();
      restartWindow(recoverySigmas());
    }
    return out;
  };
  Status st = predictKeyframe(frame.t_ns);
  out.stats.seconds_preintegrate = secondsSince(t_start);
  if (!st.isOk()) return fail(st);
  const bool zero_motion = isZeroMotion(frame);
  const bool restarted = startsWindow() && next_index_ > 0;
  if (injected_failures_ > 0) {
    --injected_failures_;
    return fail(Status(StatusCode::kFailedPrecondition,
                       "keyframe " + std::to_string(next_index_) + ": injected failure"));
  }
  Plan& p = plan_;
  p.zero_motion = zero_motion;
  FixedLagResult& result = update_result_;
  bool recovered = false;
  st = planAndUpdate(frame, &p, &result, &recovered, &out.stats);
  if (!st.isOk()) return fail(st);
  consecutive_failures_ = 0;
  const Clock::time_point t_output = Clock::now();
  commitTracks(frame, p, result, &out.stats);
  writeOutput(result, &out);
  if (restarted) {
    out.keyframe_status = KeyframeStatus::kReinitialized;
    out.reason = restart_reason_;
    ++faults_.reinitializations;
  } else if (recovered) {
    out.keyframe_status = KeyframeStatus::kRecovered;
  } else if (interval_.imu_gap) {
    out.keyframe_status = KeyframeStatus::kImuGap;
    out.reason = interval_.gap_reason;
  } else if (zero_motion) {
    out.keyframe_status = KeyframeStatus::kZeroMotion;
  } else if (p.added.empty() && p.extended.empty() && p.landmark_observations.empty()) {
    out.keyframe_status = KeyframeStatus::kImuOnly;
  }
  if (params_.keep_history) recordHistory(frame, p, out);
  advance(frame, out);
  out.stats.seconds_output = secondsSince(t_output);
  out.stats.seconds_total = secondsSince(t_start);
  return out;
}

Status Backend::predictKeyframe(std::int64_t t_ns) {
  const bool first = next_index_ == 0;
  const NavState& from_state = first ? init_state_ : last_state_;
  const ImuBias& from_bias = first ? init_bias_ : last_bias_;
  const std::int64_t from_t = first ? init_t_ns_ : last_kf_t_;
  current_prediction_ = from_state;
  current_bias_ = from_bias;
  pim_.reset(from_bias);
  interval_ = Interval();
  interval_.dt_s = static_cast<double>(t_ns - from_t) * 1e-9;
  if (t_ns <= from_t) return Status::ok();
  interval_.gap_reason = imuGap(from_t, t_ns);
  if (interval_.gap_reason.empty()) {
    const Status st = pim_.integrateInterval(imu_buffer_, from_t, t_ns, params_.imu_interpolation);
    if (st.isOk()) {
      current_prediction_ = pim_.predict(from_state, from_bias);
      return Status::ok();
    }
    interval_.gap_reason = "the IMU cannot be preintegrated: " + st.message();
  }
  // Across the gap: constant velocity, and the attitude turning at the rate it had between
  // the two previous keyframes (held when there is no such rate).
  interval_.imu_gap = true;
  ++faults_.imu_gaps;
  const Pose3& T = from_state.pose();
  const Eigen::Vector3d p = T.translation() + from_state.velocity() * interval_.dt_s;
  Rot3 R = T.rotation();
  if (!first && previous_kf_dt_s_ > 0.0) {
    const Eigen::Vector3d w_b = T.rotation().boxminus(previous_kf_R_) / previous_kf_dt_s_;
    R = T.rotation() * Rot3::exp(w_b * interval_.dt_s);
  }
  current_prediction_ = NavState(Pose3(R, p), from_state.velocity());
  return Status::ok();
}

std::string Backend::imuGap(std::int64_t t_begin, std::int64_t t_end) const {
  const auto max_gap = static_cast<std::int64_t>(params_.imu_max_gap_s * 1e9);
  // The sample holding at t_begin (the last one at or before it), then every later one up
  // to t_end, then t_end itself: no two consecutive of these may be more than max_gap apart.
  auto it = std::upper_bound(imu_buffer_.begin(), imu_buffer_.end(), t_begin,
                             [](std::int64_t t, const ImuSample& s) { return t < s.t_ns; });
  std::int64_t prev = t_begin;
  if (it != imu_buffer_.begin()) {
    prev = std::prev(it)->t_ns;
  } else if (it == imu_buffer_.end() || it->t_ns - t_begin > max_gap) {
    return "no IMU sample within " + std::to_string(params_.imu_max_gap_s) + " s after " +
           ns(t_begin);
  }
  for (; it != imu_buffer_.end() && it->t_ns <= t_end; ++it) {
    if (it->t_ns - prev > max_gap) {
      return "IMU gap of " + std::to_string(static_cast<double>(it->t_ns - prev) * 1e-9) +
             " s from " + ns(prev) + " to " + ns(it->t_ns);
    }
    prev = it->t_ns;
  }
  if (t_end - prev <= max_gap) return std::string();
  if (it == imu_buffer_.end()) {
    return "no IMU after " + ns(prev) + ", before the keyframe at " + ns(t_end);
  }
  return "IMU gap of " + std::to_string(static_cast<double>(it->t_ns - prev) * 1e-9) +
         " s from " + ns(prev) + " to " + ns(it->t_ns);
}

bool Backend::isZeroMotion(const StereoFrame& frame) {
  if (startsWindow() || interval_.imu_gap || !params_.zero_motion_enabled) return false;
  Eigen::Vector3d acc, gyro;
  // Sample by sample: a hovering platform's means can be as still as a standing one's, its
  // samples are not (0.1 s means would let a slow hover pass as no motion).
  if (!imuMeans(last_kf_t_, frame.t_ns, 1, &acc, &gyro)) return false;
  const bool still = (gyro - last_bias_.gyro).norm() < params_.zero_motion_max_gyro &&
                     std::abs((acc - last_bias_.acc).norm() - imu_.gravity_w.norm()) <
                         params_.zero_motion_max_acc;
  // The median left-pixel motion of the tracks also seen in the previous keyframe.
  const double pixels = keyframe_policy_.medianPixelMotion(frame.observations, last_kf_pixels_);
  return still && (std::isnan(pixels) || pixels < params_.zero_motion_max_pixel_motion);
}

Status Backend::planAndUpdate(const StereoFrame& frame, Plan* p, FixedLagResult* result,
                              bool* recovered, BackendStats* stats) {
  const std::uint64_t k = next_index_;
  const bool zero_motion = p->zero_motion;
  for (int attempt = 0; attempt < 2; ++attempt) {
    p->clear();
    p->zero_motion = zero_motion;
    const Clock::time_point t_plan = Clock::now();
    Status st = plan(frame, attempt == 1, p);
    stats->seconds_tracks += secondsSince(t_plan);
    if (!st.isOk()) return st;
    const Clock::time_point t_update = Clock::now();
    applyExtensions(p);
    const bool updated = smoother_
                             ->update(std::move(p->graph), p->values, p->timestamps, p->remove,
                                      p->extended_keys, result)
                             .isOk();
    stats->seconds_update += secondsSince(t_update);
    if (updated) {
      *recovered = attempt == 1;
      return Status::ok();
    }
    undoExtensions(*p);
    if (attempt == 1 || startsWindow()) break;
  }
  return Status(result->status.code(), "keyframe " + std::to_string(k) + " at " +
                                           ns(frame.t_ns) + ": " + result->status.message());
}

void Backend::applyExtensions(Plan* p) {
  p->extended_keys.clear();
  auto kept = p->extended.begin();
  for (const Extended& e : p->extended) {
    // The slot holds the track's smart factor (plan() checked it).
    auto* f = static_cast<SmartStereoFactor*>(smoother_->mutableFactor(e.slot));
    if (!f->addObservation(e.observation).isOk()) continue;
    p->extended_keys.emplace_back(e.slot, e.observation.pose);
    *kept++ = e;
  }
  p->extended.erase(kept, p->extended.end());
}

void Backend::undoExtensions(const Plan& p) {
  for (const Extended& e : p.extended) {
    static_cast<SmartStereoFactor*>(smoother_->mutableFactor(e.slot))->undoAddObservation();
  }
}

void Backend::commitTracks(const StereoFrame& frame, const Plan& p, const FixedLagResult& result,
                           BackendStats* stats) {
  const std::uint64_t k = next_index_;
  for (FactorSlot s : result.removed_factor_slots) {
    stats->frozen_tracks += static_cast<int>(slot_nodes_.erase(&slot_track_, s));
  }
  for (std::int64_t id : p.frozen) {
    auto it = tracks_.find(id);
    if (it != tracks_.end()) it->second.slot.reset();
  }
  for (const Plan::Converted& c : p.converted) {
    Track& t = findOrAddTrack(c.track);
    slot_nodes_.erase(&slot_track_, c.slot);
    t.slot.reset();
    t.landmark = true;
    t.landmark_poses.assign(p.poses.begin() + c.poses.begin, p.poses.begin() + c.poses.end);
    ++live_landmarks_;
    ++stats->new_landmarks;
  }
  for (const auto& [id, obs] : p.landmark_observations) {
    Track& t = findOrAddTrack(id);
    t.last_keyframe = k;
    t.landmark_poses.push_back(obs.pose);
    if (params_.keep_history) history_tracks_[id].push_back(obs);
    ++stats->landmark_observations;
  }
  for (Key key : result.marginalized_keys) {
    if (key.chr() != L(0).chr()) continue;
    auto it = tracks_.find(static_cast<std::int64_t>(key.index()));
    if (it == tracks_.end() || !it->second.landmark) continue;
    it->second.landmark = false;
    it->second.landmark_gone = true;
    it->second.landmark_poses.clear();
    --live_landmarks_;
    ++stats->marginalized_landmarks;
  }
  for (const Added& a : p.added) {
    Track& t = findOrAddTrack(a.track);
    const FactorSlot slot = result.new_factor_slots[a.index];
    t.slot = slot;
    t.pending.clear();
    t.last_keyframe = k;
    slot_nodes_.tryEmplace(&slot_track_, slot).first->second = a.track;
    if (params_.keep_history) {
      std::vector<StereoObservation>& h = history_tracks_[a.track];
      h.insert(h.end(), p.observations.begin() + a.observations.begin,
               p.observations.begin() + a.observations.end);
    }
    ++stats->new_tracks;
  }
  for (const Extended& e : p.extended) {
    findOrAddTrack(e.track).last_keyframe = k;
    if (params_.keep_history) history_tracks_[e.track].push_back(e.observation);
    ++stats->extended_tracks;
  }
  for (const auto& [id, pending] : p.pending) {
    Track& t = findOrAddTrack(id);
    t.pending.assign(p.observations.begin() + pending.begin, p.observations.begin() + pending.end);
    t.last_keyframe = k;
  }
  for (std::int64_t id : p.rejected) {
    Track& t = findOrAddTrack(id);
    t.rejected = true;
    t.pending.clear();
    t.last_keyframe = k;
  }
  for (const TrackObservation& o : frame.observations) {
    auto it = tracks_.find(o.track_id);
    if (it != tracks_.end()) it->second.last_keyframe = k;
  }
  // Tracks not seen in this keyframe have ended (ids are never reused); a track with a live
  // factor or landmark is kept until it leaves with the window. A slot that no longer holds
  // the track's factor (marginalized): the track restarts with its next observation.
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    Track& t = it->second;
    if (t.slot && slot_track_.count(*t.slot) == 0) t.slot.reset();
    // The landmark's poses that left with this update (the oldest: marginalized in order).
    std::vector<Key>& poses = t.landmark_poses;
    std::size_t gone = 0;
    while (gone < poses.size() && !smoother_->estimate().exists(poses[gone])) ++gone;
    poses.erase(poses.begin(), poses.begin() + static_cast<std::ptrdiff_t>(gone));
    if (t.last_keyframe < k && !t.slot && !t.landmark) {
      it = track_nodes_.erase(&tracks_, it);
    } else {
      ++it;
    }
  }
  stats->restarted_tracks = static_cast<int>(p.frozen.size());
  stats->rejected_tracks = static_cast<int>(p.rejected.size());
  stats->gated_observations = p.gated;
}

void Backend::writeOutput(const FixedLagResult& result, KeyframeOutput* out) {
  const std::uint64_t k = next_index_;
  // The new keys are the newest in the smoother after a successful update.
  const Values& estimate = smoother_->estimate();
  out->T_w_b = estimate.at<Pose3>(X(k));
  out->v_w = estimate.at<Eigen::Vector3d>(V(k));
  out->bias = estimate.at<ImuBias>(B(k));
  BackendStats& stats = out->stats;
  stats.factors = static_cast<int>(smoother_->factors().size());
  stats.smart_factors = static_cast<int>(slot_track_.size());
  stats.explicit_landmarks = live_landmarks_;
  for (const auto& [slot, id] : slot_track_) {
    const auto* f = static_cast<const SmartStereoFactor*>(smoother_->factors().at(slot));
    if (f != nullptr && f->state() == SmartStereoFactor::State::kValid) ++stats.landmarks;
  }
  stats.cliques = result.cliques;
  stats.relinearized = result.isam2.variables_relinearized;
  stats.reeliminated = result.isam2.variables_reeliminated;
  stats.marginalized = static_cast<int>(result.marginalized_keys.size());
  stats.seconds_isam2_relinearize = result.isam2.seconds_relinearize;
  stats.seconds_isam2_ordering = result.isam2.seconds_ordering;
  stats.seconds_isam2_eliminate = result.isam2.seconds_eliminate;
  stats.seconds_isam2_backsubstitute = result.isam2.seconds_backsubstitute;
  stats.seconds_marginalize = result.seconds_marginalize;
  const bool want_cov = covariance_requested_ ||
                        (params_.covariance_every_n_keyframes > 0 &&
                         k % static_cast<std::uint64_t>(params_.covariance_every_n_keyframes) == 0);
  if (want_cov) {
    // The joint marginal of the newest state (its keys are eliminated last, so they lie on
    // one path from the root), with the cross terms between pose, velocity and bias.
    Eigen::MatrixXd joint;
    if (smoother_->jointMarginalCovariance({X(k), V(k), B(k)}, &joint).isOk()) {
      out->covariance = Matrix15d(joint);
    }
    covariance_requested_ = false;
  }
}

void Backend::recordHistory(const StereoFrame& frame, const Plan& p, const KeyframeOutput& out) {
  HistoryKeyframe h;
  h.t_ns = frame.t_ns;
  if (startsWindow()) {
    h.start = HistoryStart{current_prediction_, current_bias_, start_sigmas_};
  } else if (interval_.imu_gap) {
    h.gap_s = interval_.dt_s;
  } else {
    h.pim = pim_;
  }
  h.zero_motion = p.zero_motion;
  h.state = NavState(out.T_w_b, out.v_w);
  h.bias = out.bias;
  history_.push_back(std::move(h));
  for (std::int64_t id : p.rejected) history_tracks_.erase(id);
}

void Backend::advance(const StereoFrame& frame, const KeyframeOutput& out) {
  if (next_index_ > 0) {
    previous_kf_R_ = last_state_.pose().rotation();
    previous_kf_dt_s_ = static_cast<double>(frame.t_ns - last_kf_t_) * 1e-9;
  }
  next_index_ += 1;
  last_kf_t_ = frame.t_ns;
  last_state_ = NavState(out.T_w_b, out.v_w);
  last_bias_ = out.bias;
  last_kf_pixels_.clear();
  for (const TrackObservation& o : frame.observations) {
    last_kf_pixels_.emplace_back(o.track_id, Eigen::Vector2d(o.u_left, o.v_left));
  }
  // Sorted by id (ids are unique in a frame: validateFrame refuses repeats).
  std::sort(last_kf_pixels_.begin(), last_kf_pixels_.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  trimImu(last_kf_t_);
  rate_.anchor(out.index, last_kf_t_, last_state_, last_bias_, out.covariance);
  for (std::size_t i = 1; i < imu_buffer_.size(); ++i) {
    (void)rate_.integrate(imu_buffer_[i - 1], imu_buffer_[i]);  // checked by addImu
  }
}

Status Backend::buildBatchProblem(FactorGraph* graph, Values* initial) const {
  if (!params_.keep_history) {
    return Status(StatusCode::kFailedPrecondition,
                  "Backend::buildBatchProblem needs BackendParams::keep_history");
  }
  if (history_.empty()) {
    return Status(StatusCode::kFailedPrecondition, "Backend::buildBatchProblem: no keyframes");
  }
  for (std::uint64_t k = 0; k < history_.size(); ++k) {
    const HistoryKeyframe& h = history_[k];
    initial->insertOrAssign(X(k), h.state.pose());
    initial->insertOrAssign(V(k), h.state.velocity());
    initial->insertOrAssign(B(k), h.bias);
    if (h.start) {
      addPriors(k, h.start->state, h.start->bias, h.start->sigmas, graph);
      continue;
    }
    if (h.pim) {
      Expected<std::unique_ptr<CombinedImuFactor>> imu =
          CombinedImuFactor::create(X(k - 1), V(k - 1), B(k - 1), X(k), V(k), B(k), *h.pim);
      if (!imu.isOk()) return imu.status();
      graph->add(std::move(imu).value());
    } else {
      CANOPY_RETURN_IF_ERROR(addGapFactors(k, h.gap_s, graph));
    }
    if (h.zero_motion) addZeroMotion(k, graph);
  }
  // Tracks in id order, so that the graph does not depend on hashing.
  std::vector<std::int64_t> ids;
  ids.reserve(history_tracks_.size());
  for (const auto& [id, obs] : history_tracks_) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  for (std::int64_t id : ids) {
    const std::vector<StereoObservation>& obs = history_tracks_.at(id);
    if (static_cast<int>(obs.size()) < params_.min_track_observations) continue;
    Expected<std::unique_ptr<SmartStereoFactor>> f =
        SmartStereoFactor::create(obs, camera_, smart_params_);
    if (!f.isOk()) return f.status();
    graph->add(std::move(f).value());
  }
  return Status::ok();
}

}  // namespace canopy::vio
