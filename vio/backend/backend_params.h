// BackendParams: everything the VIO back end (backend.h) can be told, with defaults that work
// on EuRoC-like stereo-inertial data (config/backend/euroc.yaml holds the same values, each
// documented). The IMU's own noise model comes from the dataset (ImuParams); the inflation
// factors here say how much the back end distrusts it.
#pragma once

#include <cstdint>
#include <string>

#include "core/common/expected.h"
#include "core/common/status.h"
#include "core/smoother/fixed_lag_smoother.h"
#include "smart_factors/smart_stereo_factor.h"
#include "vio/backend/keyframe_policy.h"
#include "vio/imu/imu_params.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {

struct BackendParams {
  // --- imu: multiplies the dataset's densities (ImuParams). 1 is right for simulated data
  // (the simulators draw their noise from the datasheet values). On real EuRoC the ADIS16448
  // datasheet densities are too optimistic: use config/backend/euroc_real.yaml (accel 8.98,
  // gyro 3.36, random walks 13.6, measured by canopy_imu_noise).
  double accel_noise_inflation = 1.0;
  double gyro_noise_inflation = 1.0;
  double accel_random_walk_inflation = 1.0;
  double gyro_random_walk_inflation = 1.0;
  // kZeroOrderHold for the simulators (a sample holds over [t, t + dt)); kLinear for real IMUs.
  ImuInterpolation imu_interpolation = ImuInterpolation::kZeroOrderHold;
  // An interval between keyframes in which two consecutive IMU samples (or the keyframe
  // times and their nearest samples) are more than imu_max_gap_s apart is never
  // preintegrated: the keyframe continues on vision, with a weak constant-velocity prior
  // (velocity random walk imu_gap_velocity_sigma [m/s/√s], rotation random walk
  // imu_gap_rotation_sigma [rad/√s]) and the bias random walk over the gap's duration.
  double imu_max_gap_s = 0.05;
  double imu_gap_velocity_sigma = 1.0;
  double imu_gap_rotation_sigma = 0.5;

  // --- keyframes (vio/backend/keyframe_policy.h): a frame becomes a keyframe when at least
  // keyframe_interval_s passed since the previous one (the time rule, and the maximum
  // interval; 1 ms tolerance for camera jitter), or earlier, but not before
  // keyframe_min_interval_s, when one of these holds (0 turns a rule off):
  //   fewer than min_tracked_features of the previous keyframe's tracks are still seen;
  //   the fraction of them still seen is below min_track_fraction;
  //   their median parallax (rotation-compensated with the gyro) exceeds max_parallax_px;
  //   the body turned by more than max_rotation_rad (gyro) since the previous keyframe.
  // The defaults are today's fixed interval (the rules off); config/backend/euroc_adaptive.yaml
  // is the adaptive policy measured against it (README, "Keyframe selection").
  double keyframe_interval_s = 0.2;
  double keyframe_min_interval_s = 0.0;
  int min_tracked_features = 0;
  double min_track_fraction = 0.0;
  double max_parallax_px = 0.0;
  double max_rotation_rad = 0.0;

  // --- window: keys older than newest - lag_s are marginalized. lag_keyframes > 0 replaces
  // it by a window of that many keyframes.
  double lag_s = 5.0;
  int lag_keyframes = 0;

  // --- smart factors
  SmartStereoParams::Linearization smart_linearization = SmartStereoParams::Linearization::kHessian;
  double pixel_sigma = 1.0;                 // px, on u_left, u_right and v
  double huber_k = 2.0;                     // whitened Huber threshold; 0: no robust loss
  int min_track_observations = 2;           // keyframes a track needs to become a factor
  double outlier_threshold_px = 8.0;        // triangulation: max reprojection error
  double max_landmark_distance_m = 40.0;    // triangulation: kFarPoint beyond
  double min_disparity_px = 0.5;            // right pixels below this disparity are unused
  double retriangulation_threshold = 1e-5;  // see TriangulationParams
  double prediction_gate_px = 6.0;          // a new observation this far from the
                                            // landmark projected at the predicted pose is
                                            // not added (the track goes on)
  // Landmark continuity (issue 16, section 1): a track whose smart factor reaches the window
  // edge (a pose of it is about to leave) while it is still observed becomes an explicit
  // landmark variable L(track) with a StereoProjectionFactor per observation, so one track is
  // one landmark for as long as it lives. false: the factor leaves whole with its pose and
  // the track restarts as a new, independent smart factor. Off by default, by measurement:
  // exact marginalization leaves a prior that is dense over every live landmark, so the cost
  // grows with their number. On simulated tracks without a length limit (60 s lissajous) the
  // fixed-lag ATE falls from 1.52x / 3.5x the batch optimum to 1.19x / 1.93x (seeds 7 / 8),
  // but not everywhere (along EuRoC V1_02's ground truth 12.5 -> 13.2 mm, V2_01 6.2 -> 6.0),
  // at +31 % instructions per keyframe (callgrind, 20 s); on the real clip with a 1 s window
  // (standing MAV: every track outlives it) the median keyframe takes 13x as long. With the
  // simulator's default 40-frame tracks nothing reaches the edge (+0.003 %).
  bool landmark_continuity = false;

  // --- smoother (Isam2 inside the FixedLagSmoother)
  double relin_rotation = 0.01;     // rad, X rotation
  double relin_translation = 0.01;  // m, X translation
  double relin_velocity = 0.01;     // m/s
  double relin_bias = 0.001;        // bias (acc m/s², gyro rad/s)
  int relinearize_skip = 1;
  double wildfire_threshold = 0.001;
  // How the keys a marginal touches are linearized afterwards (FixedLagSmootherOptions;
  // yaml smoother.marginal_linearization: free | frozen | fej). fej by measurement (issue 16
  // §2; canopy_bench_vio, 30 s of the eight EuRoC trajectories with simulated IMU, six with
  // the recorded IMU, and the demo): mean fixed-lag/batch ATE ratio 1.278 against 1.293
  // (frozen) and 1.294 (free), the same pose NEES (1.16 / 1.17 / 1.16 per dof), on the
  // demo's sequence ATE 0.0177 m against 0.0179 (frozen) and 0.0196 (free); recovery after 3 s
  // on the IMU alone 1.47x the clean run (frozen 1.49x); 4.9 % more instructions per keyframe
  // than frozen (one seed per sequence: the margin over frozen is small; on the demo's
  // trajectory over seeds 1-5, mean ATE 0.0210 m fej, 0.0213 free, 0.0219 frozen, fej ahead
  // of frozen on every seed).
  MarginalLinearization marginal_linearization = MarginalLinearization::kFej;
  // Threads for the smoother's linearization and elimination (Isam2Options::threads;
  // results are identical for any count).
  int threads = 1;

  // --- initialization: prior standard deviations on X(0), V(0), B(0). A static start uses
  // zero_velocity_sigma for V(0) and at least init_accel_bias_sigma / g for the rotation (the
  // tilt from the accelerometer is off by the unknown accelerometer bias).
  double init_rotation_sigma = 1e-3;   // rad (roll, pitch, yaw: yaw is unobservable)
  double init_position_sigma = 1e-3;   // m
  double init_velocity_sigma = 1e-2;   // m/s (given state); static start uses zero_velocity_sigma
  double init_accel_bias_sigma = 0.1;  // m/s²
  double init_gyro_bias_sigma = 0.01;  // rad/s
  // Static start (Backend::initializeStatic): the last static_duration_s of IMU before the
  // first frame must be still: the spread (max deviation from the mean) of the gyro's and of
  // the accelerometer's static_block_s means below these. The means, not the samples: a
  // platform standing with its rotors or engine running vibrates by far more than any motion
  // these limits are for (EuRoC V1_01's first second: 0.58 rad/s and 7.7 m/s² peak to peak
  // sample to sample, 0.02 rad/s and 0.3 m/s² between 0.1 s means), and the vibration
  // averages out over a block where a motion does not.
  double static_duration_s = 1.0;
  double static_block_s = 0.1;
  double static_max_gyro_spread = 0.05;  // rad/s
  double static_max_acc_spread = 0.5;    // m/s²

  // --- zero-motion (no-motion) detection between consecutive keyframes: the IMU is still
  // (the static start's spreads, of each sample: a hover's means are as still as a stand's)
  // and the median pixel motion of the tracks seen in both keyframes is below
  // zero_motion_max_pixel_motion (when there are such tracks). Then V(k) gets a
  // zero-velocity prior and X(k-1), X(k) an identity between factor.
  // The IMU is still when, over the interval, the bias-corrected mean angular rate is below
  // zero_motion_max_gyro, the bias-corrected mean specific force is within zero_motion_max_acc
  // of gravity, and no sample deviates from the means by more than the static_* spreads.
  bool zero_motion_enabled = true;
  double zero_motion_max_gyro = 0.02;           // rad/s
  double zero_motion_max_acc = 0.2;             // m/s²
  double zero_motion_max_pixel_motion = 2.5;    // px (a still point moves by a median
                                                // 1.67 σ_px between two noisy frames)
  double zero_velocity_sigma = 1e-3;            // m/s
  double zero_motion_rotation_sigma = 1e-3;     // rad
  double zero_motion_translation_sigma = 1e-3;  // m

  // --- output: the marginal covariance of the newest state every n keyframes (0: only on
  // request, Backend::requestCovariance()).
  int covariance_every_n_keyframes = 0;

  // --- recovery: when the smoother rejects an update (e.g. a singular system), the update is
  // retried once with priors of these sigmas on the new X, V, B at their predicted values.
  double recovery_rotation_sigma = 0.1;  // rad
  double recovery_position_sigma = 0.5;  // m
  double recovery_velocity_sigma = 0.5;  // m/s
  double recovery_bias_sigma = 0.1;
  // After this many consecutive failed keyframes the back end re-initializes: a new window
  // starting at the next keyframe, from the last good state propagated to it (on the IMU
  // when it covers the interval, else at constant velocity), with priors of the recovery
  // sigmas above (KeyframeStatus::kReinitialized, with the reason).
  int max_consecutive_failures = 3;

  // --- queues: frames waiting for the IMU to cover them; when more are pending, the oldest
  // is processed without waiting (as an IMU gap). Outputs not popped: beyond max_outputs the
  // oldest is dropped. Both are counted (Backend::faults()).
  int max_pending_frames = 20;
  int max_outputs = 1000;

  // Keep what a batch solution over all keyframes needs (Backend::buildBatchProblem).
  bool keep_history = false;

  // kInvalidArgument naming the parameter when a value is out of range.
  Status validate() const;
  // The IMU noise the back end uses: `imu` with the inflation factors applied.
  ImuParams inflate(const ImuParams& imu) const;
  SmartStereoParams smartParams() const;
  // The window length in smoother time units (ns, or keyframe indices with lag_keyframes).
  std::int64_t smootherLag() const;
  // The thresholds of the keyframe rules (KeyframePolicy).
  KeyframeCriteria keyframeCriteria() const {
    return {keyframe_interval_s, keyframe_min_interval_s, min_tracked_features,
            min_track_fraction,  max_parallax_px,         max_rotation_rad};
  }
};

// Reads config/backend/*.yaml: sections imu, keyframes, window, smart_factors, smoother,
// initialization, zero_motion, output, recovery; every key optional (the default stays), an
// unknown section or key is an error naming the file and line.
Expected<BackendParams> loadBackendParams(const std::string& path);

}  // namespace canopy::vio
