#include "vio/frontend/euroc_tracking.h"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <system_error>
#include <utility>

#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/euroc_writer.h"
#include "datasets/euroc/sensor_yaml.h"

namespace canopy::frontend {
namespace {

Expected<std::vector<datasets::ImageEntry>> readImageList(const datasets::EurocSequence& seq,
                                                          int camera) {
  Expected<datasets::ImageListReader> reader = seq.openImages(camera);
  if (!reader.isOk()) return reader.status();
  datasets::ImageListReader r = std::move(reader).value();
  std::vector<datasets::ImageEntry> entries;
  datasets::ImageEntry e;
  for (;;) {
    Expected<bool> got = r.next(&e);
    if (!got.isOk()) return got.status();
    if (!*got) break;
    entries.push_back(e);
  }
  return entries;
}

// The image, or a message saying why there is none.
cv::Mat loadImage(const datasets::ImageEntry& e, const char* camera, std::string* why) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(e.path, ec)) {
    *why = std::string(camera) + " image " + e.path + " (t " + std::to_string(e.t_ns) +
           " ns) is missing";
    return cv::Mat();
  }
  cv::Mat image = cv::imread(e.path, cv::IMREAD_GRAYSCALE);
  if (image.empty()) {
    *why = std::string(camera) + " image " + e.path + " (t " + std::to_string(e.t_ns) +
           " ns) cannot be decoded";
  }
  return image;
}

}  // namespace

Expected<TrackingRunSummary> runEurocTracking(const std::string& dataset,
                                              const TrackingRunOptions& options,
                                              const ProgressCallback& progress) {
  Expected<datasets::EurocSequence> seq_or = datasets::EurocSequence::open(dataset);
  if (!seq_or.isOk()) return seq_or.status();
  const datasets::EurocSequence& seq = *seq_or;
  if (!options.output_dir.empty()) {
    CANOPY_RETURN_IF_ERROR(seq.checkOutputOutsideInputs(
        options.output_dir, {"cam0", "cam1", "imu0", "state_groundtruth_estimate0"}, "--output"));
  }
  Expected<datasets::CameraSensorInfo> cam0 = seq.cameraInfo(0);
  if (!cam0.isOk()) return cam0.status();
  Expected<datasets::CameraSensorInfo> cam1 = seq.cameraInfo(1);
  if (!cam1.isOk()) return cam1.status();
  Expected<StereoFrontend> fe_or = StereoFrontend::create(*cam0, *cam1, options.frontend);
  if (!fe_or.isOk()) return fe_or.status();
  StereoFrontend fe = std::move(fe_or).value();

  Expected<std::vector<datasets::ImageEntry>> left_list = readImageList(seq, 0);
  if (!left_list.isOk()) return left_list.status();
  Expected<std::vector<datasets::ImageEntry>> right_list = readImageList(seq, 1);
  if (!right_list.isOk()) return right_list.status();

  TrackingRunSummary summary;
  summary.output_dir = options.output_dir.empty() ? seq.sensorDir("tracks0") : options.output_dir;
  const std::string csv_path = summary.output_dir + "/data.csv";
  CANOPY_RETURN_IF_ERROR(
      datasets::writeStereoTracksYaml(fe.tracksCalibration(), summary.output_dir + "/sensor.yaml"));
  Expected<datasets::TracksCsvWriter> writer_or = datasets::TracksCsvWriter::create(csv_path);
  if (!writer_or.isOk()) return writer_or.status();
  datasets::TracksCsvWriter writer = std::move(writer_or).value();

  const std::vector<datasets::ImageEntry>& lefts = *left_list;
  const std::vector<datasets::ImageEntry>& rights = *right_list;
  const int total = options.max_frames < 0
                        ? static_cast<int>(lefts.size())
                        : std::min(options.max_frames, static_cast<int>(lefts.size()));
  summary.cam0_entries = static_cast<int>(lefts.size());
  std::vector<bool> right_used(rights.size(), false);
  std::size_t j = 0;  // first cam1 entry not before the current cam0 time - tolerance
  datasets::StereoFrame frame;
  std::string why;
  for (int i = 0; i < total; ++i) {
    const datasets::ImageEntry& l = lefts[static_cast<std::size_t>(i)];
    while (j < rights.size() && rights[j].t_ns < l.t_ns - options.pairing_tolerance_ns) ++j;
    const datasets::ImageEntry* r = nullptr;
    if (j < rights.size() && rights[j].t_ns <= l.t_ns + options.pairing_tolerance_ns) {
      r = &rights[j];
      right_used[j] = true;
    }

    cv::Mat left = loadImage(l, "cam0", &why);
    if (left.empty()) {
      summary.warnings.push_back(why + ": frame skipped");
      ++summary.skipped_frames;
      if (progress) progress(i + 1, total);
      continue;
    }
    cv::Mat right;
    if (r == nullptr) {
      summary.warnings.push_back(
          "cam0 image at t " + std::to_string(l.t_ns) + " ns has no cam1 image within " +
          std::to_string(options.pairing_tolerance_ns) + " ns: frame tracked without stereo");
    } else {
      right = loadImage(*r, "cam1", &why);
      if (right.empty()) summary.warnings.push_back(why + ": frame tracked without stereo");
    }
    Status st = fe.process(l.t_ns, left, right, &frame);
    if (!st.isOk() && !right.empty()) {
      // A right image of the wrong size: retry mono (process() left the state unchanged).
      summary.warnings.push_back(st.message() + " (" + r->path + "): frame tracked without stereo");
      right.release();
      st = fe.process(l.t_ns, left, right, &frame);
    }
    if (!st.isOk()) {
      summary.warnings.push_back(st.message() + " (" + l.path + "): frame skipped");
      ++summary.skipped_frames;
      if (progress) progress(i + 1, total);
      continue;
    }
    CANOPY_RETURN_IF_ERROR(writer.writeFrame(frame));
    ++summary.frames_written;
    ++(right.empty() ? summary.mono_frames : summary.stereo_frames);
    summary.observations += static_cast<std::int64_t>(frame.observations.size());
    for (const datasets::StereoObservation& o : frame.observations) {
      if (o.hasRight()) ++summary.stereo_observations;
    }
    const FrontendTimings& t = fe.timings();
    summary.mean_timings.rectify_ms += t.rectify_ms;
    summary.mean_timings.track_ms += t.track_ms;
    summary.mean_timings.detect_ms += t.detect_ms;
    summary.mean_timings.stereo_ms += t.stereo_ms;
    summary.mean_timings.total_ms += t.total_ms;
    if (progress) progress(i + 1, total);
  }
  CANOPY_RETURN_IF_ERROR(writer.close());

  if (options.max_frames < 0) {
    for (std::size_t k = 0; k < rights.size(); ++k) {
      if (right_used[k]) continue;
      ++summary.cam1_unpaired;
      summary.warnings.push_back("cam1 image at t " + std::to_string(rights[k].t_ns) +
                                 " ns has no cam0 image: ignored");
    }
  }
  summary.tracks = fe.tracker().nextId();
  if (summary.frames_written > 0) {
    const double n = summary.frames_written;
    summary.mean_timings.rectify_ms /= n;
    summary.mean_timings.track_ms /= n;
    summary.mean_timings.detect_ms /= n;
    summary.mean_timings.stereo_ms /= n;
    summary.mean_timings.total_ms /= n;
  }
  return summary;
}

}  // namespace canopy::frontend
