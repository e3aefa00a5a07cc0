// canopy_bench_frontend: milliseconds per stereo frame of the OpenCV front end on the real
// 752x480 V1_01 clip (kimera_micro_euroc, 95 pairs): rectification, tracking (pyramid, KLT,
// forward-backward, RANSAC), detection (over all frames, and over the frames where it ran) and
// stereo matching. Images are decoded before timing.
// The clip is run `rounds` times (argv[1], default 5) with a fresh front end, with argv[2]
// OpenCV threads (default 1); one JSON object per line: per stage the median, mean and 90th
// percentile over all frames, then the tracking counts of the last round.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/common/parse_number.h"
#include "datasets/euroc/euroc_reader.h"
#include "vio/frontend/frontend.h"

namespace {

using namespace canopy;

struct Stage {
  const char* name;
  std::vector<double> ms;
};

void printStage(const Stage& s) {
  std::vector<double> v = s.ms;
  std::sort(v.begin(), v.end());
  double mean = 0.0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  std::printf(
      "{\"bench\": \"frontend\", \"stage\": \"%s\", \"frames\": %zu, \"median_ms\": %.3f, "
      "\"mean_ms\": %.3f, \"p90_ms\": %.3f}\n",
      s.name, v.size(), v[v.size() / 2], mean, v[v.size() * 9 / 10]);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string root = std::string(CANOPY_DATA_DIR) + "/kimera_micro_euroc";
  if (argc > 3) {
    std::fprintf(stderr, "usage: %s [ROUNDS] [THREADS]\n", argv[0]);
    return 2;
  }
  const Expected<std::int64_t> rounds =
      argc > 1 ? parseInteger(argv[1], "ROUNDS", 1, 10000) : Expected<std::int64_t>(5);
  // One OpenCV thread (as canopy_track by default): on a 2-core machine shared with the back
  // end, OpenCV's thread pool costs more than it gains on 752x480 images.
  const Expected<std::int64_t> threads =
      argc > 2 ? parseInteger(argv[2], "THREADS", 0, 256) : Expected<std::int64_t>(1);
  for (const Expected<std::int64_t>* n : {&rounds, &threads}) {
    if (!n->isOk()) {
      std::fprintf(stderr, "%s\n", n->status().message().c_str());
      return 2;
    }
  }
  cv::setNumThreads(static_cast<int>(*threads));
  Expected<datasets::EurocSequence> seq = datasets::EurocSequence::open(root);
  if (!seq.isOk()) {
    std::printf("{\"bench\": \"frontend\", \"skipped\": \"%s\"}\n",
                seq.status().toString().c_str());
    return 0;
  }
  Expected<datasets::CameraSensorInfo> cam0 = seq->cameraInfo(0), cam1 = seq->cameraInfo(1);
  Expected<datasets::ImageListReader> list0 = seq->openImages(0), list1 = seq->openImages(1);
  if (!cam0.isOk() || !cam1.isOk() || !list0.isOk() || !list1.isOk()) {
    std::printf("{\"bench\": \"frontend\", \"skipped\": \"cannot read the clip's calibration\"}\n");
    return 1;
  }
  datasets::ImageListReader r0 = std::move(list0).value(), r1 = std::move(list1).value();
  std::vector<std::int64_t> stamps;
  std::vector<cv::Mat> lefts, rights;
  datasets::ImageEntry e0, e1;
  while (r0.next(&e0).value() && r1.next(&e1).value()) {
    cv::Mat l = cv::imread(e0.path, cv::IMREAD_GRAYSCALE);
    cv::Mat r = cv::imread(e1.path, cv::IMREAD_GRAYSCALE);
    if (l.empty() || r.empty() || e0.t_ns != e1.t_ns) break;
    stamps.push_back(e0.t_ns);
    lefts.push_back(l);
    rights.push_back(r);
  }
  Stage rectify{"rectify", {}}, track{"track", {}}, detect{"detect", {}}, stereo{"stereo", {}},
      total{"total", {}}, detect_run{"detect_when_run", {}};
  long long features = 0, matched = 0, lost_klt = 0, lost_fb = 0, lost_ransac = 0, s_klt = 0,
            s_fb = 0, s_row = 0, s_disp = 0;
  std::int64_t tracks = 0;
  for (int round = 0; round < *rounds; ++round) {
    Expected<frontend::StereoFrontend> fe_or = frontend::StereoFrontend::create(*cam0, *cam1);
    if (!fe_or.isOk()) return 1;
    frontend::StereoFrontend fe = std::move(fe_or).value();
    datasets::StereoFrame frame;
    const bool last = round == *rounds - 1;
    for (std::size_t i = 0; i < stamps.size(); ++i) {
      if (!fe.process(stamps[i], lefts[i], rights[i], &frame).isOk()) return 1;
      const frontend::FrontendTimings& t = fe.timings();
      rectify.ms.push_back(t.rectify_ms);
      track.ms.push_back(t.track_ms);
      detect.ms.push_back(t.detect_ms);
      stereo.ms.push_back(t.stereo_ms);
      total.ms.push_back(t.total_ms);
      if (fe.tracker().stats().detection_run) detect_run.ms.push_back(t.detect_ms);
      if (!last) continue;
      const frontend::TrackerStats& ts = fe.tracker().stats();
      const frontend::StereoMatchStats& ms = fe.matcher().stats();
      features += static_cast<long long>(frame.observations.size());
      matched += ms.matched;
      lost_klt += ts.lost_klt;
      lost_fb += ts.lost_fb;
      lost_ransac += ts.lost_ransac;
      s_klt += ms.lost_klt;
      s_fb += ms.lost_fb;
      s_row += ms.lost_row;
      s_disp += ms.lost_disparity;
    }
    tracks = fe.tracker().nextId();
  }
  for (const Stage* s : {&rectify, &track, &detect, &detect_run, &stereo, &total}) printStage(*s);
  const double n = static_cast<double>(stamps.size());
  std::printf(
      "{\"bench\": \"frontend\", \"stage\": \"counts\", \"frames\": %zu, \"cv_threads\": %d, "
      "\"features_per_frame\": %.1f, \"stereo_matched_per_frame\": %.1f, \"tracks\": %lld, "
      "\"lost_klt\": %lld, \"lost_fb\": %lld, \"lost_ransac\": %lld, \"stereo_lost_klt\": %lld, "
      "\"stereo_lost_fb\": %lld, \"stereo_lost_row\": %lld, \"stereo_lost_disparity\": %lld}\n",
      stamps.size(), cv::getNumThreads(), static_cast<double>(features) / n,
      static_cast<double>(matched) / n, static_cast<long long>(tracks), lost_klt, lost_fb,
      lost_ransac, s_klt, s_fb, s_row, s_disp);
  return 0;
}
