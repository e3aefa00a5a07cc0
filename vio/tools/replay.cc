#include "vio/tools/replay.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>  // defines __GLIBC__ on glibc
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
#define CANOPY_GLIBC_MALLOC 1
#include <malloc.h>
#endif

#include "core/batch/batch_solver.h"
#include "datasets/euroc/csv.h"
#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/sensor_yaml.h"
#include "datasets/evaluation/evaluation_report.h"
#include "datasets/evaluation/trajectory_io.h"
#include "datasets/evaluation/trajectory_metrics.h"
#include "vio/backend/backend.h"
#include "vio/backend/pipeline.h"
#include "vio/tools/replay_input.h"

namespace canopy::vio {
namespace {

using Clock = std::chrono::steady_clock;

// The phases of BackendStats, as reported in summary.json and by canopy_bench_vio.
struct Phase {
  const char* name;
  double BackendStats::*seconds;
  double PhaseMs::*ms;
};
constexpr Phase kPhases[] = {
    {"preintegrate", &BackendStats::seconds_preintegrate, &PhaseMs::preintegrate},
    {"tracks", &BackendStats::seconds_tracks, &PhaseMs::tracks},
    {"update", &BackendStats::seconds_update, &PhaseMs::update},
    {"isam2_relinearize", &BackendStats::seconds_isam2_relinearize, &PhaseMs::isam2_relinearize},
    {"isam2_ordering", &BackendStats::seconds_isam2_ordering, &PhaseMs::isam2_ordering},
    {"isam2_eliminate", &BackendStats::seconds_isam2_eliminate, &PhaseMs::isam2_eliminate},
    {"isam2_backsubstitute", &BackendStats::seconds_isam2_backsubstitute,
     &PhaseMs::isam2_backsubstitute},
    {"marginalize", &BackendStats::seconds_marginalize, &PhaseMs::marginalize},
    {"output", &BackendStats::seconds_output, &PhaseMs::output},
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

Status wrap(const Status& st, const std::string& what) {
  return Status(st.code(), what + ": " + st.message());
}

// The index of the pose of `traj` nearest in time to t (binary search); traj not empty.
std::size_t nearestIndex(const eval::Trajectory& traj, std::int64_t t) {
  auto it = std::lower_bound(traj.t_ns.begin(), traj.t_ns.end(), t);
  if (it == traj.t_ns.end()) return traj.size() - 1;
  if (it != traj.t_ns.begin() && t - *(it - 1) < *it - t) --it;
  return static_cast<std::size_t>(it - traj.t_ns.begin());
}

// What the replay keeps of each keyframe output: all but the covariance (1.8 KB, which would
// make the rows the largest part of the replay's own memory on a long sequence).
struct Row {
  std::int64_t t_ns = 0;
  std::uint64_t index = 0;
  KeyframeStatus keyframe_status = KeyframeStatus::kTracking;
  KeyframeReason keyframe_reason = KeyframeReason::kNone;
  Pose3 T_w_b;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  ImuBias bias;
  BackendStats stats;
  double latency_s = 0.0;
  double nees = -1.0;  // pose NEES where a covariance came out, else negative
  // (b_est - b_true) / σ per component (acc xyz, gyro xyz), where a covariance came out and the
  // ground truth has biases.
  std::optional<Eigen::Matrix<double, 6, 1>> bias_z;
};

// What the keyframe loop records.
struct RunRecord {
  std::vector<Row> rows;
  std::unordered_map<std::uint64_t, Pose3> smoothed;  // keyframe -> last estimate in the window
  int refused_imu = 0;
  int frames_before_init = 0;  // frames dropped waiting for the initialization
  BackendFaults faults;
  // The IMU-rate state (Backend::predict) at every IMU sample after the first keyframe.
  eval::Trajectory imu_rate;
  // realtime_speed > 0: frame arrival (addFrame) to its keyframe output [s], per keyframe,
  // and the frames the pipeline dropped.
  std::vector<double> end_to_end_s;
  std::uint64_t dropped_frames = 0;
  double heap_mb_after_warmup = -1.0;
  double heap_mb_end = 0.0;
};

// The ground truth of the sequence: the full state nearest to the first frame
// (initialization) and, when asked for, its poses (NEES, evaluation).
struct GroundTruth {
  std::optional<datasets::GroundTruthState> init;
  eval::Trajectory poses;
  // With the poses of a state csv: its biases at the same times (poses.t_ns).
  std::vector<ImuBias> biases;
};

void writeKeyframesCsv(const std::vector<Row>& rows, std::ostream& os) {
  os << "# t_ns,index,status,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bax,bay,baz,bgx,bgy,bgz,"
        "latency_ms,preintegrate_ms,tracks_ms,update_ms,relinearize_ms,ordering_ms,"
        "eliminate_ms,backsubstitute_ms,marginalize_ms,output_ms,backend_ms,factors,"
        "smart_factors,landmarks,explicit_landmarks,new_landmarks,marginalized_landmarks,"
        "new_tracks,extended_tracks,frozen_tracks,restarted_tracks,rejected_tracks,gated,"
        "mono_disparity,outside_image,cliques,relinearized,reeliminated,marginalized,nees,reason\n";
  char buf[1024];
  for (const Row& o : rows) {
    const Eigen::Quaterniond q = o.T_w_b.rotation().quaternion();
    const Eigen::Vector3d& p = o.T_w_b.translation();
    const BackendStats& s = o.stats;
    std::snprintf(
        buf, sizeof(buf),
        "%lld,%llu,%s,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.6f,%.6f,%.6f,%.6g,%.6g,%.6g,%.6g,"
        "%.6g,%.6g,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d,%d,%d,%d,%d,%d,"
        "%d,%d,%d,%d,%d,%d,%d,%d,%d,%d,%d,%.4g,%s\n",
        static_cast<long long>(o.t_ns), static_cast<unsigned long long>(o.index),
        toString(o.keyframe_status), p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z(), o.v_w.x(),
        o.v_w.y(), o.v_w.z(), o.bias.acc.x(), o.bias.acc.y(), o.bias.acc.z(), o.bias.gyro.x(),
        o.bias.gyro.y(), o.bias.gyro.z(), o.latency_s * 1e3, s.seconds_preintegrate * 1e3,
        s.seconds_tracks * 1e3, s.seconds_update * 1e3, s.seconds_isam2_relinearize * 1e3,
        s.seconds_isam2_ordering * 1e3, s.seconds_isam2_eliminate * 1e3,
        s.seconds_isam2_backsubstitute * 1e3, s.seconds_marginalize * 1e3, s.seconds_output * 1e3,
        s.seconds_total * 1e3, s.factors, s.smart_factors, s.landmarks, s.explicit_landmarks,
        s.new_landmarks, s.marginalized_landmarks, s.new_tracks, s.extended_tracks,
        s.frozen_tracks, s.restarted_tracks, s.rejected_tracks, s.gated_observations,
        s.mono_disparity_observations, s.outside_image_observations, s.cliques, s.relinearized,
        s.reeliminated, s.marginalized, o.nees, toString(o.keyframe_reason));
    os << buf;
  }
}

// The estimate of the oldest pose in the window: recorded after every keyframe, the last
// record of a keyframe is its estimate just before it is marginalized (the smoothed value).
void recordOldest(const Backend& backend, std::unordered_map<std::uint64_t, Pose3>* smoothed) {
  bool found = false;
  std::uint64_t oldest = 0;
  for (const auto& [key, t] : backend.smoother().timestamps()) {
    if (key.chr() != 'x') continue;
    if (!found || key.index() < oldest) oldest = key.index();
    found = true;
  }
  Pose3 T;
  if (found && backend.smoother().calculateEstimate(X(oldest), &T).isOk()) (*smoothed)[oldest] = T;
}

// Keyframes still in the window at the end: their final estimate is their smoothed one.
void recordWindow(const Backend& backend, std::unordered_map<std::uint64_t, Pose3>* smoothed) {
  for (const auto& [key, t] : backend.smoother().timestamps()) {
    Pose3 T;
    if (key.chr() == 'x' && backend.smoother().calculateEstimate(key, &T).isOk()) {
      (*smoothed)[key.index()] = T;
    }
  }
}

// Hands the heap's free pages back to the system: glibc keeps them resident otherwise, and what
// is allocated next (e.g. the ground truth for the evaluation) would come on top of them.
void releaseFreeHeap() {
#ifdef CANOPY_GLIBC_MALLOC
  malloc_trim(0);
#endif
}

Status writeText(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) return Status(StatusCode::kIoError, "cannot write " + path);
  return Status::ok();
}

Expected<BackendParams> loadParams(const ReplayOptions& options) {
  BackendParams params;
  if (options.params != nullptr) {
    params = *options.params;
  } else if (!options.config.empty()) {
    Expected<BackendParams> loaded = loadBackendParams(options.config);
    if (!loaded.isOk()) return loaded.status();
    params = *loaded;
  }
  params.keep_history = params.keep_history || options.batch;
  return params;
}

ImuParams imuParams(const datasets::ImuSensorInfo& info) {
  ImuParams imu;
  imu.gyro_noise_density = info.gyro_noise_density;
  imu.accel_noise_density = info.acc_noise_density;
  imu.gyro_random_walk = info.gyro_random_walk;
  imu.accel_random_walk = info.acc_random_walk;
  imu.T_b_s = info.T_b_s;
  imu.rate_hz = info.rate_hz;
  return imu;
}

// The back end for the sequence's IMU (imu0/sensor.yaml) and tracks (<tracks_dir>/sensor.yaml).
Expected<std::unique_ptr<Backend>> createBackend(const ReplayOptions& options,
                                                 const datasets::EurocSequence& seq,
                                                 const std::string& tracks_dir) {
  Expected<datasets::ImuSensorInfo> imu_info = seq.imuInfo();
  if (!imu_info.isOk()) return imu_info.status();
  const std::string tracks_yaml = tracks_dir + "/sensor.yaml";
  Expected<datasets::StereoTracksCalibration> tracks_calib =
      datasets::readStereoTracksYaml(tracks_yaml);
  if (!tracks_calib.isOk()) return tracks_calib.status();
  Expected<BackendParams> params = loadParams(options);
  if (!params.isOk()) return params.status();
  const datasets::StereoTracksCalibration& tc = *tracks_calib;
  Expected<StereoCalibration> made =
      StereoCalibration::create(tc.fx, tc.fy, 0.0, tc.cx, tc.cy, tc.baseline);
  if (!made.isOk()) return wrap(made.status(), tracks_yaml);
  StereoCalibration K = *made;
  K.width = tc.width;  // the resolution of tracks0/sensor.yaml: pixels outside are refused
  K.height = tc.height;
  return Backend::create(*params, imuParams(*imu_info), StereoCamera(K, tc.T_b_c));
}

// A trajectory file to evaluate against; a repeated timestamp is dropped with a warning (as
// evo does: the TUM RGB-D ground truth has them).
Expected<eval::Trajectory> readTruthFile(const std::string& path) {
  eval::ReadInfo info;
  Expected<eval::Trajectory> read = eval::readTrajectory(path, eval::ReadOptions(), &info);
  if (read.isOk() && info.dropped_duplicates > 0) {
    std::fprintf(stderr,
                 "canopy replay: warning: %s: %zu repeated timestamps dropped (first at line %d)\n",
                 path.c_str(), info.dropped_duplicates, info.first_duplicate_line);
  }
  return read;
}

// Keeps in `gt` the state nearest in time to the first frame (and all poses with keep_poses).
void addTruth(const datasets::GroundTruthState& s, std::int64_t t_first_frame, bool keep_poses,
              GroundTruth* gt) {
  if (keep_poses) {
    gt->poses.add(s.t_ns, s.T_w_b);
    gt->biases.emplace_back(s.bias_acc, s.bias_gyro);
  }
  if (!gt->init ||
      std::llabs(s.t_ns - t_first_frame) < std::llabs(gt->init->t_ns - t_first_frame)) {
    gt->init = s;
  }
}

// An EuRoC state csv (17 columns: pose, velocity, biases).
Expected<GroundTruth> readStateFile(const std::string& path, std::int64_t t_first_frame,
                                    bool keep_poses) {
  GroundTruth gt;
  Expected<datasets::GroundTruthCsvReader> reader = datasets::GroundTruthCsvReader::open(path);
  if (!reader.isOk()) return reader.status();
  datasets::GroundTruthState s;
  for (;;) {
    Expected<bool> got = reader.value().next(&s);
    if (!got.isOk()) return got.status();
    if (!*got) break;
    addTruth(s, t_first_frame, keep_poses, &gt);
  }
  return gt;
}

// A trajectory of poses only (TUM, or EuRoC pose csv): the initial state is at the first
// frame's time (a TUM file's stamps are rounded, and a state before the first IMU sample could
// not be propagated), its pose interpolated between the poses around it, its velocity their
// difference quotient, the biases zero.
Expected<GroundTruth> readPoseFile(const std::string& path, std::int64_t t_first_frame,
                                   bool keep_poses) {
  Expected<eval::Trajectory> poses = readTruthFile(path);
  if (!poses.isOk()) return poses.status();
  const eval::Trajectory& traj = *poses;
  // The poses around t_first_frame: [lo, hi] with t[lo] <= t <= t[hi] where the trajectory
  // covers it, else its nearest end.
  const auto it = std::lower_bound(traj.t_ns.begin(), traj.t_ns.end(), t_first_frame);
  std::size_t hi = std::min(static_cast<std::size_t>(it - traj.t_ns.begin()), traj.size() - 1);
  std::size_t lo = hi > 0 ? hi - 1 : 0;
  if (hi == lo && traj.size() > 1) hi = lo + 1;
  const std::size_t nearest = t_first_frame > traj.t_ns[hi] ? hi : lo;
  datasets::GroundTruthState s;
  s.t_ns = traj.t_ns[nearest];
  s.T_w_b = traj.T_w_b[nearest];
  if (hi > lo) {
    const double dt = static_cast<double>(traj.t_ns[hi] - traj.t_ns[lo]) * 1e-9;
    const Pose3& A = traj.T_w_b[lo];
    const Pose3& B = traj.T_w_b[hi];
    s.v_w = (B.translation() - A.translation()) / dt;
    if (t_first_frame >= traj.t_ns[lo] && t_first_frame <= traj.t_ns[hi]) {
      const double f = static_cast<double>(t_first_frame - traj.t_ns[lo]) * 1e-9 / dt;
      s.t_ns = t_first_frame;
      s.T_w_b = Pose3(A.rotation() * Rot3::exp(f * (A.rotation().inverse() * B.rotation()).log()),
                      A.translation() + f * (B.translation() - A.translation()));
    }
  }
  GroundTruth gt;
  gt.init = s;
  if (keep_poses) gt.poses = std::move(poses).value();
  return gt;
}

std::string sequenceTruthPath(const datasets::EurocSequence& seq) {
  return seq.sensorDir("state_groundtruth_estimate0") + "/data.csv";
}

// The ground truth of the replay: the --groundtruth file when given (a full EuRoC state csv,
// else any trajectory file), else the sequence's state_groundtruth_estimate0/data.csv;
// nothing when there is neither (a folder without data.csv, as in Kimera's MicroEurocDataset,
// is none). The poses are kept only with keep_poses: held during the keyframe loop they add to
// the replay's peak memory (2 MB for the 83 s of anchor_sim_V1_02), so they are read then only
// when NEES needs them.
Expected<GroundTruth> readGroundTruth(const ReplayOptions& options,
                                      const datasets::EurocSequence& seq,
                                      std::int64_t t_first_frame, bool keep_poses) {
  if (!options.groundtruth.empty()) {
    if (datasets::isGroundTruthStateCsv(options.groundtruth)) {
      return readStateFile(options.groundtruth, t_first_frame, keep_poses);
    }
    return readPoseFile(options.groundtruth, t_first_frame, keep_poses);
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(sequenceTruthPath(seq), ec)) return GroundTruth();
  return readStateFile(sequenceTruthPath(seq), t_first_frame, keep_poses);
}

// The trajectory to evaluate against: options.groundtruth, else the sequence's ground truth
// (read again unless `gt` holds its poses already); empty when there is none.
Expected<eval::Trajectory> evaluationTruth(const ReplayOptions& options,
                                           const datasets::EurocSequence& seq, GroundTruth* gt) {
  if (!options.groundtruth.empty()) return readTruthFile(options.groundtruth);
  if (!gt->poses.empty() || !gt->init) return std::move(gt->poses);
  Expected<GroundTruth> read = readGroundTruth(options, seq, gt->init->t_ns, true);
  if (!read.isOk()) return read.status();
  return std::move(read.value().poses);
}

Status initializeBackend(const ReplayOptions& options, const GroundTruth& gt, Backend* backend) {
  if (gt.init && !options.static_init) {
    const datasets::GroundTruthState& g = *gt.init;
    return backend->initialize(g.t_ns, NavState(g.T_w_b, g.v_w), ImuBias(g.bias_acc, g.bias_gyro));
  }
  return backend->initializeStatic();
}

// Where the IMU stream stands between frames.
struct ImuCursor {
  bool done = false;  // past the last sample
  bool any = false;   // a sample was read
  std::int64_t last_t_ns = 0;
};

// The IMU samples after the previous call, up to and including the first at or after t_ns.
Status readImuUpTo(std::int64_t t_ns, ReplayInput* input, ImuCursor* cursor,
                   std::vector<ImuSample>* samples) {
  samples->clear();
  ImuSample s;
  while (!cursor->done && !(cursor->any && cursor->last_t_ns >= t_ns)) {
    Expected<bool> got = input->nextImu(&s);
    if (!got.isOk()) return got.status();
    if (!*got) {
      cursor->done = true;
      break;
    }
    cursor->any = true;
    cursor->last_t_ns = s.t_ns;
    samples->push_back(s);
  }
  return Status::ok();
}

// Hands the back end the samples and the frame; `latency_s` is the time of addFrame (where a
// keyframe is processed). Samples the back end refuses as corrupt are skipped with a warning
// for the first few; a frame refused before the initialization (static start) is no error.
// The IMU-rate state at each accepted sample goes into *imu_rate (reserved by the caller).
Status feedBackend(const std::vector<ImuSample>& samples, const StereoFrame& frame,
                   const std::string& imu_path, Backend* backend, int* refused_imu,
                   double* latency_s, eval::Trajectory* imu_rate) {
  constexpr int kMaxImuWarnings = 5;
  for (const ImuSample& s : samples) {
    const Status st = backend->addImu(s);
    if (st.code() == StatusCode::kInvalidArgument) {
      if (++*refused_imu <= kMaxImuWarnings) {
        std::fprintf(stderr, "canopy replay: %s: sample skipped: %s\n", imu_path.c_str(),
                     st.message().c_str());
      }
      continue;
    } else if (!st.isOk()) {
      return st;
    }
    const Expected<ImuRateState> x = backend->predict(s.t_ns);
    if (x.isOk()) imu_rate->add(s.t_ns, x->T_w_b);
  }
  const Clock::time_point t0 = Clock::now();
  const Status st = backend->addFrame(frame);
  *latency_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!st.isOk() && st.code() != StatusCode::kFailedPrecondition) return st;
  return Status::ok();
}

// One output into run->rows (with the pose NEES and the bias error where a covariance came
// out), and the smoothed estimates; the heap once the warm-up is over.
void recordOutput(const ReplayOptions& options, const GroundTruth& truth, double latency_s,
                  const KeyframeOutput& out, const Backend& backend, RunRecord* run) {
  const eval::Trajectory& gt = truth.poses;
  {
    Row row;
    row.t_ns = out.t_ns;
    row.index = out.index;
    row.keyframe_status = out.keyframe_status;
    row.keyframe_reason = out.keyframe_decision.reason;
    row.T_w_b = out.T_w_b;
    row.v_w = out.v_w;
    row.bias = out.bias;
    row.stats = out.stats;
    row.latency_s = latency_s;
    if (out.covariance && !gt.empty()) {
      const std::size_t i = nearestIndex(gt, out.t_ns);
      const Eigen::Matrix<double, 6, 1> e = gt.T_w_b[i].boxminus(out.T_w_b);
      const Eigen::Matrix<double, 6, 6> P = out.covariance->topLeftCorner<6, 6>();
      row.nees = e.dot(P.ldlt().solve(e));
      if (i < truth.biases.size()) {
        const ImuBias& b = truth.biases[i];
        Eigen::Matrix<double, 6, 1> d;
        d << out.bias.acc - b.acc, out.bias.gyro - b.gyro;
        const Eigen::Matrix<double, 6, 1> sigma =
            out.covariance->bottomRightCorner<6, 6>().diagonal().cwiseSqrt();
        row.bias_z = d.cwiseQuotient(sigma);
      }
    }
    run->rows.push_back(std::move(row));
    recordOldest(backend, &run->smoothed);
    if (run->heap_mb_after_warmup < 0.0 &&
        static_cast<int>(run->rows.size()) >= options.warmup_keyframes) {
      run->heap_mb_after_warmup = heapInUseMb();
    }
  }
}

// The back end's new outputs (recordOutput).
void collectOutputs(const ReplayOptions& options, const GroundTruth& truth, double latency_s,
                    Backend* backend, RunRecord* run) {
  KeyframeOutput out;
  while (backend->popOutput(&out)) recordOutput(options, truth, latency_s, out, *backend, run);
}

void printProgress(std::uint64_t frames, const std::vector<Row>& rows) {
  std::fprintf(
      stderr, "\r  replay: %llu frames, %zu keyframes, %.1f s of data",
      static_cast<unsigned long long>(frames), rows.size(),
      rows.empty() ? 0.0 : static_cast<double>(rows.back().t_ns - rows.front().t_ns) * 1e-9);
}

// Every frame from `frame` (the first) on, with the IMU in time order.
Status runKeyframeLoop(const ReplayOptions& options, const GroundTruth& truth,
                       const StereoFrame* frame, ReplayInput* input, Backend* backend,
                       RunRecord* run) {
  const eval::Trajectory& gt = truth.poses;
  const bool progress = options.progress && isatty(fileno(stderr)) != 0;
  ImuCursor cursor;
  std::vector<ImuSample> samples;
  std::uint64_t frames = 0;
  while (frame != nullptr) {
    ++frames;
    CANOPY_RETURN_IF_ERROR(readImuUpTo(frame->t_ns, input, &cursor, &samples));
    if (options.nees_every_n > 0 && !gt.empty() &&
        backend->numKeyframes() % static_cast<std::uint64_t>(options.nees_every_n) == 0) {
      backend->requestCovariance();
    }
    // Room for the IMU-rate rows of these samples, before the steady-state accounting starts
    // (geometric growth, as push_back's).
    const std::size_t rows = run->imu_rate.size() + samples.size();
    if (run->imu_rate.t_ns.capacity() < rows) {
      run->imu_rate.t_ns.reserve(2 * rows);
      run->imu_rate.T_w_b.reserve(2 * rows);
    }
    if (options.before_backend) options.before_backend(static_cast<int>(run->rows.size()));
    double latency_s = 0.0;
    const Status st = feedBackend(samples, *frame, input->imuPath(), backend,
                                  &run->refused_imu, &latency_s, &run->imu_rate);
    if (options.after_backend) options.after_backend();
    CANOPY_RETURN_IF_ERROR(st);
    collectOutputs(options, truth, latency_s, backend, run);
    if (progress && frames % 20 == 0) printProgress(frames, run->rows);
    Expected<const StereoFrame*> next = input->nextFrame();
    if (!next.isOk()) return next.status();
    frame = *next;
  }
  if (progress) std::fprintf(stderr, "\n");
  // Frames the IMU never covered (it ended first) are processed now, on vision, and counted.
  backend->finish();
  collectOutputs(options, truth, 0.0, backend, run);
  run->faults = backend->faults();
  run->heap_mb_end = heapInUseMb();
  return Status::ok();
}

// --realtime: the streams paced by their timestamps (at options.realtime_speed) through a
// vio::Pipeline, as a front end feeds it. The outputs are recorded in the pipeline's callback
// (on its worker thread, between Backend calls, so reading the Backend there is safe), with
// the end-to-end time from the frame's addFrame call; a row's latency is the update time
// (BackendStats::seconds_total). The IMU-rate rows are Pipeline::predict at each sample (the
// samples where the worker was too far behind to extrapolate are left out). Ends with the
// pipeline finished and stopped in *pipeline (which owns the back end).
Status runRealtimeLoop(const ReplayOptions& options, const GroundTruth& truth,
                       const StereoFrame* frame, ReplayInput* input,
                       std::unique_ptr<Backend> backend, RunRecord* run,
                       std::unique_ptr<Pipeline>* pipeline) {
  const Backend* raw = backend.get();
  std::mutex arrivals_mutex;
  std::vector<std::pair<std::int64_t, Clock::time_point>> arrivals;  // frame t_ns, addFrame
  PipelineParams pp;
  pp.output_queue_capacity = 0;  // the callback only
  pp.on_output = [&](const KeyframeOutput& out) {
    const Clock::time_point now = Clock::now();
    {
      std::lock_guard<std::mutex> lock(arrivals_mutex);
      auto it = std::lower_bound(
          arrivals.begin(), arrivals.end(), out.t_ns,
          [](const std::pair<std::int64_t, Clock::time_point>& a, std::int64_t t) {
            return a.first < t;
          });
      if (it != arrivals.end() && it->first == out.t_ns) {
        run->end_to_end_s.push_back(std::chrono::duration<double>(now - it->second).count());
      }
    }
    recordOutput(options, truth, out.stats.seconds_total, out, *raw, run);
  };
  Expected<std::unique_ptr<Pipeline>> created = Pipeline::create(std::move(backend), pp);
  if (!created.isOk()) return created.status();
  *pipeline = std::move(created).value();
  Pipeline& p = **pipeline;
  const Clock::time_point start = Clock::now();
  const std::int64_t t0 = frame->t_ns;
  auto due = [&](std::int64_t t_ns) {
    return start + std::chrono::nanoseconds(static_cast<std::int64_t>(
                       static_cast<double>(t_ns - t0) / options.realtime_speed));
  };
  ImuCursor cursor;
  std::vector<ImuSample> samples;
  Status st;
  while (frame != nullptr && st.isOk()) {
    st = readImuUpTo(frame->t_ns, input, &cursor, &samples);
    if (!st.isOk()) break;
    for (const ImuSample& s : samples) {
      std::this_thread::sleep_until(due(s.t_ns));
      if (!p.addImu(s).isOk()) {  // out of order (the reader refuses that) or queue full
        ++run->refused_imu;
        continue;
      }
      const Expected<ImuRateState> x = p.predict(s.t_ns);
      if (x.isOk()) run->imu_rate.add(s.t_ns, x->T_w_b);
    }
    std::this_thread::sleep_until(due(frame->t_ns));
    {
      std::lock_guard<std::mutex> lock(arrivals_mutex);
      arrivals.emplace_back(frame->t_ns, Clock::now());
    }
    st = p.addFrame(*frame);
    if (!st.isOk()) break;
    Expected<const StereoFrame*> next = input->nextFrame();
    if (!next.isOk()) {
      st = next.status();
      break;
    }
    frame = *next;
  }
  if (st.isOk()) st = p.finish();
  p.stop();  // no callback after this: the captured locals may go
  const PipelineStats ps = p.stats();
  run->refused_imu += static_cast<int>(ps.imu_rejected);
  run->dropped_frames = ps.frames_dropped_non_keyframe + ps.frames_dropped_oldest;
  run->faults = raw->faults();
  run->heap_mb_end = heapInUseMb();
  return st;
}

// Keyframe counts, latency and phase percentiles, mean sizes; kFailedPrecondition when no
// keyframe was processed.
Status summarizeKeyframes(const ReplayOptions& options, const RunRecord& run, ReplaySummary* sum) {
  std::vector<double> lat;
  std::vector<std::vector<double>> phases(std::size(kPhases));
  double nees_sum = 0.0;
  int acc_within = 0, gyro_within = 0;
  const std::int64_t bias_from_ns =
      run.rows.empty()
          ? 0
          : run.rows.front().t_ns + static_cast<std::int64_t>(options.bias_check_after_s * 1e9);
  for (const Row& o : run.rows) {
    if (o.keyframe_status == KeyframeStatus::kFailed) {
      ++sum->failed_keyframes;
      continue;
    }
    ++sum->keyframes;
    sum->zero_motion_keyframes += o.keyframe_status == KeyframeStatus::kZeroMotion ? 1 : 0;
    sum->imu_only_keyframes += o.keyframe_status == KeyframeStatus::kImuOnly ? 1 : 0;
    sum->recovered_keyframes += o.keyframe_status == KeyframeStatus::kRecovered ? 1 : 0;
    sum->imu_gap_keyframes += o.keyframe_status == KeyframeStatus::kImuGap ? 1 : 0;
    sum->reinitialized_keyframes += o.keyframe_status == KeyframeStatus::kReinitialized ? 1 : 0;
    ++sum->keyframe_reasons[static_cast<std::size_t>(o.keyframe_reason)];
    lat.push_back(o.latency_s * 1e3);
    for (std::size_t i = 0; i < std::size(kPhases); ++i) {
      phases[i].push_back(o.stats.*kPhases[i].seconds * 1e3);
    }
    sum->mono_disparity_observations += o.stats.mono_disparity_observations;
    sum->outside_image_observations += o.stats.outside_image_observations;
    sum->mean_smart_factors += o.stats.smart_factors;
    sum->mean_landmarks += o.stats.landmarks;
    sum->mean_factors += o.stats.factors;
    if (o.nees >= 0.0) {
      nees_sum += o.nees;
      ++sum->nees_samples;
    }
    if (o.bias_z && o.t_ns >= bias_from_ns) {
      ++sum->bias_samples;
      for (int a = 0; a < 3; ++a) {
        acc_within += std::abs((*o.bias_z)[a]) <= 2.0 ? 1 : 0;
        gyro_within += std::abs((*o.bias_z)[3 + a]) <= 2.0 ? 1 : 0;
      }
      sum->bias_acc_z_rms += o.bias_z->head<3>().squaredNorm() / 3.0;
      sum->bias_gyro_z_rms += o.bias_z->tail<3>().squaredNorm() / 3.0;
    }
  }
  if (sum->bias_samples > 0) {
    const double n_components = 3.0 * sum->bias_samples;
    sum->bias_acc_within_2sigma = acc_within / n_components;
    sum->bias_gyro_within_2sigma = gyro_within / n_components;
    sum->bias_acc_z_rms = std::sqrt(sum->bias_acc_z_rms / sum->bias_samples);
    sum->bias_gyro_z_rms = std::sqrt(sum->bias_gyro_z_rms / sum->bias_samples);
  }
  if (sum->keyframes == 0) {
    std::string why;
    if (run.rows.empty() && run.frames_before_init > 0) {
      why = " (all " + std::to_string(run.frames_before_init) +
            " frames came before the initialization: for a static start the IMU must be still "
            "for initialization.static_duration_s within the static_max_*_spread limits; give "
            "--groundtruth FILE to initialize from a trajectory)";
    }
    return Status(StatusCode::kFailedPrecondition,
                  "replay of " + options.dataset + ": no keyframe was processed" + why);
  }
  const double n = sum->keyframes;
  sum->mean_smart_factors /= n;
  sum->mean_landmarks /= n;
  sum->mean_factors /= n;
  sum->nees_mean = sum->nees_samples > 0 ? nees_sum / sum->nees_samples : 0.0;
  sum->latency_ms_p50 = percentile(lat, 0.5);
  sum->latency_ms_p95 = percentile(lat, 0.95);
  sum->latency_ms_p99 = percentile(lat, 0.99);
  sum->latency_ms_max = percentile(lat, 1.0);
  for (double l : lat) sum->latency_ms_mean += l / n;
  for (std::size_t i = 0; i < std::size(kPhases); ++i) {
    sum->phase_ms_p50.*kPhases[i].ms = percentile(phases[i], 0.5);
    sum->phase_ms_p99.*kPhases[i].ms = percentile(phases[i], 0.99);
  }
  sum->refused_imu_samples = run.refused_imu;
  sum->frames_without_imu = run.faults.frames_without_imu;
  sum->outputs_dropped = run.faults.outputs_dropped;
  sum->heap_mb_after_warmup = run.heap_mb_after_warmup;
  sum->heap_mb_end = run.heap_mb_end;
  return Status::ok();
}

// The output at each keyframe and each keyframe's smoothed estimate (failed keyframes and
// repeated timestamps left out).
void buildEstimates(const RunRecord& run, eval::Trajectory* estimate,
                    eval::Trajectory* smoothed_estimate) {
  for (const Row& o : run.rows) {
    if (o.keyframe_status == KeyframeStatus::kFailed) continue;
    if (estimate->empty() || o.t_ns > estimate->t_ns.back()) {
      estimate->add(o.t_ns, o.T_w_b);
      auto it = run.smoothed.find(o.index);
      smoothed_estimate->add(o.t_ns, it != run.smoothed.end() ? it->second : o.T_w_b);
    }
  }
}

// The same factors over all keyframes, solved by the batch solver from the fixed-lag
// estimate.
Status solveBatch(const Backend& backend, const RunRecord& run, ReplaySummary* sum,
                  eval::Trajectory* batch_estimate) {
  FactorGraph graph;
  Values values;
  CANOPY_RETURN_IF_ERROR(backend.buildBatchProblem(&graph, &values));
  BatchOptions bo;
  const BatchSummary bs = optimizeBatch(graph, bo, &values);
  if (!bs.status.isOk()) return wrap(bs.status, "batch solve");
  sum->has_batch = true;
  sum->batch_seconds = bs.seconds;
  sum->batch_iterations = bs.iterations;
  for (const Row& r : run.rows) {
    if (r.keyframe_status == KeyframeStatus::kFailed) continue;
    const Pose3* T = values.find<Pose3>(X(r.index));
    if (T == nullptr) continue;
    if (batch_estimate->empty() || r.t_ns > batch_estimate->t_ns.back()) {
      batch_estimate->add(r.t_ns, *T);
    }
  }
  return Status::ok();
}

struct Estimates {
  eval::Trajectory fixed_lag, smoothed, batch;
  eval::Trajectory imu_rate;  // at every IMU sample (RunRecord::imu_rate)
};

struct Evaluations {
  eval::EvaluationResult fixed_lag, batch;
};

// ATE, rotation error and RPE of the estimates against the truth (nothing when it is empty).
Status evaluate(const eval::Trajectory& truth, const Estimates& est, ReplaySummary* sum,
                Evaluations* ev) {
  if (truth.empty()) return Status::ok();
  Expected<eval::EvaluationResult> e = eval::evaluateTrajectory(truth, est.fixed_lag);
  if (!e.isOk()) return e.status();
  ev->fixed_lag = std::move(e).value();
  sum->has_groundtruth = true;
  sum->ate_rmse_m = ev->fixed_lag.ate.translation.rmse;
  sum->rot_rmse_deg = ev->fixed_lag.ate.rotation.rmse;
  double tp = 0.0, rd = 0.0;
  int segs = 0;
  for (const eval::RpeSegment& s : ev->fixed_lag.rpe) {
    if (s.pairs == 0) continue;
    tp += s.translation_percent.mean;
    rd += s.rotation.mean / s.length_m;
    ++segs;
  }
  sum->rpe_trans_mean_pct = segs > 0 ? tp / segs : 0.0;
  sum->rpe_rot_mean_deg_per_m = segs > 0 ? rd / segs : 0.0;
  Expected<eval::EvaluationResult> es = eval::evaluateTrajectory(truth, est.smoothed);
  if (!es.isOk()) return es.status();
  sum->smoothed_ate_rmse_m = es->ate.translation.rmse;
  if (est.imu_rate.size() >= 2) {
    Expected<eval::EvaluationResult> er = eval::evaluateTrajectory(truth, est.imu_rate);
    if (!er.isOk()) return er.status();
    sum->imu_rate_ate_rmse_m = er->ate.translation.rmse;
  }
  if (sum->has_batch) {
    Expected<eval::EvaluationResult> eb = eval::evaluateTrajectory(truth, est.batch);
    if (!eb.isOk()) return eb.status();
    ev->batch = std::move(eb).value();
    sum->batch_ate_rmse_m = ev->batch.ate.translation.rmse;
    sum->batch_rot_rmse_deg = ev->batch.ate.rotation.rmse;
  }
  return Status::ok();
}

std::string summaryJson(const ReplayOptions& options, const ReplaySummary& sum) {
  std::ostringstream js;
  js.precision(6);
  js << "{\"dataset\": \"" << options.dataset << "\", \"mode\": \""
     << (options.batch ? "batch" : "fixed-lag") << "\", \"keyframes\": " << sum.keyframes
     << ", \"failed_keyframes\": " << sum.failed_keyframes
     << ", \"refused_imu_samples\": " << sum.refused_imu_samples
     << ", \"zero_motion_keyframes\": " << sum.zero_motion_keyframes
     << ", \"imu_only_keyframes\": " << sum.imu_only_keyframes
     << ", \"recovered_keyframes\": " << sum.recovered_keyframes
     << ", \"imu_gap_keyframes\": " << sum.imu_gap_keyframes
     << ", \"reinitialized_keyframes\": " << sum.reinitialized_keyframes
     << ", \"keyframe_reasons\": {";
  for (std::size_t r = 1; r < sum.keyframe_reasons.size(); ++r) {
    js << (r > 1 ? ", \"" : "\"") << toString(static_cast<KeyframeReason>(r))
       << "\": " << sum.keyframe_reasons[r];
  }
  js << "}"
     << ", \"frames_without_imu\": " << sum.frames_without_imu
     << ", \"outputs_dropped\": " << sum.outputs_dropped
     << ", \"mono_disparity_observations\": " << sum.mono_disparity_observations
     << ", \"outside_image_observations\": " << sum.outside_image_observations
     << ", \"sequence_s\": " << sum.sequence_s << ", \"latency_ms_p50\": " << sum.latency_ms_p50
     << ", \"latency_ms_p95\": " << sum.latency_ms_p95
     << ", \"latency_ms_p99\": " << sum.latency_ms_p99
     << ", \"latency_ms_max\": " << sum.latency_ms_max
     << ", \"latency_ms_mean\": " << sum.latency_ms_mean << ", \"phase_ms_p50\": {"
     << phaseJsonFields(sum.phase_ms_p50) << "}, \"phase_ms_p99\": {"
     << phaseJsonFields(sum.phase_ms_p99) << "}, \"mean_smart_factors\": " << sum.mean_smart_factors
     << ", \"mean_landmarks\": " << sum.mean_landmarks << ", \"mean_factors\": " << sum.mean_factors
     << ", \"peak_rss_mb\": " << sum.peak_rss_mb << ", \"start_rss_mb\": " << sum.start_rss_mb
     << ", \"warmup_keyframes\": " << options.warmup_keyframes;
  if (sum.heap_mb_after_warmup >= 0.0) {
    js << ", \"heap_mb_after_warmup\": " << sum.heap_mb_after_warmup;
  }
  js << ", \"heap_mb_end\": " << sum.heap_mb_end << ", \"wall_s\": " << sum.wall_s;
  if (sum.realtime_speed > 0.0) {
    js << ", \"realtime_speed\": " << sum.realtime_speed
       << ", \"end_to_end_ms_p50\": " << sum.end_to_end_ms_p50
       << ", \"end_to_end_ms_p99\": " << sum.end_to_end_ms_p99
       << ", \"dropped_frames\": " << sum.dropped_frames;
  }
  if (sum.has_groundtruth) {
    js << ", \"align\": \"posyaw\", \"ate_rmse_m\": " << sum.ate_rmse_m
       << ", \"rot_rmse_deg\": " << sum.rot_rmse_deg
       << ", \"smoothed_ate_rmse_m\": " << sum.smoothed_ate_rmse_m
       << ", \"imu_rate_samples\": " << sum.imu_rate_samples
       << ", \"imu_rate_ate_rmse_m\": " << sum.imu_rate_ate_rmse_m
       << ", \"rpe_trans_mean_pct\": " << sum.rpe_trans_mean_pct
       << ", \"rpe_rot_mean_deg_per_m\": " << sum.rpe_rot_mean_deg_per_m;
  }
  if (sum.nees_samples > 0) {
    js << ", \"pose_nees_mean\": " << sum.nees_mean << ", \"nees_samples\": " << sum.nees_samples;
  }
  if (sum.bias_samples > 0) {
    js << ", \"bias_samples\": " << sum.bias_samples
       << ", \"bias_acc_within_2sigma\": " << sum.bias_acc_within_2sigma
       << ", \"bias_gyro_within_2sigma\": " << sum.bias_gyro_within_2sigma
       << ", \"bias_acc_z_rms\": " << sum.bias_acc_z_rms
       << ", \"bias_gyro_z_rms\": " << sum.bias_gyro_z_rms;
  }
  if (sum.has_batch) {
    js << ", \"batch_seconds\": " << sum.batch_seconds
       << ", \"batch_iterations\": " << sum.batch_iterations;
    if (sum.has_groundtruth) {
      js << ", \"batch_ate_rmse_m\": " << sum.batch_ate_rmse_m
         << ", \"batch_rot_rmse_deg\": " << sum.batch_rot_rmse_deg;
    }
  }
  js << "}";
  return js.str();
}

Status writeOutputs(const std::string& dir, const RunRecord& run, const Estimates& est,
                    const Evaluations& ev, const ReplaySummary& sum) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status(StatusCode::kIoError, "cannot create " + dir + ": " + ec.message());
  CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(est.fixed_lag, dir + "/trajectory.csv",
                                               eval::TrajectoryFormat::kEurocCsv));
  CANOPY_RETURN_IF_ERROR(
      eval::writeTrajectory(est.fixed_lag, dir + "/trajectory.tum", eval::TrajectoryFormat::kTum));
  CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(est.smoothed, dir + "/trajectory_smoothed.tum",
                                               eval::TrajectoryFormat::kTum));
  CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(est.imu_rate, dir + "/imu_rate_trajectory.csv",
                                               eval::TrajectoryFormat::kEurocCsv));
  std::ostringstream kf;
  writeKeyframesCsv(run.rows, kf);
  CANOPY_RETURN_IF_ERROR(writeText(dir + "/keyframes.csv", kf.str()));
  CANOPY_RETURN_IF_ERROR(writeText(dir + "/summary.json", sum.json + "\n"));
  eval::ReportContext ctx;
  ctx.estimate_path = dir + "/trajectory.csv";
  if (sum.has_groundtruth)
    CANOPY_RETURN_IF_ERROR(eval::writeReport(ev.fixed_lag, ctx, dir + "/eval"));
  if (!sum.has_batch) return Status::ok();
  CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(est.batch, dir + "/trajectory_batch.csv",
                                               eval::TrajectoryFormat::kEurocCsv));
  CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(est.batch, dir + "/trajectory_batch.tum",
                                               eval::TrajectoryFormat::kTum));
  if (sum.has_groundtruth) {
    ctx.estimate_path = dir + "/trajectory_batch.csv";
    CANOPY_RETURN_IF_ERROR(eval::writeReport(ev.batch, ctx, dir + "/eval_batch"));
  }
  return Status::ok();
}

}  // namespace

std::string phaseJsonFields(const PhaseMs& phases) {
  std::ostringstream js;
  js.precision(6);
  for (const Phase& p : kPhases) {
    js << (&p == kPhases ? "" : ", ") << '"' << p.name << "\": " << phases.*p.ms;
  }
  return js.str();
}

double peakRssMb() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // Linux: kilobytes
}

double currentRssMb() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  if (!(statm >> pages >> resident)) return 0.0;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1048576.0;
}

double heapInUseMb() {
#ifdef CANOPY_GLIBC_MALLOC
  const struct mallinfo2 m = mallinfo2();
  return static_cast<double>(m.uordblks + m.hblkhd) / 1048576.0;
#else
  return 0.0;
#endif
}

Expected<ReplaySummary> runReplay(const ReplayOptions& options) {
  const Clock::time_point t_start = Clock::now();
  const double start_rss_mb = currentRssMb();
  Expected<datasets::EurocSequence> seq = datasets::EurocSequence::open(options.dataset);
  if (!seq.isOk()) return seq.status();
  if (!options.out_dir.empty()) {
    CANOPY_RETURN_IF_ERROR(seq->checkOutputOutsideInputs(
        options.out_dir, {"cam0", "cam1", "imu0", "state_groundtruth_estimate0", "tracks0"},
        "--out"));
  }
  Expected<std::string> tracks_dir =
      resolveTracksDir(*seq, options.dataset, options.out_dir, options.tracker);
  if (!tracks_dir.isOk()) return tracks_dir.status();
  Expected<std::unique_ptr<Backend>> created = createBackend(options, *seq, *tracks_dir);
  if (!created.isOk()) return created.status();
  std::unique_ptr<Backend> backend = std::move(created).value();
  Expected<ReplayInput> opened = ReplayInput::open(*seq, *tracks_dir, options.preload);
  if (!opened.isOk()) return opened.status();
  ReplayInput input = std::move(opened).value();

  Expected<const StereoFrame*> first = input.nextFrame();
  if (!first.isOk()) return first.status();
  if (*first == nullptr) {
    return Status(StatusCode::kFailedPrecondition, input.tracksPath() + ": no frames");
  }
  Expected<GroundTruth> gt =
      readGroundTruth(options, *seq, (*first)->t_ns, options.nees_every_n > 0);
  if (!gt.isOk()) return gt.status();
  CANOPY_RETURN_IF_ERROR(initializeBackend(options, *gt, backend.get()));

  RunRecord run;
  std::unique_ptr<Pipeline> pipeline;  // --realtime: it owns the back end
  if (options.realtime_speed > 0.0) {
    CANOPY_RETURN_IF_ERROR(runRealtimeLoop(options, *gt, *first, &input, std::move(backend),
                                           &run, &pipeline));
  } else {
    CANOPY_RETURN_IF_ERROR(
        runKeyframeLoop(options, *gt, *first, &input, backend.get(), &run));
  }
  const Backend& done = pipeline ? pipeline->backend() : *backend;
  run.frames_before_init = done.framesBeforeInit();
  recordWindow(done, &run.smoothed);

  ReplaySummary sum;
  CANOPY_RETURN_IF_ERROR(summarizeKeyframes(options, run, &sum));
  Estimates est;
  buildEstimates(run, &est.fixed_lag, &est.smoothed);
  est.imu_rate = std::move(run.imu_rate);
  sum.imu_rate_samples = est.imu_rate.size();
  sum.sequence_s =
      static_cast<double>(est.fixed_lag.t_ns.back() - est.fixed_lag.t_ns.front()) * 1e-9;
  if (options.batch) CANOPY_RETURN_IF_ERROR(solveBatch(done, run, &sum, &est.batch));
  sum.realtime_speed = options.realtime_speed;
  sum.end_to_end_ms_p50 = 1e3 * percentile(run.end_to_end_s, 0.5);
  sum.end_to_end_ms_p99 = 1e3 * percentile(run.end_to_end_s, 0.99);
  sum.dropped_frames = run.dropped_frames;
  // The back end is done with: its memory goes back before the evaluation reads the ground
  // truth (83 s of it are 2 MB), so that the replay's peak is that of the keyframe loop.
  backend.reset();
  pipeline.reset();
  releaseFreeHeap();

  Expected<eval::Trajectory> truth = evaluationTruth(options, *seq, &gt.value());
  if (!truth.isOk()) return truth.status();
  Evaluations ev;
  CANOPY_RETURN_IF_ERROR(evaluate(*truth, est, &sum, &ev));
  sum.peak_rss_mb = peakRssMb();
  sum.start_rss_mb = start_rss_mb;
  sum.wall_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  sum.json = summaryJson(options, sum);
  if (!options.out_dir.empty()) {
    CANOPY_RETURN_IF_ERROR(writeOutputs(options.out_dir, run, est, ev, sum));
  }
  return sum;
}

}  // namespace canopy::vio
