#include "vio/tools/replay.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <unordered_map>

#include "core/batch/batch_solver.h"
#include "datasets/euroc/euroc_reader.h"
#include "datasets/evaluation/evaluation_report.h"
#include "datasets/evaluation/trajectory_io.h"
#include "datasets/evaluation/trajectory_metrics.h"
#include "vio/backend/backend.h"
#ifdef CANOPY_HAVE_FRONTEND
#include "vio/frontend/euroc_tracking.h"
#endif

namespace canopy::vio {
namespace {

using Clock = std::chrono::steady_clock;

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

struct Row {
  KeyframeOutput out;
  double latency_s = 0.0;
  double nees = -1.0;
};

void writeKeyframesCsv(const std::vector<Row>& rows, std::ostream& os) {
  os << "# t_ns,index,status,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bax,bay,baz,bgx,bgy,bgz,"
        "latency_ms,preintegrate_ms,tracks_ms,update_ms,relinearize_ms,ordering_ms,"
        "eliminate_ms,backsubstitute_ms,marginalize_ms,output_ms,factors,smart_factors,"
        "landmarks,new_tracks,extended_tracks,frozen_tracks,rejected_tracks,gated,cliques,"
        "relinearized,reeliminated,marginalized,nees\n";
  char buf[1024];
  for (const Row& r : rows) {
    const KeyframeOutput& o = r.out;
    const Eigen::Quaterniond q = o.T_w_b.rotation().quaternion();
    const Eigen::Vector3d& p = o.T_w_b.translation();
    const BackendStats& s = o.stats;
    std::snprintf(
        buf, sizeof(buf),
        "%lld,%llu,%s,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.6f,%.6f,%.6f,%.6g,%.6g,%.6g,%.6g,"
        "%.6g,%.6g,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d,%d,%d,%d,%d,%d,%d,"
        "%d,%d,%d,%d,%.4g\n",
        static_cast<long long>(o.t_ns), static_cast<unsigned long long>(o.index),
        toString(o.keyframe_status), p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z(), o.v_w.x(),
        o.v_w.y(), o.v_w.z(), o.bias.acc.x(), o.bias.acc.y(), o.bias.acc.z(), o.bias.gyro.x(),
        o.bias.gyro.y(), o.bias.gyro.z(), r.latency_s * 1e3, s.seconds_preintegrate * 1e3,
        s.seconds_tracks * 1e3, s.seconds_update * 1e3, s.seconds_isam2_relinearize * 1e3,
        s.seconds_isam2_ordering * 1e3, s.seconds_isam2_eliminate * 1e3,
        s.seconds_isam2_backsubstitute * 1e3, s.seconds_marginalize * 1e3, s.seconds_output * 1e3,
        s.factors, s.smart_factors, s.landmarks, s.new_tracks, s.extended_tracks, s.frozen_tracks,
        s.rejected_tracks, s.gated_observations, s.cliques, s.relinearized, s.reeliminated,
        s.marginalized, r.nees);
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

Status writeText(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) return Status(StatusCode::kIoError, "cannot write " + path);
  return Status::ok();
}

}  // namespace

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

Expected<ReplaySummary> runReplay(const ReplayOptions& options) {
  const Clock::time_point t_start = Clock::now();
  const double start_rss_mb = currentRssMb();
  Expected<datasets::EurocSequence> seq = datasets::EurocSequence::open(options.dataset);
  if (!seq.isOk()) return seq.status();
#ifdef CANOPY_HAVE_FRONTEND
  // Images but no tracks: run the stereo front end first; it writes mav0/tracks0.
  if (!seq->hasSensor("tracks0") && seq->hasSensor("cam0") && seq->hasSensor("cam1")) {
    std::fprintf(stderr, "%s: no tracks0, running the stereo front end on cam0/cam1 first\n",
                 options.dataset.c_str());
    Expected<frontend::TrackingRunSummary> tracked =
        frontend::runEurocTracking(options.dataset, frontend::TrackingRunOptions());
    if (!tracked.isOk()) return tracked.status();
    seq = datasets::EurocSequence::open(options.dataset);
    if (!seq.isOk()) return seq.status();
  }
#endif
  Expected<datasets::ImuSensorInfo> imu_info = seq->imuInfo();
  if (!imu_info.isOk()) return imu_info.status();
  Expected<datasets::StereoTracksCalibration> tracks_calib = seq->tracksCalibration();
  if (!tracks_calib.isOk()) return tracks_calib.status();

  BackendParams params;
  if (options.params != nullptr) {
    params = *options.params;
  } else if (!options.config.empty()) {
    Expected<BackendParams> loaded = loadBackendParams(options.config);
    if (!loaded.isOk()) return loaded.status();
    params = *loaded;
  }
  params.keep_history = params.keep_history || options.batch;

  ImuParams imu;
  imu.gyro_noise_density = imu_info->gyro_noise_density;
  imu.accel_noise_density = imu_info->acc_noise_density;
  imu.gyro_random_walk = imu_info->gyro_random_walk;
  imu.accel_random_walk = imu_info->acc_random_walk;
  imu.T_b_s = imu_info->T_b_s;
  imu.rate_hz = imu_info->rate_hz;
  const datasets::StereoTracksCalibration& tc = *tracks_calib;
  Expected<StereoCalibration> K =
      StereoCalibration::create(tc.fx, tc.fy, 0.0, tc.cx, tc.cy, tc.baseline);
  if (!K.isOk()) return wrap(K.status(), seq->sensorDir("tracks0") + "/sensor.yaml");
  Expected<std::unique_ptr<Backend>> created =
      Backend::create(params, imu, StereoCamera(*K, tc.T_b_c));
  if (!created.isOk()) return created.status();
  Backend& backend = **created;

  Expected<datasets::ImuCsvReader> imu_reader = seq->openImu();
  if (!imu_reader.isOk()) return imu_reader.status();
  Expected<datasets::TracksCsvReader> tracks = seq->openTracks();
  if (!tracks.isOk()) return tracks.status();

  // The first frame, then the ground truth: its poses (evaluation, NEES) and the full state
  // nearest to the first frame (initialization); the full states are not kept.
  datasets::StereoFrame dframe;
  Expected<bool> first = tracks.value().next(&dframe);
  if (!first.isOk()) return first.status();
  if (!*first) {
    return Status(StatusCode::kFailedPrecondition, seq->sensorDir("tracks0") + ": no frames");
  }
  eval::Trajectory gt;
  datasets::GroundTruthState init_state;
  bool has_init_state = false;
  if (seq->hasSensor("state_groundtruth_estimate0")) {
    Expected<datasets::GroundTruthCsvReader> reader = seq->openGroundTruth();
    if (!reader.isOk()) return reader.status();
    datasets::GroundTruthState s;
    for (;;) {
      Expected<bool> got = reader.value().next(&s);
      if (!got.isOk()) return got.status();
      if (!*got) break;
      gt.add(s.t_ns, s.T_w_b);
      if (!has_init_state ||
          std::llabs(s.t_ns - dframe.t_ns) < std::llabs(init_state.t_ns - dframe.t_ns)) {
        init_state = s;
        has_init_state = true;
      }
    }
  }

  std::vector<Row> rows;
  std::unordered_map<std::uint64_t, Pose3> smoothed;  // keyframe -> last estimate in the window
  datasets::ImuSample raw;
  bool imu_done = false;
  bool have_raw = false;
  std::int64_t last_imu_t = 0;
  bool started = false;
  StereoFrame frame;
  bool pending_first = true;
  std::uint64_t frames_read = 0;
  int refused_imu = 0;
  constexpr int kMaxImuWarnings = 5;
  const bool progress = options.progress && isatty(fileno(stderr)) != 0;
  for (;;) {
    if (!pending_first) {
      Expected<bool> got = tracks.value().next(&dframe);
      if (!got.isOk()) return got.status();
      if (!*got) break;
    }
    pending_first = false;
    ++frames_read;
    if (!started) {
      Status st;
      if (has_init_state && !options.static_init) {
        const datasets::GroundTruthState& g = init_state;
        st = backend.initialize(g.t_ns, NavState(g.T_w_b, g.v_w), ImuBias(g.bias_acc, g.bias_gyro));
      } else {
        st = backend.initializeStatic();
      }
      if (!st.isOk()) return st;
      started = true;
    }
    // The IMU up to (and including) the first sample at or after the frame.
    while (!imu_done && !(have_raw && last_imu_t >= dframe.t_ns)) {
      Expected<bool> got_imu = imu_reader.value().next(&raw);
      if (!got_imu.isOk()) return got_imu.status();
      if (!*got_imu) {
        imu_done = true;
        break;
      }
      have_raw = true;
      last_imu_t = raw.t_ns;
      ImuSample s;
      s.t_ns = raw.t_ns;
      s.acc = raw.acc;
      s.gyro = raw.gyro;
      const Status st = backend.addImu(s);
      if (st.code() == StatusCode::kInvalidArgument) {
        // A corrupt sample: the run goes on without it.
        if (++refused_imu <= kMaxImuWarnings) {
          std::fprintf(stderr, "canopy replay: %s: sample skipped: %s\n",
                       imu_reader.value().path().c_str(), st.message().c_str());
        }
      } else if (!st.isOk()) {
        return st;
      }
    }
    frame.t_ns = dframe.t_ns;
    frame.observations.clear();
    for (const datasets::StereoObservation& o : dframe.observations) {
      frame.observations.push_back(
          {o.track_id, o.u_left, o.v_left, o.hasRight() ? o.u_right : std::nan("")});
    }
    if (options.nees_every_n > 0 && !gt.empty() &&
        backend.numKeyframes() % static_cast<std::uint64_t>(options.nees_every_n) == 0) {
      backend.requestCovariance();
    }
    const Clock::time_point t0 = Clock::now();
    Status st = backend.addFrame(frame);
    const double latency = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!st.isOk() && st.code() != StatusCode::kFailedPrecondition) return st;
    KeyframeOutput out;
    while (backend.popOutput(&out)) {
      Row row;
      row.latency_s = latency;
      if (out.covariance && !gt.empty()) {
        const Pose3& T_gt = gt.T_w_b[nearestIndex(gt, out.t_ns)];
        const Eigen::Matrix<double, 6, 1> e = T_gt.boxminus(out.T_w_b);
        const Eigen::Matrix<double, 6, 6> P = out.covariance->topLeftCorner<6, 6>();
        row.nees = e.dot(P.ldlt().solve(e));
      }
      row.out = std::move(out);
      rows.push_back(std::move(row));
      recordOldest(backend, &smoothed);
    }
    if (progress && frames_read % 20 == 0) {
      std::fprintf(stderr, "\r  replay: %llu frames, %zu keyframes, %.1f s of data",
                   static_cast<unsigned long long>(frames_read), rows.size(),
                   rows.empty()
                       ? 0.0
                       : static_cast<double>(rows.back().out.t_ns - rows.front().out.t_ns) * 1e-9);
    }
  }
  if (progress) std::fprintf(stderr, "\n");

  // Keyframes still in the window: their final estimate.
  for (const auto& [key, t] : backend.smoother().timestamps()) {
    Pose3 T;
    if (key.chr() == 'x' && backend.smoother().calculateEstimate(key, &T).isOk()) {
      smoothed[key.index()] = T;
    }
  }
  eval::Trajectory smoothed_estimate;

  ReplaySummary sum;
  sum.refused_imu_samples = refused_imu;
  std::vector<double> lat, pre, trk, upd, outp, rel, ord, eli, bsub, mar;
  eval::Trajectory estimate;
  double nees_sum = 0.0;
  for (const Row& r : rows) {
    const KeyframeOutput& o = r.out;
    if (o.keyframe_status == KeyframeStatus::kFailed) {
      ++sum.failed_keyframes;
      continue;
    }
    ++sum.keyframes;
    sum.zero_motion_keyframes += o.keyframe_status == KeyframeStatus::kZeroMotion ? 1 : 0;
    sum.imu_only_keyframes += o.keyframe_status == KeyframeStatus::kImuOnly ? 1 : 0;
    sum.recovered_keyframes += o.keyframe_status == KeyframeStatus::kRecovered ? 1 : 0;
    lat.push_back(r.latency_s * 1e3);
    pre.push_back(o.stats.seconds_preintegrate * 1e3);
    trk.push_back(o.stats.seconds_tracks * 1e3);
    upd.push_back(o.stats.seconds_update * 1e3);
    outp.push_back(o.stats.seconds_output * 1e3);
    rel.push_back(o.stats.seconds_isam2_relinearize * 1e3);
    ord.push_back(o.stats.seconds_isam2_ordering * 1e3);
    eli.push_back(o.stats.seconds_isam2_eliminate * 1e3);
    bsub.push_back(o.stats.seconds_isam2_backsubstitute * 1e3);
    mar.push_back(o.stats.seconds_marginalize * 1e3);
    sum.mean_smart_factors += o.stats.smart_factors;
    sum.mean_landmarks += o.stats.landmarks;
    sum.mean_factors += o.stats.factors;
    if (r.nees >= 0.0) {
      nees_sum += r.nees;
      ++sum.nees_samples;
    }
    if (estimate.empty() || o.t_ns > estimate.t_ns.back()) {
      estimate.add(o.t_ns, o.T_w_b);
      auto it = smoothed.find(o.index);
      smoothed_estimate.add(o.t_ns, it != smoothed.end() ? it->second : o.T_w_b);
    }
  }
  if (sum.keyframes == 0) {
    return Status(StatusCode::kFailedPrecondition,
                  "replay of " + options.dataset + ": no keyframe was processed");
  }
  const double n = sum.keyframes;
  sum.mean_smart_factors /= n;
  sum.mean_landmarks /= n;
  sum.mean_factors /= n;
  sum.nees_mean = sum.nees_samples > 0 ? nees_sum / sum.nees_samples : 0.0;
  sum.latency_ms_p50 = percentile(lat, 0.5);
  sum.latency_ms_p95 = percentile(lat, 0.95);
  sum.latency_ms_p99 = percentile(lat, 0.99);
  sum.latency_ms_max = percentile(lat, 1.0);
  for (double l : lat) sum.latency_ms_mean += l / n;
  sum.preintegrate_ms_p50 = percentile(pre, 0.5);
  sum.tracks_ms_p50 = percentile(trk, 0.5);
  sum.update_ms_p50 = percentile(upd, 0.5);
  sum.output_ms_p50 = percentile(outp, 0.5);
  sum.isam2_relinearize_ms_p50 = percentile(rel, 0.5);
  sum.isam2_ordering_ms_p50 = percentile(ord, 0.5);
  sum.isam2_eliminate_ms_p50 = percentile(eli, 0.5);
  sum.isam2_backsubstitute_ms_p50 = percentile(bsub, 0.5);
  sum.marginalize_ms_p50 = percentile(mar, 0.5);
  sum.sequence_s = static_cast<double>(estimate.t_ns.back() - estimate.t_ns.front()) * 1e-9;

  // Batch refinement of the same factors.
  eval::Trajectory batch_estimate;
  if (options.batch) {
    FactorGraph graph;
    Values values;
    CANOPY_RETURN_IF_ERROR(backend.buildBatchProblem(&graph, &values));
    BatchOptions bo;
    const BatchSummary bs = optimizeBatch(graph, bo, &values);
    if (!bs.status.isOk()) return wrap(bs.status, "batch solve");
    sum.has_batch = true;
    sum.batch_seconds = bs.seconds;
    sum.batch_iterations = bs.iterations;
    for (const Row& r : rows) {
      if (r.out.keyframe_status == KeyframeStatus::kFailed) continue;
      const Pose3* T = values.find<Pose3>(X(r.out.index));
      if (T == nullptr) continue;
      if (batch_estimate.empty() || r.out.t_ns > batch_estimate.t_ns.back()) {
        batch_estimate.add(r.out.t_ns, *T);
      }
    }
  }

  // Evaluation against the ground truth.
  eval::Trajectory truth;
  if (!options.groundtruth.empty()) {
    Expected<eval::Trajectory> read = eval::readTrajectory(options.groundtruth);
    if (!read.isOk()) return read.status();
    truth = std::move(read).value();
  } else {
    truth = std::move(gt);
  }
  eval::EvaluationResult ev, ev_batch;
  if (!truth.empty()) {
    Expected<eval::EvaluationResult> e = eval::evaluateTrajectory(truth, estimate);
    if (!e.isOk()) return e.status();
    ev = std::move(e).value();
    sum.has_groundtruth = true;
    sum.ate_rmse_m = ev.ate.translation.rmse;
    sum.rot_rmse_deg = ev.ate.rotation.rmse;
    double tp = 0.0, rd = 0.0;
    int segs = 0;
    for (const eval::RpeSegment& s : ev.rpe) {
      if (s.pairs == 0) continue;
      tp += s.translation_percent.mean;
      rd += s.rotation.mean / s.length_m;
      ++segs;
    }
    sum.rpe_trans_mean_pct = segs > 0 ? tp / segs : 0.0;
    sum.rpe_rot_mean_deg_per_m = segs > 0 ? rd / segs : 0.0;
    Expected<eval::EvaluationResult> es = eval::evaluateTrajectory(truth, smoothed_estimate);
    if (!es.isOk()) return es.status();
    sum.smoothed_ate_rmse_m = es->ate.translation.rmse;
    if (options.batch) {
      Expected<eval::EvaluationResult> eb = eval::evaluateTrajectory(truth, batch_estimate);
      if (!eb.isOk()) return eb.status();
      ev_batch = std::move(eb).value();
      sum.batch_ate_rmse_m = ev_batch.ate.translation.rmse;
      sum.batch_rot_rmse_deg = ev_batch.ate.rotation.rmse;
    }
  }
  sum.peak_rss_mb = peakRssMb();
  sum.start_rss_mb = start_rss_mb;
  sum.wall_s = std::chrono::duration<double>(Clock::now() - t_start).count();

  std::ostringstream js;
  js.precision(6);
  js << "{\"dataset\": \"" << options.dataset << "\", \"mode\": \""
     << (options.batch ? "batch" : "fixed-lag") << "\", \"keyframes\": " << sum.keyframes
     << ", \"failed_keyframes\": " << sum.failed_keyframes
     << ", \"refused_imu_samples\": " << sum.refused_imu_samples
     << ", \"zero_motion_keyframes\": " << sum.zero_motion_keyframes
     << ", \"imu_only_keyframes\": " << sum.imu_only_keyframes
     << ", \"recovered_keyframes\": " << sum.recovered_keyframes
     << ", \"sequence_s\": " << sum.sequence_s << ", \"latency_ms_p50\": " << sum.latency_ms_p50
     << ", \"latency_ms_p95\": " << sum.latency_ms_p95
     << ", \"latency_ms_p99\": " << sum.latency_ms_p99
     << ", \"latency_ms_max\": " << sum.latency_ms_max
     << ", \"latency_ms_mean\": " << sum.latency_ms_mean << ", \"phase_ms_p50\": {"
     << "\"preintegrate\": " << sum.preintegrate_ms_p50 << ", \"tracks\": " << sum.tracks_ms_p50
     << ", \"update\": " << sum.update_ms_p50
     << ", \"isam2_relinearize\": " << sum.isam2_relinearize_ms_p50
     << ", \"isam2_ordering\": " << sum.isam2_ordering_ms_p50
     << ", \"isam2_eliminate\": " << sum.isam2_eliminate_ms_p50
     << ", \"isam2_backsubstitute\": " << sum.isam2_backsubstitute_ms_p50
     << ", \"marginalize\": " << sum.marginalize_ms_p50 << ", \"output\": " << sum.output_ms_p50
     << "}, \"mean_smart_factors\": " << sum.mean_smart_factors
     << ", \"mean_landmarks\": " << sum.mean_landmarks << ", \"mean_factors\": " << sum.mean_factors
     << ", \"peak_rss_mb\": " << sum.peak_rss_mb << ", \"start_rss_mb\": " << sum.start_rss_mb
     << ", \"wall_s\": " << sum.wall_s;
  if (sum.has_groundtruth) {
    js << ", \"align\": \"posyaw\", \"ate_rmse_m\": " << sum.ate_rmse_m
       << ", \"rot_rmse_deg\": " << sum.rot_rmse_deg
       << ", \"smoothed_ate_rmse_m\": " << sum.smoothed_ate_rmse_m
       << ", \"rpe_trans_mean_pct\": " << sum.rpe_trans_mean_pct
       << ", \"rpe_rot_mean_deg_per_m\": " << sum.rpe_rot_mean_deg_per_m;
  }
  if (sum.nees_samples > 0) {
    js << ", \"pose_nees_mean\": " << sum.nees_mean << ", \"nees_samples\": " << sum.nees_samples;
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
  sum.json = js.str();

  if (!options.out_dir.empty()) {
    const std::string& dir = options.out_dir;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) return Status(StatusCode::kIoError, "cannot create " + dir + ": " + ec.message());
    CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(estimate, dir + "/trajectory.csv",
                                                 eval::TrajectoryFormat::kEurocCsv));
    CANOPY_RETURN_IF_ERROR(
        eval::writeTrajectory(estimate, dir + "/trajectory.tum", eval::TrajectoryFormat::kTum));
    CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(
        smoothed_estimate, dir + "/trajectory_smoothed.tum", eval::TrajectoryFormat::kTum));
    std::ostringstream kf;
    writeKeyframesCsv(rows, kf);
    CANOPY_RETURN_IF_ERROR(writeText(dir + "/keyframes.csv", kf.str()));
    CANOPY_RETURN_IF_ERROR(writeText(dir + "/summary.json", sum.json + "\n"));
    eval::ReportContext ctx;
    ctx.estimate_path = dir + "/trajectory.csv";
    if (sum.has_groundtruth) CANOPY_RETURN_IF_ERROR(eval::writeReport(ev, ctx, dir + "/eval"));
    if (sum.has_batch) {
      CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(batch_estimate, dir + "/trajectory_batch.csv",
                                                   eval::TrajectoryFormat::kEurocCsv));
      CANOPY_RETURN_IF_ERROR(eval::writeTrajectory(batch_estimate, dir + "/trajectory_batch.tum",
                                                   eval::TrajectoryFormat::kTum));
      if (sum.has_groundtruth) {
        ctx.estimate_path = dir + "/trajectory_batch.csv";
        CANOPY_RETURN_IF_ERROR(eval::writeReport(ev_batch, ctx, dir + "/eval_batch"));
      }
    }
  }
  return sum;
}

}  // namespace canopy::vio
