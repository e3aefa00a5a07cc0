// The front end on the real 4.7 s V1_01 clip (kimera_micro_euroc, 95 stereo pairs): the tracks it
// writes must agree with the ground-truth motion (openvins_euroc_mav/V1_01_easy.csv, stamped at
// the same image times), and bad input (missing / unreadable images, unpaired cam0/cam1
// timestamps, a sensor.yaml without a field) must give clear warnings or errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numeric>
#include <set>
#include <string>
#include <vector>

#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/sensor_yaml.h"
#include "smart_factors/stereo_camera.h"
#include "smart_factors/triangulation.h"
#include "tests/support/data_path.h"
#include "vio/frontend/euroc_tracking.h"

namespace canopy::frontend {
namespace {

namespace fs = std::filesystem;

const char* kClip = "kimera_micro_euroc";
const char* kGroundTruth = "openvins_euroc_mav/V1_01_easy.csv";

// A fresh folder under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() /
              ("canopy_frontend_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string str() const { return path_.string(); }

 private:
  fs::path path_;
};

std::vector<datasets::StereoFrame> readTracks(const std::string& path) {
  std::vector<datasets::StereoFrame> frames;
  Expected<datasets::TracksCsvReader> reader = datasets::TracksCsvReader::open(path);
  EXPECT_TRUE(reader.isOk()) << reader.status().toString();
  if (!reader.isOk()) return frames;
  datasets::TracksCsvReader r = std::move(reader).value();
  datasets::StereoFrame f;
  for (;;) {
    Expected<bool> got = r.next(&f);
    EXPECT_TRUE(got.isOk()) << got.status().toString();
    if (!got.isOk() || !*got) break;
    frames.push_back(f);
  }
  return frames;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

TEST(FrontendRealData, ClipTracksAgreeWithGroundTruthMotion) {
  CANOPY_SKIP_IF_NO_DATA(std::string(kClip) + "/mav0/cam0/data.csv");
  CANOPY_SKIP_IF_NO_DATA(kGroundTruth);
  TempDir out("clip");
  TrackingRunOptions options;
  options.output_dir = out.str() + "/tracks0";
  Expected<TrackingRunSummary> run = runEurocTracking(test::dataPath(kClip), options);
  ASSERT_TRUE(run.isOk()) << run.status().toString();
  EXPECT_EQ(run->cam0_entries, 95);
  EXPECT_EQ(run->frames_written, 95);
  EXPECT_EQ(run->stereo_frames, 95);
  EXPECT_EQ(run->skipped_frames, 0);
  EXPECT_EQ(run->cam1_unpaired, 4);  // cam1 lists 4 images after the last cam0 one
  EXPECT_EQ(run->warnings.size(), 4u);

  Expected<datasets::StereoTracksCalibration> cal =
      datasets::readStereoTracksYaml(options.output_dir + "/sensor.yaml");
  ASSERT_TRUE(cal.isOk()) << cal.status().toString();
  EXPECT_NEAR(cal->baseline, 0.110, 0.001);
  ASSERT_TRUE(cal->pixel_noise_sigma.has_value());
  const std::vector<datasets::StereoFrame> frames = readTracks(options.output_dir + "/data.csv");
  ASSERT_EQ(frames.size(), 95u);

  // Ground truth at the image times (the csv is stamped within 1 µs of them).
  std::map<std::int64_t, Pose3> T_w_b;
  {
    Expected<datasets::GroundTruthCsvReader> gt =
        datasets::GroundTruthCsvReader::open(test::dataPath(kGroundTruth));
    ASSERT_TRUE(gt.isOk()) << gt.status().toString();
    datasets::GroundTruthCsvReader r = std::move(gt).value();
    datasets::GroundTruthState s;
    while (r.next(&s).value()) T_w_b[s.t_ns] = s.T_w_b;
  }
  const StereoCalibration K =
      StereoCalibration::create(cal->fx, cal->fy, 0.0, cal->cx, cal->cy, cal->baseline).value();

  // Tracks: (frame index, observation) per id.
  std::map<std::int64_t, std::vector<std::pair<std::size_t, datasets::StereoObservation>>> tracks;
  std::vector<double> per_frame;
  std::vector<Pose3> T_w_c(frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    auto it = T_w_b.lower_bound(frames[k].t_ns - 1000);
    ASSERT_TRUE(it != T_w_b.end() && std::abs(it->first - frames[k].t_ns) <= 1000)
        << "no ground truth within 1 µs of t " << frames[k].t_ns;
    T_w_c[k] = it->second * cal->T_b_c;
    per_frame.push_back(static_cast<double>(frames[k].observations.size()));
    for (const datasets::StereoObservation& o : frames[k].observations) {
      tracks[o.track_id].push_back({k, o});
    }
  }
  auto cameraPose = [&](std::size_t k) { return T_w_c[k]; };
  auto measurement = [](const datasets::StereoObservation& o) {
    return StereoMeasurement(o.u_left, o.hasRight() ? o.u_right : std::nan(""), o.v_left);
  };

  // (a) Each stereo observation, back-projected by its disparity and moved with the
  // ground-truth motion, reprojected into the next frame of its track (left pixel).
  // (b) Each track with at least 3 views, triangulated from all its views at the ground-truth
  // poses, reprojected into every view (left pixel).
  std::vector<double> err_next, err_multi, lengths, row_error;
  TriangulationParams tp;
  for (const auto& [id, obs] : tracks) {
    lengths.push_back(static_cast<double>(obs.size()));
    for (const auto& ko : obs) {
      if (ko.second.hasRight()) row_error.push_back(std::abs(ko.second.v_right - ko.second.v_left));
    }
    for (std::size_t i = 0; i + 1 < obs.size(); ++i) {
      if (!obs[i].second.hasRight()) continue;
      Eigen::Vector3d p_c;
      if (!StereoCamera::backprojectCamera(K, measurement(obs[i].second), &p_c)) continue;
      const Eigen::Vector3d p_w = cameraPose(obs[i].first) * p_c;
      StereoMeasurement z;
      if (!StereoCamera::projectCamera(K, cameraPose(obs[i + 1].first).inverse() * p_w, &z)) {
        err_next.push_back(1e3);
        continue;
      }
      err_next.push_back(
          std::hypot(z[0] - obs[i + 1].second.u_left, z[2] - obs[i + 1].second.v_left));
    }
    if (obs.size() < 3) continue;
    std::vector<Pose3> poses;
    std::vector<StereoMeasurement> zs;
    for (const auto& [k, o] : obs) {
      poses.push_back(cameraPose(k));
      zs.push_back(measurement(o));
    }
    const TriangulationResult tri = triangulate(K, poses, zs, tp);
    if (!tri.valid()) continue;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      StereoMeasurement z;
      if (!StereoCamera::projectCamera(K, poses[i].inverse() * tri.point, &z)) continue;
      err_multi.push_back(std::hypot(z[0] - zs[i][0], z[2] - zs[i][2]));
    }
  }
  const double travel = (T_w_c.back().translation() - T_w_c.front().translation()).norm();
  const double turn = (T_w_c.front().rotation().inverse() * T_w_c.back().rotation()).log().norm();
  std::cout << "[ clip ] ground truth: camera moves " << travel << " m and turns "
            << turn * 180.0 / M_PI << " deg over the clip\n";
  const double stereo_fraction =
      static_cast<double>(run->stereo_observations) / static_cast<double>(run->observations);
  std::cout << "[ clip ] tracks " << tracks.size() << ", features per frame median "
            << median(per_frame) << " (min "
            << *std::min_element(per_frame.begin(), per_frame.end()) << "), track length median "
            << median(lengths) << " mean "
            << std::accumulate(lengths.begin(), lengths.end(), 0.0) / lengths.size() << " max "
            << *std::max_element(lengths.begin(), lengths.end()) << ", stereo fraction "
            << stereo_fraction << "\n"
            << "[ clip ] reprojection into the next frame of stereo points under GT motion: median "
            << median(err_next) << " px, p90 " << percentile(err_next, 0.9) << " px ("
            << err_next.size() << ")\n"
            << "[ clip ] multi-view triangulation at GT poses: median " << median(err_multi)
            << " px, p90 " << percentile(err_multi, 0.9) << " px (" << err_multi.size() << ")\n"
            << "[ clip ] stereo row error |v_right - v_left|: median " << median(row_error)
            << " px, p90 " << percentile(row_error, 0.9) << " px\n";
  ::testing::Test::RecordProperty("median_reprojection_next_px", std::to_string(median(err_next)));
  ::testing::Test::RecordProperty("median_reprojection_multiview_px",
                                  std::to_string(median(err_multi)));

  EXPECT_GE(median(per_frame), 150.0);
  EXPECT_GE(*std::min_element(per_frame.begin(), per_frame.end()), 100.0);
  EXPECT_GE(median(lengths), 10.0);
  EXPECT_GT(stereo_fraction, 0.45);
  EXPECT_GT(err_next.size(), 3000u);
  // The clip is V1_01's take-off wait: the camera moves ~2 mm and turns ~0.15 deg in 4.7 s
  // (printed above), so these bounds check tracking noise and drift against the ground-truth
  // poses rather than depth; the row error checks the rectification.
  EXPECT_LT(median(err_next), 0.25);
  EXPECT_LT(median(err_multi), 0.75);
  EXPECT_LT(median(row_error), 0.3);
}

// A copy of the first `n` frames of the clip (images symlinked) that a test can break.
struct ClipCopy {
  std::string mav0;
  std::vector<std::int64_t> stamps;
};

ClipCopy copyClip(const std::string& root, int n) {
  ClipCopy c;
  c.mav0 = root + "/mav0";
  const std::string src = test::dataPath(std::string(kClip) + "/mav0");
  for (const char* cam : {"cam0", "cam1"}) {
    fs::create_directories(c.mav0 + "/" + cam + "/data");
    fs::copy_file(src + "/" + cam + "/sensor.yaml", c.mav0 + "/" + cam + "/sensor.yaml");
  }
  std::ifstream list(src + "/cam0/data.csv");
  std::string line;
  while (static_cast<int>(c.stamps.size()) < n && std::getline(list, line)) {
    if (line.empty() || line[0] == '#') continue;
    c.stamps.push_back(std::stoll(line.substr(0, line.find(','))));
  }
  for (const char* cam : {"cam0", "cam1"}) {
    for (std::int64_t t : c.stamps) {
      const std::string name = std::to_string(t) + ".png";
      fs::create_symlink(src + "/" + cam + "/data/" + name, c.mav0 + "/" + cam + "/data/" + name);
    }
  }
  return c;
}

void writeList(const std::string& path, const std::vector<std::int64_t>& stamps) {
  std::ofstream f(path);
  f << "#timestamp [ns],filename\n";
  for (std::int64_t t : stamps) f << t << "," << t << ".png\n";
}

bool anyContains(const std::vector<std::string>& v, const std::string& a, const std::string& b) {
  return std::any_of(v.begin(), v.end(), [&](const std::string& s) {
    return s.find(a) != std::string::npos && s.find(b) != std::string::npos;
  });
}

TEST(FrontendRealData, BadImagesAreReportedAndTheRunGoesOn) {
  CANOPY_SKIP_IF_NO_DATA(std::string(kClip) + "/mav0/cam0/data.csv");
  TempDir dir("bad_images");
  ClipCopy c = copyClip(dir.str(), 12);
  ASSERT_EQ(c.stamps.size(), 12u);
  const std::string name3 = std::to_string(c.stamps[3]) + ".png";
  const std::string name5 = std::to_string(c.stamps[5]) + ".png";
  const std::string name9 = std::to_string(c.stamps[9]) + ".png";
  // cam0: frame 3 missing, frame 5 not a PNG.
  fs::remove(c.mav0 + "/cam0/data/" + name3);
  fs::remove(c.mav0 + "/cam0/data/" + name5);
  std::ofstream(c.mav0 + "/cam0/data/" + name5) << "this is not an image";
  writeList(c.mav0 + "/cam0/data.csv", c.stamps);
  // cam1: frame 7 stamped 5 ms late (no cam0 partner), frame 9's file missing, one extra entry.
  std::vector<std::int64_t> right = c.stamps;
  const std::int64_t late = right[7] + 5000000;
  fs::rename(c.mav0 + "/cam1/data/" + std::to_string(right[7]) + ".png",
             c.mav0 + "/cam1/data/" + std::to_string(late) + ".png");
  right[7] = late;
  fs::remove(c.mav0 + "/cam1/data/" + name9);
  right.push_back(right.back() + 50000000);
  writeList(c.mav0 + "/cam1/data.csv", right);

  Expected<TrackingRunSummary> run = runEurocTracking(dir.str(), TrackingRunOptions());
  ASSERT_TRUE(run.isOk()) << run.status().toString();
  const TrackingRunSummary& s = *run;
  EXPECT_EQ(s.output_dir, c.mav0 + "/tracks0");
  EXPECT_EQ(s.cam0_entries, 12);
  EXPECT_EQ(s.skipped_frames, 2);
  EXPECT_EQ(s.frames_written, 10);
  EXPECT_EQ(s.mono_frames, 2);
  EXPECT_EQ(s.stereo_frames, 8);
  EXPECT_EQ(s.cam1_unpaired, 2);
  EXPECT_EQ(s.warnings.size(), 6u);
  for (const std::string& w : s.warnings) std::cout << "[ warning ] " << w << "\n";
  EXPECT_TRUE(anyContains(s.warnings, name3, "is missing: frame skipped"));
  EXPECT_TRUE(anyContains(s.warnings, name5, "cannot be decoded: frame skipped"));
  EXPECT_TRUE(anyContains(s.warnings, std::to_string(c.stamps[7]), "no cam1 image within"));
  EXPECT_TRUE(anyContains(s.warnings, std::to_string(late), "has no cam0 image"));
  EXPECT_TRUE(anyContains(s.warnings, name9, "is missing: frame tracked without stereo"));

  const std::vector<datasets::StereoFrame> frames = readTracks(s.output_dir + "/data.csv");
  ASSERT_EQ(frames.size(), 10u);
  std::map<std::int64_t, const datasets::StereoFrame*> by_t;
  for (const datasets::StereoFrame& f : frames) by_t[f.t_ns] = &f;
  EXPECT_EQ(by_t.count(c.stamps[3]), 0u);
  EXPECT_EQ(by_t.count(c.stamps[5]), 0u);
  for (int k : {7, 9}) {
    ASSERT_EQ(by_t.count(c.stamps[k]), 1u);
    const datasets::StereoFrame& f = *by_t[c.stamps[k]];
    EXPECT_GT(f.observations.size(), 100u);
    for (const datasets::StereoObservation& o : f.observations) EXPECT_FALSE(o.hasRight());
  }
  // Tracking resumes across the skipped frames: most tracks of frame 2 are still there in 4.
  std::set<std::int64_t> ids2;
  for (const auto& o : by_t[c.stamps[2]]->observations) ids2.insert(o.track_id);
  int kept = 0;
  for (const auto& o : by_t[c.stamps[4]]->observations) kept += ids2.count(o.track_id) ? 1 : 0;
  EXPECT_GT(kept, static_cast<int>(ids2.size()) * 7 / 10);
  // The frame after a mono frame matches stereo again.
  int stereo8 = 0;
  for (const auto& o : by_t[c.stamps[8]]->observations) stereo8 += o.hasRight() ? 1 : 0;
  EXPECT_GT(stereo8, 50);
}

TEST(FrontendRealData, MissingYamlFieldOrListStopsTheRunWithAClearError) {
  CANOPY_SKIP_IF_NO_DATA(std::string(kClip) + "/mav0/cam0/data.csv");
  TempDir dir("bad_yaml");
  ClipCopy c = copyClip(dir.str(), 3);
  writeList(c.mav0 + "/cam0/data.csv", c.stamps);
  writeList(c.mav0 + "/cam1/data.csv", c.stamps);
  // cam1/sensor.yaml without its intrinsics line.
  const std::string yaml = c.mav0 + "/cam1/sensor.yaml";
  std::ifstream in(yaml);
  std::string text, line;
  while (std::getline(in, line)) {
    if (line.rfind("intrinsics", 0) != 0) text += line + "\n";
  }
  in.close();
  std::ofstream(yaml) << text;
  Expected<TrackingRunSummary> run = runEurocTracking(dir.str(), TrackingRunOptions());
  ASSERT_FALSE(run.isOk());
  EXPECT_NE(run.status().message().find("cam1/sensor.yaml"), std::string::npos)
      << run.status().toString();
  EXPECT_NE(run.status().message().find("intrinsics"), std::string::npos)
      << run.status().toString();
  EXPECT_FALSE(fs::exists(c.mav0 + "/tracks0/data.csv"));

  // Restore the yaml, drop cam1's image list: an error naming that file.
  fs::copy_file(test::dataPath(std::string(kClip) + "/mav0/cam1/sensor.yaml"), yaml,
                fs::copy_options::overwrite_existing);
  fs::remove(c.mav0 + "/cam1/data.csv");
  run = runEurocTracking(dir.str(), TrackingRunOptions());
  ASSERT_FALSE(run.isOk());
  EXPECT_NE(run.status().message().find("cam1/data.csv"), std::string::npos)
      << run.status().toString();
}

}  // namespace
}  // namespace canopy::frontend
