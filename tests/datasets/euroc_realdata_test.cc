// The readers on real files: the EuRoC V1_01 excerpt (Kimera's MicroEurocDataset) reads
// completely, the OpenVINS EuRoC ground truth and TUM trajectories read completely, and the
// independent simulator's tracks0 sequence (anchor_sim_V1_02) reads as it is.
#include <gtest/gtest.h>

#include <filesystem>

#include "datasets/euroc/euroc_reader.h"
#include "datasets/evaluation/trajectory_io.h"
#include "tests/support/data_path.h"

namespace canopy::datasets {
namespace {

using canopy::test::dataPath;

template <class Reader, class Item, class Visit>
std::int64_t readAll(Expected<Reader> opened, Visit visit) {
  EXPECT_TRUE(opened.isOk()) << opened.status().toString();
  if (!opened.isOk()) return -1;
  Reader reader = std::move(opened).value();
  Item item;
  std::int64_t n = 0;
  for (;;) {
    Expected<bool> got = reader.next(&item);
    EXPECT_TRUE(got.isOk()) << got.status().toString();
    if (!got.isOk() || !*got) return n;
    visit(item);
    ++n;
  }
}

TEST(EurocRealData, MicroEurocReadsCompletely) {
  CANOPY_SKIP_IF_NO_DATA("kimera_micro_euroc/mav0");
  Expected<EurocSequence> seq = EurocSequence::open(dataPath("kimera_micro_euroc"));
  ASSERT_TRUE(seq.isOk()) << seq.status().toString();

  ImuSample first, last;
  const std::int64_t imu =
      readAll<ImuCsvReader, ImuSample>(seq->openImu(), [&](const ImuSample& s) {
        if (first.t_ns == 0) first = s;
        last = s;
      });
  EXPECT_EQ(imu, 29120);
  EXPECT_EQ(first.t_ns, 1403715273262142976);
  EXPECT_EQ(last.t_ns, 1403715418857143040);
  // At rest the IMU x axis points against gravity (data README): a_x about +9.1 m/s².
  EXPECT_NEAR(first.acc.x(), 9.0875, 1e-3);
  EXPECT_NEAR(first.gyro.x(), -0.0020943951023931952, 1e-15);

  int missing0 = 0, missing1 = 0;
  const std::int64_t cam0 = readAll<ImageListReader, ImageEntry>(
      seq->openImages(0),
      [&](const ImageEntry& e) { missing0 += std::filesystem::exists(e.path) ? 0 : 1; });
  const std::int64_t cam1 = readAll<ImageListReader, ImageEntry>(
      seq->openImages(1),
      [&](const ImageEntry& e) { missing1 += std::filesystem::exists(e.path) ? 0 : 1; });
  EXPECT_EQ(cam0, 95);
  EXPECT_EQ(missing0, 0);
  EXPECT_EQ(cam1, 99);
  EXPECT_EQ(missing1, 4);  // the excerpt lists 4 cam1 images it does not ship

  Expected<ImuSensorInfo> imu_info = seq->imuInfo();
  ASSERT_TRUE(imu_info.isOk()) << imu_info.status().toString();
  EXPECT_EQ(imu_info->rate_hz, 200);
  EXPECT_EQ(imu_info->gyro_noise_density, 1.6968e-04);
  EXPECT_EQ(imu_info->gyro_random_walk, 1.9393e-05);
  EXPECT_EQ(imu_info->acc_noise_density, 2.0e-3);
  EXPECT_EQ(imu_info->acc_random_walk, 3.0e-3);
  EXPECT_TRUE(imu_info->T_b_s.isApprox(Pose3(), 0.0));

  for (int cam = 0; cam < 2; ++cam) {
    Expected<CameraSensorInfo> c = seq->cameraInfo(cam);
    ASSERT_TRUE(c.isOk()) << c.status().toString();
    EXPECT_EQ(c->width, 752);
    EXPECT_EQ(c->height, 480);
    EXPECT_EQ(c->camera_model, "pinhole");
    EXPECT_EQ(c->distortion_model, "radial-tangential");
    EXPECT_EQ(c->distortion_coefficients.size(), 4u);
    EXPECT_EQ(c->rate_hz, 20);
  }
  Expected<CameraSensorInfo> c0 = seq->cameraInfo(0);
  Expected<CameraSensorInfo> c1 = seq->cameraInfo(1);
  EXPECT_EQ(c0->intrinsics, Eigen::Vector4d(458.654, 457.296, 367.215, 248.375));
  EXPECT_EQ(c1->intrinsics, Eigen::Vector4d(457.587, 456.134, 379.999, 255.238));
  // The baseline: about 0.110 m between the two camera centres.
  const double baseline = (c0->T_b_c.translation() - c1->T_b_c.translation()).norm();
  EXPECT_NEAR(baseline, 0.110, 0.001);
}

TEST(EurocRealData, GroundTruthFilesReadCompletely) {
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_02_medium.csv");
  GroundTruthState first;
  const std::int64_t n = readAll<GroundTruthCsvReader, GroundTruthState>(
      GroundTruthCsvReader::open(dataPath("openvins_euroc_mav/V1_02_medium.csv")),
      [&](const GroundTruthState& s) {
        if (first.t_ns == 0) first = s;
      });
  EXPECT_EQ(n, 16702);
  EXPECT_EQ(first.t_ns, 1403715524907143168);
  EXPECT_EQ(first.bias_acc, Eigen::Vector3d(-0.013337, 0.103464, 0.093086));

  EXPECT_EQ((readAll<GroundTruthCsvReader, GroundTruthState>(
                GroundTruthCsvReader::open(dataPath("openvins_euroc_mav/V1_01_easy.csv")),
                [](const GroundTruthState&) {})),
            2895);
  // The TUM copy of V1_01 holds the same poses (times to 5 decimals, i.e. 10 µs).
  std::vector<GroundTruthState> csv;
  readAll<GroundTruthCsvReader, GroundTruthState>(
      GroundTruthCsvReader::open(dataPath("openvins_euroc_mav/V1_01_easy.csv")),
      [&](const GroundTruthState& s) { csv.push_back(s); });
  const Expected<eval::Trajectory> tum =
      eval::readTrajectory(dataPath("openvins_euroc_mav/V1_01_easy.txt"));
  ASSERT_TRUE(tum.isOk()) << tum.status().toString();
  ASSERT_EQ(tum->size(), csv.size());
  for (std::size_t i = 0; i < csv.size(); ++i) {
    EXPECT_LE(std::abs(tum->t_ns[i] - csv[i].t_ns), 10000);
    EXPECT_LT((tum->T_w_b[i].translation() - csv[i].T_w_b.translation()).norm(), 1e-5);
  }
  EXPECT_EQ(tum->size(), 2895u);
  EXPECT_EQ((readAll<GroundTruthCsvReader, GroundTruthState>(
                GroundTruthCsvReader::open(dataPath("kimera_v102_excerpt/mav0/gt0/data.csv")),
                [](const GroundTruthState&) {})),
            3340);
}

TEST(EurocRealData, OpenVinsTrajectoriesReadCompletely) {
  CANOPY_SKIP_IF_NO_DATA("openvins_sim");
  const std::vector<std::pair<std::string, std::int64_t>> files = {
      {"tum_corridor1_512_16_okvis.txt", 5986},
      {"tum_magistrale1_512_16_vinsmono.txt", 3759},
      {"udel_arl_short.txt", 17718},
      {"udel_garage.txt", 2661},
      {"udel_gore.txt", 3445},
      {"udel_gore_zupt.txt", 4360}};
  for (const auto& [name, rows] : files) {
    SCOPED_TRACE(name);
    const Expected<eval::Trajectory> t = eval::readTrajectory(dataPath("openvins_sim/" + name));
    ASSERT_TRUE(t.isOk()) << t.status().toString();
    EXPECT_EQ(static_cast<std::int64_t>(t->size()), rows);
  }
}

// The tracks0 folder written by an independent (GTSAM-based) simulator reads as it is.
TEST(EurocRealData, AnchorSimTracksReadCompletely) {
  CANOPY_SKIP_IF_NO_DATA("anchor_sim_V1_02/mav0/tracks0");
  Expected<EurocSequence> seq = EurocSequence::open(dataPath("anchor_sim_V1_02"));
  ASSERT_TRUE(seq.isOk()) << seq.status().toString();
  std::int64_t observations = 0, mono = 0;
  std::size_t max_per_frame = 0;
  const std::int64_t frames =
      readAll<TracksCsvReader, StereoFrame>(seq->openTracks(), [&](const StereoFrame& f) {
        observations += static_cast<std::int64_t>(f.observations.size());
        max_per_frame = std::max(max_per_frame, f.observations.size());
        for (const StereoObservation& o : f.observations) mono += o.hasRight() ? 0 : 1;
      });
  EXPECT_EQ(frames, 1665);
  EXPECT_EQ(observations, 221434);
  EXPECT_LE(max_per_frame, 150u);
  Expected<StereoTracksCalibration> calib = seq->tracksCalibration();
  ASSERT_TRUE(calib.isOk()) << calib.status().toString();
  EXPECT_EQ(calib->fx, 458);
  EXPECT_EQ(calib->cx, 367);
  EXPECT_EQ(calib->baseline, 0.11);
  EXPECT_EQ(calib->width, 752);
  ASSERT_TRUE(calib->pixel_noise_sigma.has_value());
  EXPECT_EQ(*calib->pixel_noise_sigma, 1.0);
  EXPECT_EQ((readAll<ImuCsvReader, ImuSample>(seq->openImu(), [](const ImuSample&) {})), 16641);
  EXPECT_EQ((readAll<GroundTruthCsvReader, GroundTruthState>(seq->openGroundTruth(),
                                                             [](const GroundTruthState&) {})),
            16641);
  Expected<ImuSensorInfo> imu = seq->imuInfo();
  ASSERT_TRUE(imu.isOk()) << imu.status().toString();
  EXPECT_EQ(imu->acc_noise_density, 0.002);
  std::printf(
      "anchor_sim_V1_02 tracks0: %lld frames, %lld observations (%lld mono), max %zu per "
      "frame\n",
      static_cast<long long>(frames), static_cast<long long>(observations),
      static_cast<long long>(mono), max_per_frame);
}

}  // namespace
}  // namespace canopy::datasets
