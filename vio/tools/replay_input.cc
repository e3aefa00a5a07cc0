#include "vio/tools/replay_input.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <utility>

#include "vio/tools/subprocess.h"

namespace canopy::vio {
namespace {

constexpr const char* kTrackerName = "canopy_track";

// The tracker to run: `tracker` as given, or canopy_track found by findProgram. kNotFound with
// what to do instead.
Expected<std::string> locateTracker(const std::string& dataset, const std::string& tracker) {
  if (!tracker.empty()) return tracker;
  Expected<std::string> found = findProgram(kTrackerName);
  if (found.isOk()) return found;
  return Status(StatusCode::kNotFound,
                dataset +
                    " has cam0/cam1 images but no mav0/tracks0, and the stereo front end is "
                    "not available (" +
                    found.status().message() + "): run `" + kTrackerName + " --dataset " + dataset +
                    "` first (it writes mav0/tracks0)");
}

void convertFrame(const datasets::StereoFrame& in, StereoFrame* out) {
  out->t_ns = in.t_ns;
  out->observations.clear();
  out->observations.reserve(in.observations.size());
  for (const datasets::StereoObservation& o : in.observations) {
    out->observations.push_back(
        {o.track_id, o.u_left, o.v_left, o.hasRight() ? o.u_right : std::nan("")});
  }
}

}  // namespace

Expected<std::string> resolveTracksDir(const datasets::EurocSequence& seq,
                                       const std::string& dataset, const std::string& out_dir,
                                       const std::string& tracker) {
  if (seq.hasSensor("tracks0") || !seq.hasSensor("cam0") || !seq.hasSensor("cam1")) {
    return seq.sensorDir("tracks0");
  }
  if (out_dir.empty()) {
    return Status(StatusCode::kInvalidArgument,
                  dataset +
                      " has cam0/cam1 images but no mav0/tracks0: tracking them needs an "
                      "output folder (the tracks are written to <out>/tracks0)");
  }
  Expected<std::string> program = locateTracker(dataset, tracker);
  if (!program.isOk()) return program.status();
  const std::string tracks_dir = out_dir + "/tracks0";
  std::error_code ec;
  std::filesystem::create_directories(tracks_dir, ec);
  if (ec) return Status(StatusCode::kIoError, "cannot create " + tracks_dir + ": " + ec.message());
  const std::vector<std::string> argv = {*program, "--dataset", dataset, "--output", tracks_dir};
  std::fprintf(stderr, "%s: no tracks0, running the stereo front end first: %s\n", dataset.c_str(),
               commandLine(argv).c_str());
  const Status run = runProgram(argv);
  if (run.code() == StatusCode::kNotFound) {
    return Status(StatusCode::kNotFound,
                  run.message() + ": run `" + kTrackerName + " --dataset " + dataset + "` first");
  }
  if (!run.isOk()) return Status(run.code(), "stereo front end: " + run.message());
  return tracks_dir;
}

ReplayInput::ReplayInput(datasets::ImuCsvReader imu, datasets::TracksCsvReader tracks)
    : imu_path_(imu.path()),
      tracks_path_(tracks.path()),
      imu_reader_(std::move(imu)),
      tracks_reader_(std::move(tracks)) {}

Expected<ReplayInput> ReplayInput::open(const datasets::EurocSequence& seq,
                                        const std::string& tracks_dir, bool preload) {
  Expected<datasets::ImuCsvReader> imu = seq.openImu();
  if (!imu.isOk()) return imu.status();
  Expected<datasets::TracksCsvReader> tracks =
      datasets::TracksCsvReader::open(tracks_dir + "/data.csv");
  if (!tracks.isOk()) return tracks.status();
  ReplayInput input(std::move(imu).value(), std::move(tracks).value());
  if (preload) CANOPY_RETURN_IF_ERROR(input.preload());
  return input;
}

Status ReplayInput::preload() {
  ImuSample s;
  for (;;) {
    Expected<bool> got = readImu(&s);
    if (!got.isOk()) return got.status();
    if (!*got) break;
    imu_.push_back(s);
  }
  for (;;) {
    Expected<bool> got = readFrame();
    if (!got.isOk()) return got.status();
    if (!*got) break;
    frames_.push_back(frame_);
  }
  imu_reader_.reset();
  tracks_reader_.reset();
  preloaded_ = true;
  return Status::ok();
}

Expected<bool> ReplayInput::readImu(ImuSample* sample) {
  datasets::ImuSample raw;
  Expected<bool> got = imu_reader_->next(&raw);
  if (!got.isOk() || !*got) return got;
  sample->t_ns = raw.t_ns;
  sample->acc = raw.acc;
  sample->gyro = raw.gyro;
  return true;
}

Expected<bool> ReplayInput::readFrame() {
  Expected<bool> got = tracks_reader_->next(&file_frame_);
  if (!got.isOk() || !*got) return got;
  convertFrame(file_frame_, &frame_);
  return true;
}

Expected<bool> ReplayInput::nextImu(ImuSample* sample) {
  if (!preloaded_) return readImu(sample);
  if (next_imu_ == imu_.size()) return false;
  *sample = imu_[next_imu_++];
  return true;
}

Expected<const StereoFrame*> ReplayInput::nextFrame() {
  if (preloaded_) {
    if (next_frame_ == frames_.size()) return static_cast<const StereoFrame*>(nullptr);
    return &frames_[next_frame_++];
  }
  Expected<bool> got = readFrame();
  if (!got.isOk()) return got.status();
  return *got ? &frame_ : nullptr;
}

}  // namespace canopy::vio
