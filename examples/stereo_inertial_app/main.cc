// stereo_inertial_app: what a front-end author writes to run Canopy on a live stereo-inertial
// rig, shown on a recorded EuRoC folder (the real clip ../shared/data/kimera_micro_euroc/).
//
//   stereo_inertial_app DATASET_DIR [--config BACKEND.yaml] [--init STATE_CSV]
//
// The whole API in one loop, as a driver's callbacks would call it:
//   - calibration: EuRoC's sensor.yaml files (datasets/euroc/) -> the front end's rectified
//     stereo camera and the back end's IMU model;
//   - the OpenCV stereo front end (canopy::frontend) turns each image pair into tracked,
//     stereo-matched features, on the caller's thread;
//   - vio::Pipeline runs the back end on its own thread: addImu() / addFrame() only queue and
//     return (call them from the IMU and camera callbacks); keyframe outputs arrive through a
//     callback on the worker thread;
//   - predict(t) gives the IMU-rate state (pose, velocity, biases) for control, between the
//     keyframes, on the caller's thread.
// The sensors are replayed as fast as the front end runs. The back end starts from a known
// state (--init: a EuRoC state csv, e.g. ../shared/data/openvins_euroc_mav/V1_01_easy.csv for
// the clip, whose MAV is never still for the static start) or else initializes itself at the
// first still second of IMU (initializeStatic).
#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "datasets/euroc/euroc_reader.h"
#include "vio/backend/backend.h"
#include "vio/backend/pipeline.h"
#include "vio/frontend/frontend.h"

namespace {

using namespace canopy;

int fail(const Status& st) {
  std::fprintf(stderr, "stereo_inertial_app: %s\n", st.toString().c_str());
  return 1;
}

// The IMU model from EuRoC's imu0/sensor.yaml (datasheet noise densities and random walks).
vio::ImuParams imuModel(const datasets::ImuSensorInfo& info) {
  vio::ImuParams imu;
  imu.gyro_noise_density = info.gyro_noise_density;
  imu.accel_noise_density = info.acc_noise_density;
  imu.gyro_random_walk = info.gyro_random_walk;
  imu.accel_random_walk = info.acc_random_walk;
  imu.T_b_s = info.T_b_s;
  imu.rate_hz = info.rate_hz;
  return imu;
}

// The back end's stereo camera: the front end's rectified pair.
Expected<StereoCamera> rectifiedCamera(const frontend::StereoFrontend& fe) {
  const datasets::StereoTracksCalibration c = fe.tracksCalibration();
  Expected<StereoCalibration> made =
      StereoCalibration::create(c.fx, c.fy, 0.0, c.cx, c.cy, c.baseline);
  if (!made.isOk()) return made.status();
  StereoCalibration K = *made;
  K.width = c.width;  // observations outside the image are refused
  K.height = c.height;
  return StereoCamera(K, c.T_b_c);
}

// The front end's tracks in the back end's frame type (NaN right pixel: mono observation).
void toBackendFrame(const datasets::StereoFrame& in, vio::StereoFrame* out) {
  out->t_ns = in.t_ns;
  out->observations.clear();
  for (const datasets::StereoObservation& o : in.observations) {
    out->observations.push_back({o.track_id, o.u_left, o.v_left, o.u_right});
  }
}

// One row of lookahead on a streaming csv reader (ImuCsvReader, ImageListReader).
template <typename Reader, typename Item>
struct Stream {
  Reader* reader;
  Item item{};
  bool has = false;   // `item` holds the next row
  bool ended = false;
  Status peek() {     // reads the next row unless one is held or the file ended
    if (has || ended) return Status::ok();
    Expected<bool> got = reader->next(&item);
    if (!got.isOk()) return got.status();
    has = *got;
    ended = !*got;
    return Status::ok();
  }
};

// The back end starts from the first row of a state csv (pose, velocity, biases) at or after
// t_ns: how a rig with an external reference (motion capture, a known start pad) starts.
Status initializeFrom(const std::string& state_csv, std::int64_t t_ns, vio::Backend* backend) {
  Expected<datasets::GroundTruthCsvReader> csv = datasets::GroundTruthCsvReader::open(state_csv);
  if (!csv.isOk()) return csv.status();
  datasets::GroundTruthState g;
  for (;;) {
    Expected<bool> got = csv.value().next(&g);
    if (!got.isOk()) return got.status();
    if (!*got) return Status(StatusCode::kNotFound, state_csv + ": no state at or after the first image");
    if (g.t_ns >= t_ns) break;
  }
  return backend->initialize(g.t_ns, NavState(g.T_w_b, g.v_w), ImuBias(g.bias_acc, g.bias_gyro));
}

struct Options {
  std::string dataset, config, init;
};

Expected<Options> parseArgs(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if ((arg == "--config" || arg == "--init") && i + 1 < argc) {
      (arg == "--config" ? o.config : o.init) = argv[++i];
    } else if (arg.rfind("--", 0) != 0 && o.dataset.empty()) {
      o.dataset = arg;
    } else {
      return Status(StatusCode::kInvalidArgument, "unexpected argument '" + arg + "'");
    }
  }
  if (o.dataset.empty()) return Status(StatusCode::kInvalidArgument, "no DATASET_DIR");
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Expected<Options> opt = parseArgs(argc, argv);
  if (!opt.isOk()) {
    std::fprintf(stderr, "stereo_inertial_app: %s\nusage: %s DATASET_DIR [--config BACKEND.yaml] "
                 "[--init STATE_CSV]\n", opt.status().message().c_str(), argv[0]);
    return 2;
  }
  Expected<datasets::EurocSequence> seq = datasets::EurocSequence::open(opt->dataset);
  if (!seq.isOk()) return fail(seq.status());

  // 1. Calibration -> front end and back end.
  Expected<datasets::CameraSensorInfo> cam0 = seq->cameraInfo(0), cam1 = seq->cameraInfo(1);
  Expected<datasets::ImuSensorInfo> imu_info = seq->imuInfo();
  if (!cam0.isOk()) return fail(cam0.status());
  if (!cam1.isOk()) return fail(cam1.status());
  if (!imu_info.isOk()) return fail(imu_info.status());
  Expected<frontend::StereoFrontend> created = frontend::StereoFrontend::create(*cam0, *cam1);
  if (!created.isOk()) return fail(created.status());
  frontend::StereoFrontend& fe = created.value();
  Expected<StereoCamera> camera = rectifiedCamera(fe);
  if (!camera.isOk()) return fail(camera.status());
  Expected<vio::BackendParams> params = opt->config.empty()
                                             ? Expected<vio::BackendParams>(vio::BackendParams())
                                             : vio::loadBackendParams(opt->config);
  if (!params.isOk()) return fail(params.status());
  Expected<std::unique_ptr<vio::Backend>> backend =
      vio::Backend::create(*params, imuModel(*imu_info), *camera);
  if (!backend.isOk()) return fail(backend.status());

  // 2. The sensor streams (EuRoC's csv files here; a driver's callbacks on a rig).
  Expected<datasets::ImuCsvReader> imu_csv = seq->openImu();
  Expected<datasets::ImageListReader> cam0_csv = seq->openImages(0), cam1_csv = seq->openImages(1);
  if (!imu_csv.isOk()) return fail(imu_csv.status());
  if (!cam0_csv.isOk()) return fail(cam0_csv.status());
  if (!cam1_csv.isOk()) return fail(cam1_csv.status());
  Stream<datasets::ImuCsvReader, datasets::ImuSample> imu{&imu_csv.value()};
  Stream<datasets::ImageListReader, datasets::ImageEntry> left{&cam0_csv.value()},
      right{&cam1_csv.value()};
  if (const Status st = left.peek(); !st.isOk()) return fail(st);
  if (!left.has) return fail(Status(StatusCode::kNotFound, left.reader->path() + ": no image"));

  // 3. The back end, initialized, on its own thread; each keyframe is reported from the worker.
  const Status init =
      opt->init.empty() ? backend.value()->initializeStatic()
                        : initializeFrom(opt->init, left.item.t_ns, backend.value().get());
  if (!init.isOk()) return fail(init);
  std::atomic<int> keyframes{0};
  vio::PipelineParams pp;
  pp.output_queue_capacity = 0;  // outputs through the callback only, no polling
  pp.on_output = [&keyframes](const vio::KeyframeOutput& kf) {
    ++keyframes;
    const Eigen::Vector3d& p = kf.T_w_b.translation();
    std::printf("keyframe %3llu  t %.3f s  p [%7.3f %7.3f %7.3f] m  |v| %.3f m/s  %s\n",
                static_cast<unsigned long long>(kf.index), kf.t_ns * 1e-9, p.x(), p.y(), p.z(),
                kf.v_w.norm(), kf.status.isOk() ? "ok" : kf.status.toString().c_str());
  };
  Expected<std::unique_ptr<vio::Pipeline>> pipeline =
      vio::Pipeline::create(std::move(backend.value()), pp);
  if (!pipeline.isOk()) return fail(pipeline.status());
  vio::Pipeline& vio = *pipeline.value();

  // 4. In time order: the IMU samples up to each image, then the image pair.
  datasets::StereoFrame tracked;
  vio::StereoFrame frame;
  int imu_rate_states = 0, frames = 0;
  while (left.has) {
    const datasets::ImageEntry l = left.item;
    // IMU callback: queue the sample; every 20th (10 Hz) print the IMU-rate state.
    for (;;) {
      if (const Status st = imu.peek(); !st.isOk()) return fail(st);
      if (!imu.has || imu.item.t_ns > l.t_ns) break;
      const datasets::ImuSample& s = imu.item;
      if (const Status st = vio.addImu({s.t_ns, s.acc, s.gyro}); !st.isOk()) return fail(st);
      const Expected<vio::ImuRateState> x = vio.predict(s.t_ns);
      if (x.isOk() && ++imu_rate_states % 20 == 0) {
        const Eigen::Vector3d& p = x->T_w_b.translation();
        std::printf("  imu-rate t %.3f s  p [%7.3f %7.3f %7.3f] m  (from keyframe %llu)\n",
                    s.t_ns * 1e-9, p.x(), p.y(), p.z(),
                    static_cast<unsigned long long>(x->keyframe_index));
      }
      imu.has = false;
    }
    // Camera callback: the right image of the same time stamp (EuRoC's cameras are
    // synchronized; without one the frame is tracked mono), tracked, then queued.
    for (;;) {
      if (const Status st = right.peek(); !st.isOk()) return fail(st);
      if (!right.has || right.item.t_ns >= l.t_ns) break;
      right.has = false;
    }
    const bool paired = right.has && right.item.t_ns == l.t_ns;
    const cv::Mat left_image = cv::imread(l.path, cv::IMREAD_GRAYSCALE);
    const cv::Mat right_image =
        paired ? cv::imread(right.item.path, cv::IMREAD_GRAYSCALE) : cv::Mat();
    left.has = false;
    if (const Status st = left.peek(); !st.isOk()) return fail(st);
    if (left_image.empty()) {
      std::fprintf(stderr, "stereo_inertial_app: %s: cannot read, frame skipped\n", l.path.c_str());
      continue;
    }
    if (const Status st = fe.process(l.t_ns, left_image, right_image, &tracked); !st.isOk()) {
      return fail(st);
    }
    toBackendFrame(tracked, &frame);
    if (const Status st = vio.addFrame(frame); !st.isOk()) return fail(st);
    ++frames;
  }

  // 5. End of the streams: the frames still queued are processed, then the worker is stopped.
  if (const Status st = vio.finish(); !st.isOk()) return fail(st);
  const vio::PipelineStats stats = vio.stats();
  vio.stop();
  std::printf("frames %d, keyframes %d, imu-rate states %d, frames dropped %llu, refused %llu\n",
              frames, keyframes.load(), imu_rate_states,
              static_cast<unsigned long long>(stats.frames_dropped_non_keyframe +
                                              stats.frames_dropped_oldest),
              static_cast<unsigned long long>(stats.frames_rejected));
  return keyframes.load() > 0 ? 0 : 1;
}
