// Backend: the stereo-inertial fixed-lag back end that a front end links against
// (DESIGN.md; Kimera-VIO's VioBackend plays the same role). It puts together the IMU
// preintegration with CombinedImuFactor (vio/imu/), smart stereo factors (smart_factors/)
// and the FixedLagSmoother (core/smoother/).
//
//   auto backend = Backend::create(params, imu_params, camera).value();
//   backend->initialize(t0_ns, NavState(T_w_b, v_w), bias);   // or initializeStatic()
//   for each sensor message, in arrival order:
//     backend->addImu(sample);        // Status
//     backend->addFrame(frame);       // Status; the frame waits until the IMU covers it
//     KeyframeOutput out;
//     while (backend->popOutput(&out)) ...
//
// State per keyframe k: X(k) Pose3 T_w_b, V(k) velocity (world), B(k) ImuBias, with key
// timestamps t_k (or k with a lag in keyframes). Per keyframe:
//   1. preintegrate the IMU over [t_{k-1}, t_k] at the bias estimate of B(k-1), predict the
//      state, add CombinedImuFactor(k-1, k);
//   2. no-motion check (IMU still and tracks not moving): zero-velocity prior on V(k) and an
//      identity BetweenFactor X(k-1) → X(k);
//   3. a smart factor on a pose about to leave the window (FixedLagSmoother::keysLeaving) is
//      not extended. With landmark_continuity, when its track is observed again (and the
//      observation passes the gate) it becomes an explicit landmark L(track): the smart
//      factor is removed and a StereoProjectionFactor per observation added in the same
//      update (the leaving pose's one goes into the marginal, on L and the remaining window).
//      L is stamped with the time of its oldest observation still in the window, re-stamped
//      when that pose leaves, so that it is eliminated before the poses that saw it (as the
//      smart factor's Schur complement eliminates it) and leaves with its newest observation
//      (stampLandmarks). Otherwise the marginalization takes the smart factor whole into the
//      prior on the remaining window, and its track continues as a new factor;
//   4. tracks: an observation extends its track's smart factor (in place), or adds a
//      projection factor on its landmark L(track), after a gate against the landmark
//      projected at the predicted pose; a track becomes a factor once it has
//      min_track_observations keyframes and triangulates without outliers; tracks that fail
//      are rejected for good;
//   5. FixedLagSmoother::update; when it fails (e.g. a singular system) the update is
//      retried once with weak priors on the new state at its prediction (KeyframeStatus
//      kRecovered); when that fails too the keyframe is dropped, the state is as before it
//      and the output carries the error.
//
// Bad input never changes the state: addImu() refuses non-finite samples and samples beyond
// any IMU's range (kMaxImuAcceleration, kMaxImuAngularRate; kInvalidArgument), a repeated
// timestamp (kAlreadyExists) and one that goes back (kInvalidArgument); addFrame()
// refuses frames before initialization (kFailedPrecondition), frames not after the previous
// one, observations with non-finite left pixels or a track id twice (kInvalidArgument).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/common/expected.h"
#include "core/graph/factor_graph.h"
#include "core/graph/values.h"
#include "core/manifold/imu_bias.h"
#include "core/manifold/nav_state.h"
#include "core/smoother/fixed_lag_smoother.h"
#include "smart_factors/smart_stereo_factor.h"
#include "smart_factors/stereo_camera.h"
#include "vio/backend/backend_params.h"
#include "vio/backend/imu_rate.h"
#include "vio/backend/keyframe_policy.h"
#include "core/graph/node_pool.h"
#include "vio/backend/ring_queue.h"
#include "vio/imu/imu_params.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {

// One observation of a feature track in a rectified stereo frame [px]; u_right NaN (the
// default) when the point was not matched in the right image. A right pixel whose disparity
// u_left - u_right is not positive (pixel noise on a distant point, or a wrong match) is used
// as monocular; an observation whose left pixel lies outside the image (when the camera's
// calibration gives the image size) is refused, and one whose right pixel does is used as
// monocular. Both are counted in BackendStats.
struct TrackObservation {
  std::int64_t track_id = 0;
  double u_left = 0.0;
  double v_left = 0.0;
  double u_right = std::numeric_limits<double>::quiet_NaN();
};

struct StereoFrame {
  std::int64_t t_ns = 0;
  std::vector<TrackObservation> observations;
};

enum class KeyframeStatus {
  kTracking,    // visual and inertial factors
  kImuOnly,     // no smart factor on the new pose: the state continues on the IMU
  kZeroMotion,  // the no-motion priors were added
  kRecovered,   // the smoother refused the update; accepted with the recovery priors
  kImuGap,      // no IMU across the interval (BackendParams::imu_max_gap_s): went on vision
                // with the constant-velocity prior (see reason)
  kReinitialized,  // a new window from the last good state (see reason)
  kFailed,      // both attempts failed: keyframe dropped, state unchanged (see status)
};
const char* toString(KeyframeStatus status);

struct BackendStats {
  int factors = 0;        // live factors in the smoother (incl. frozen and marginal)
  int smart_factors = 0;  // live smart factors
  int landmarks = 0;      // live smart factors with a valid triangulation
  // landmark_continuity: live landmark variables L(track); those created (from a smart factor
  // at the window edge) and marginalized by this keyframe; its observations added to them.
  int explicit_landmarks = 0;
  int new_landmarks = 0, marginalized_landmarks = 0, landmark_observations = 0;
  // frozen_tracks: smart factors that left with the window (marginalized into the prior).
  int new_tracks = 0, extended_tracks = 0, frozen_tracks = 0, rejected_tracks = 0;
  // Observed tracks whose factor left with the window: each restarts as a new smart factor
  // (the same landmark twice); with landmark_continuity only when the landmark could not be
  // made a variable (no valid triangulation, or its observation was gated).
  int restarted_tracks = 0;
  int gated_observations = 0;
  // Observations of the keyframe's frame used as monocular because their disparity was not
  // positive; pixels outside the image refused (a left one drops the observation, a right one
  // makes it monocular).
  int mono_disparity_observations = 0;
  int outside_image_observations = 0;
  int cliques = 0;
  int relinearized = 0;
  int reeliminated = 0;
  int marginalized = 0;
  // Wall time per phase [s].
  double seconds_total = 0.0;
  double seconds_preintegrate = 0.0;
  double seconds_tracks = 0.0;  // smart factor creation / extension + gating
  double seconds_update = 0.0;  // FixedLagSmoother::update
  double seconds_isam2_relinearize = 0.0, seconds_isam2_ordering = 0.0;
  double seconds_isam2_eliminate = 0.0, seconds_isam2_backsubstitute = 0.0;
  double seconds_marginalize = 0.0;
  double seconds_output = 0.0;  // estimate, landmark count, covariance
};

struct KeyframeOutput {
  Status status;  // not ok only with KeyframeStatus::kFailed
  KeyframeStatus keyframe_status = KeyframeStatus::kTracking;
  // Which keyframe rule made the frame a keyframe (KeyframePolicy), with what it measured.
  KeyframeDecision keyframe_decision;
  std::int64_t t_ns = 0;
  std::uint64_t index = 0;  // keyframe index k (keys X(k), V(k), B(k))
  Pose3 T_w_b;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  ImuBias bias;
  // 15x15 marginal covariance in the order (δθ, δp, δv, δb_a, δb_g) of the smoother's
  // tangent spaces (X: right perturbation (ω, ρ); V: world; B: (acc, gyro)): the joint
  // marginal of X(k), V(k), B(k), cross terms included.
  std::optional<Matrix15d> covariance;
  BackendStats stats;
  // Why the keyframe is kImuGap or kReinitialized (empty otherwise).
  std::string reason;
};

// Faults the back end met and handled since it was created (or reset), for reports.
struct BackendFaults {
  int imu_gaps = 0;            // keyframes whose interval had an IMU gap
  int frames_without_imu = 0;  // processed before the IMU covered them (queue full, finish())
  int outputs_dropped = 0;     // the output queue was full
  int failed_keyframes = 0;
  int reinitializations = 0;
};

class Backend {
 public:
  // kInvalidArgument for invalid params or IMU params (named); the camera's calibration is
  // checked by StereoCalibration::create.
  static Expected<std::unique_ptr<Backend>> create(const BackendParams& params,
                                                   const ImuParams& imu,
                                                   const StereoCamera& camera);

  // The state at t_ns (e.g. ground truth for a replay). The first keyframe is the first
  // frame at or after t_ns; the state is propagated to it on the IMU. kFailedPrecondition
  // when already initialized, kInvalidArgument for a non-finite state.
  Status initialize(std::int64_t t_ns, const NavState& state, const ImuBias& bias);
  // Initializes by itself at the first frame that has static_duration_s of still IMU before
  // it: attitude from the averaged accelerometer (gravity direction, yaw 0), gyro bias from
  // the averaged gyro, zero velocity and accelerometer bias, position 0. Until then frames
  // are refused with kFailedPrecondition ("waiting for a static start").
  Status initializeStatic();
  bool initialized() const { return initialized_; }

  // A component above these is not a measurement (MEMS IMUs saturate at tens of g and a few
  // thousand deg/s) but corrupt data, which would overflow the preintegration.
  static constexpr double kMaxImuAcceleration = 1e4;  // m/s², about 1000 g
  static constexpr double kMaxImuAngularRate = 1e3;   // rad/s
  Status addImu(const ImuSample& sample);
  // Queued; processed as soon as an IMU sample at or after its time has arrived.
  Status addFrame(const StereoFrame& frame);
  // Outputs of processed keyframes, oldest first.
  bool popOutput(KeyframeOutput* out);
  // The IMU-rate state at t_ns (vio/backend/imu_rate.h): the newest keyframe's estimate
  // propagated incrementally with the samples added since, extrapolated with the newest
  // sample held up to imu_max_gap_s after it; with the covariance when the keyframe's output
  // had one. t_ns from the newest sample's time on; errors as ImuRatePropagator::predict.
  Expected<ImuRateState> predict(std::int64_t t_ns) const { return rate_.predict(t_ns); }
  const ImuRatePropagator& imuRate() const { return rate_; }
  // End of the streams: processes the frames still waiting for IMU that will not come (each
  // counted in faults().frames_without_imu).
  void finish();
  // Back to the state right after create(): not initialized, no window, no queued input,
  // counts zero. For a caller that restarts the estimation itself.
  void reset();
  const BackendFaults& faults() const { return faults_; }
  // For tests of the recovery policy: the next `n` keyframe updates fail (kFailedPrecondition,
  // "injected failure") before anything changes, as a refused update would.
  void injectUpdateFailures(int n) { injected_failures_ = n; }
  // The marginal covariance is computed at the next keyframe.
  void requestCovariance() { covariance_requested_ = true; }

  std::uint64_t numKeyframes() const { return next_index_; }
  // Frames given to addFrame() and not yet decided on (waiting for the IMU to cover them).
  std::size_t pendingFrames() const { return frames_.size(); }
  // The time of the newest keyframe (nullopt before the first).
  std::optional<std::int64_t> lastKeyframeTime() const {
    return next_index_ > 0 ? std::optional<std::int64_t>(last_kf_t_) : std::nullopt;
  }
  // Frames dropped because they came before the initialization (static start).
  int framesBeforeInit() const { return frames_before_init_; }
  const FixedLagSmoother& smoother() const { return *smoother_; }
  const BackendParams& params() const { return params_; }
  const StereoCamera& camera() const { return camera_; }

  // With params.keep_history: the same factors over all keyframes without marginalization
  // (priors, every CombinedImuFactor, zero-motion factors, one smart factor per track with
  // all its accepted observations), and as initial values the state each keyframe had when
  // it was output. kFailedPrecondition without keep_history.
  Status buildBatchProblem(FactorGraph* graph, Values* initial) const;

 private:
  struct Track {
    std::vector<StereoObservation> pending;  // keyframe observations not in a factor yet
    std::optional<FactorSlot> slot;          // its live smart factor
    std::uint64_t last_keyframe = 0;
    bool rejected = false;
    // L(id) is a variable of the smoother (landmark_continuity); it is kept, with the track,
    // until the smoother marginalizes it.
    bool landmark = false;
    std::vector<Key> landmark_poses;  // the poses in the window that observed L, oldest first
    // Its landmark left the window while the track went on: it continues on smart factors
    // (a key is not brought back once marginalized).
    bool landmark_gone = false;

    // As Track(), keeping the vectors' storage (a reused map node: NodePool).
    static void reset(Track* t) {
      std::vector<StereoObservation> pending = std::move(t->pending);
      std::vector<Key> poses = std::move(t->landmark_poses);
      *t = Track();
      pending.clear();
      poses.clear();
      t->pending = std::move(pending);
      t->landmark_poses = std::move(poses);
    }
  };
  using TrackMap = std::unordered_map<std::int64_t, Track>;
  using SlotTrackMap = std::unordered_map<FactorSlot, std::int64_t>;
  // Map nodes kept for reuse (NodePool): about as many tracks (factors, timestamps) start as
  // end per keyframe, so a few hundred cover any steady state.
  static constexpr std::size_t kSpareNodes = 256;
  // Prior standard deviations on the first state of a window.
  struct StartSigmas {
    double rotation = 0.0, position = 0.0, velocity = 0.0, accel_bias = 0.0, gyro_bias = 0.0;
  };
  struct HistoryStart {
    NavState state;
    ImuBias bias;
    StartSigmas sigmas;
  };
  struct HistoryKeyframe {
    std::int64_t t_ns = 0;
    std::optional<HistoryStart> start;    // the first keyframe of a window: its priors
    std::optional<ImuPreintegrator> pim;  // from the previous keyframe (no gap)
    double gap_s = 0.0;                   // > 0: an IMU gap of this interval instead
    bool zero_motion = false;
    NavState state;
    ImuBias bias;
  };
  // A range [begin, end) of Plan::observations or Plan::poses.
  struct Range {
    std::size_t begin = 0, end = 0;
  };
  // A smart factor created by this keyframe's update: track, index in Plan::graph, and its
  // observations.
  struct Added {
    std::int64_t track = 0;
    FactorSlot index = 0;
    Range observations;
  };
  // A live smart factor this keyframe's update extends in place by one observation.
  struct Extended {
    std::int64_t track = 0;
    FactorSlot slot = 0;
    StereoObservation observation;
  };
  // Everything one keyframe changes, built without touching the state (committed only when
  // the smoother accepted the update). The extensions alone are applied to their factors
  // just before the update (applyExtensions) and taken back when it fails. One Plan serves
  // every keyframe (Backend::plan_): clear() empties it and keeps its storage, so that a
  // steady-state keyframe allocates nothing here; the variable-length parts of its entries
  // (observations, poses) are ranges of two flat arrays for the same reason.
  struct Plan {
    FactorGraph graph;  // drained by the smoother's update (clear() keeps its slot storage)
    Values values;
    KeyTimestamps timestamps;
    std::vector<Added> added;
    std::vector<Extended> extended;
    std::vector<std::pair<FactorSlot, Key>> extended_keys;  // of the applied extensions
    // Tracks with observations not in a factor yet after this update: id and observations.
    std::vector<std::pair<std::int64_t, Range>> pending;
    std::vector<std::int64_t> frozen;    // observed tracks whose factor leaves with the window
    // Tracks whose smart factor becomes L(track) in this update: its slot (removed) and poses.
    struct Converted {
      std::int64_t track = 0;
      FactorSlot slot = 0;
      Range poses;
    };
    std::vector<Converted> converted;
    std::vector<FactorSlot> remove;
    // New projection factors on landmarks (converted or live): track and observation.
    std::vector<std::pair<std::int64_t, StereoObservation>> landmark_observations;
    std::vector<std::int64_t> rejected;  // tracks rejected in this update
    int gated = 0;
    bool zero_motion = false;
    // The storage of Added::observations and pending (observations), Converted::poses (poses).
    std::vector<StereoObservation> observations;
    std::vector<Key> poses;

    // Scratch of plan(), kept across keyframes for its storage (no meaning between uses):
    // the observations of one track that may become a factor, and the poses its
    // triangulation reads (pruned of the keys that leave the window; every pose it reads is
    // assigned before).
    std::vector<StereoObservation> candidate;
    Values triangulation_poses;
    std::vector<Key> leaving;  // FixedLagSmoother::keysLeaving for this keyframe
    // Nodes of `timestamps` from earlier keyframes, reused by stamp().
    NodePool<KeyTimestamps> timestamp_nodes = NodePool<KeyTimestamps>(kSpareNodes);

    // Empties the plan for the next keyframe (or attempt) and keeps its storage.
    void clear();
    // timestamps[key] = t, in a spare node when there is one.
    void stamp(Key key, std::int64_t t);
  };
  // The motion model of the interval to the keyframe being processed.
  struct Interval {
    double dt_s = 0.0;
    bool imu_gap = false;
    std::string gap_reason;
  };

  Backend(const BackendParams& params, const ImuParams& imu, const StereoCamera& camera);

  Status validateFrame(const StereoFrame& frame);
  // Makes the observations of zero or negative disparity and with a right pixel outside the
  // image monocular and removes those with a left pixel outside the image; the counts go into
  // *stats.
  void screenObservations(StereoFrame* frame, BackendStats* stats) const;
  // Processes the queued frames the IMU covers (and, beyond max_pending_frames, the oldest
  // ones without waiting); `force` more frames are processed in any case (finish()).
  void processReadyFrames(std::size_t force = 0);
  StartSigmas recoverySigmas() const {
    return {params_.recovery_rotation_sigma, params_.recovery_position_sigma,
            params_.recovery_velocity_sigma, params_.recovery_bias_sigma,
            params_.recovery_bias_sigma};
  }
  // The steps of one keyframe (see the comment at the top), in order. Until the smoother
  // accepts the update nothing but the prediction scratch (pim_, current_*) changes.
  KeyframeOutput processKeyframe(const StereoFrame& frame);
  // 1. Preintegrates from the previous keyframe (or the initialization) to t_ns into pim_
  // and predicts current_prediction_ / current_bias_; across an IMU gap, predicts at
  // constant velocity instead (interval_).
  Status predictKeyframe(std::int64_t t_ns);
  // The reason when the IMU does not cover [t_begin, t_end] without gaps; empty when it does.
  std::string imuGap(std::int64_t t_begin, std::int64_t t_end) const;
  // The first keyframe of a window: its priors.
  bool startsWindow() const { return next_index_ == window_start_; }
  // A new smoother (empty window) whose first keyframe is the next one.
  void restartWindow(const StartSigmas& sigmas);
  // smoother_ anew from smoother_options_; the smart factors it deletes go back to their
  // pool for the next tracks (SmartStereoFactor::recycle).
  void newSmoother();
  void pushOutput(KeyframeOutput out);
  // 2. IMU still and tracks not moving since the previous keyframe.
  bool isZeroMotion(const StereoFrame& frame);
  // 3.-4. The factors, values and smart-factor extensions of the keyframe (recovery: with
  // the weak priors).
  Status plan(const StereoFrame& frame, bool recovery, Plan* p) const;
  // Whether observation `z` passes the prediction gate of a landmark at `p_w`, projected at
  // the predicted pose of the keyframe (no gate across an IMU gap: no good prediction).
  bool passesGate(const Eigen::Vector3d& p_w, const StereoMeasurement& z) const;
  // plan() for a track with a landmark (live, or made at the window edge): the projection
  // factor of `obs` on L(id), after the gate; false when gated (nothing added).
  bool planLandmarkObservation(std::int64_t id, const StereoObservation& obs,
                               const Eigen::Vector3d& p_w, Plan* p) const;
  // The landmarks' timestamps after p's observations (new landmarks, and re-stamps): the time
  // of the oldest observing pose that stays in the window (`leaves` tells the leaving keys;
  // `stamp` is the new keyframe's). A landmark whose observations all leave keeps its stamp,
  // which is then that of a leaving pose: it leaves with its newest observation. Eliminated
  // with its oldest pose's group, a landmark adds fill only among the poses that saw it; with
  // its newest observation's time it would sit in the top of the tree, on every separator.
  template <class Leaves>
  void stampLandmarks(const Leaves& leaves, std::int64_t stamp, Plan* p) const;
  // Adds the observations of p->extended to their factors (those that refuse one are left
  // out) and lists them in p->extended_keys; undoExtensions takes them back.
  void applyExtensions(Plan* p);
  void undoExtensions(const Plan& p);
  // 5. plan + FixedLagSmoother::update, once more with the recovery priors on failure.
  Status planAndUpdate(const StereoFrame& frame, Plan* p, FixedLagResult* result,
                       bool* recovered, BackendStats* stats);
  // After a successful update: the tracks' slots, pending observations, ended tracks.
  void commitTracks(const StereoFrame& frame, const Plan& p, const FixedLagResult& result,
                    BackendStats* stats);
  // The new state's estimate, statistics and (when due) covariance.
  void writeOutput(const FixedLagResult& result, KeyframeOutput* out);
  void recordHistory(const StereoFrame& frame, const Plan& p, const KeyframeOutput& out);
  // The factors standing in for the IMU across a gap of `dt_s` from keyframe k-1 to k.
  Status addGapFactors(std::uint64_t k, double dt_s, FactorGraph* graph) const;
  // The keyframe becomes the newest: index, time, state, pixels, IMU buffer, and the
  // IMU-rate state's anchor (with the samples after it).
  void advance(const StereoFrame& frame, const KeyframeOutput& out);
  bool tryStaticInit(std::int64_t t_ns);
  // Means of the IMU samples in [t_begin, t_end); false when fewer than two samples or when
  // the mean over a block of block_ns deviates from them by more than the static_* spreads
  // (block_ns 1: each sample).
  bool imuMeans(std::int64_t t_begin, std::int64_t t_end, std::int64_t block_ns,
                Eigen::Vector3d* mean_acc, Eigen::Vector3d* mean_gyro) const;
  std::int64_t keyStamp(std::uint64_t k, std::int64_t t_ns) const;
  void trimImu(std::int64_t keep_from_ns);
  void addPriors(std::uint64_t k, const NavState& state, const ImuBias& bias,
                 const StartSigmas& sigmas, FactorGraph* graph) const;
  void addZeroMotion(std::uint64_t k, FactorGraph* graph) const;

  BackendParams params_;
  ImuParams imu_;  // inflated
  StereoCamera camera_;
  SmartStereoParams smart_params_;
  NoiseModel landmark_noise_;  // of a projection factor on L(track): the smart factors' own
  FixedLagSmootherOptions smoother_options_;
  std::unique_ptr<FixedLagSmoother> smoother_;

  bool initialized_ = false;
  bool static_init_ = false;
  std::int64_t init_t_ns_ = 0;
  NavState init_state_;
  ImuBias init_bias_;
  StartSigmas start_sigmas_;  // of the window's first keyframe
  std::uint64_t window_start_ = 0;
  int consecutive_failures_ = 0;
  int injected_failures_ = 0;
  std::string restart_reason_;  // why the window restarts at the next keyframe
  BackendFaults faults_;

  std::vector<ImuSample> imu_buffer_;
  RingQueue<StereoFrame> frames_;
  StereoFrame ready_frame_;  // the frame processReadyFrames() took from frames_
  int frames_before_init_ = 0;
  std::int64_t last_frame_t_ = 0;
  bool has_frame_ = false;
  RingQueue<KeyframeOutput> outputs_;
  bool covariance_requested_ = false;

  // The newest keyframe.
  std::uint64_t next_index_ = 0;
  std::int64_t last_kf_t_ = 0;
  NavState last_state_;
  // The attitude of the keyframe before the newest and the time between the two (0: none),
  // for the attitude rate across an IMU gap.
  Rot3 previous_kf_R_;
  double previous_kf_dt_s_ = 0.0;
  ImuBias last_bias_;
  // The previous keyframe's left pixel (u, v) of each track, sorted by track id (a vector
  // refilled in place: no allocation per keyframe); lastKeyframePixel finds one.
  KeyframePixels last_kf_pixels_;
  const Eigen::Vector2d* lastKeyframePixel(std::int64_t track) const {
    return findKeyframePixel(last_kf_pixels_, track);
  }
  // Whether `frame` is a keyframe, and why (startsWindow, else KeyframePolicy with the gyro's
  // rotation since the newest keyframe).
  KeyframeDecision decideKeyframe(const StereoFrame& frame);
  KeyframePolicy keyframe_policy_;
  ImuPreintegrator kf_rotation_pim_;  // scratch of decideKeyframe: the gyro since the keyframe
  TrackMap tracks_;
  SlotTrackMap slot_track_;
  NodePool<TrackMap> track_nodes_ = NodePool<TrackMap>(kSpareNodes);
  NodePool<SlotTrackMap> slot_nodes_ = NodePool<SlotTrackMap>(kSpareNodes);
  // The track of `id`, a new one (in a reused node, with storage reserved for its pending
  // observations) when there is none.
  Track& findOrAddTrack(std::int64_t id);
  int live_landmarks_ = 0;  // tracks with landmark set
  ImuPreintegrator pim_;
  ImuRatePropagator rate_;  // the IMU-rate state from the newest keyframe
  NavState current_prediction_;  // of the keyframe being processed
  ImuBias current_bias_;
  Interval interval_;
  Plan plan_;  // the keyframe's (see Plan)
  // The keyframe's smoother result, kept for its vectors' storage.
  FixedLagResult update_result_;

  // keep_history
  std::vector<HistoryKeyframe> history_;
  std::unordered_map<std::int64_t, std::vector<StereoObservation>> history_tracks_;
  // Scratch of validateFrame (the track ids of a frame), kept to avoid an allocation per frame.
  std::vector<std::int64_t> id_scratch_;
};

}  // namespace canopy::vio
