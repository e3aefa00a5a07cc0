// EuRoC / tracks0 readers and writers on small files written by the tests: parsed values,
// exact write/read round trips, and errors naming the file and line for each malformed case.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "tests/support/file_fixture.h"
#include "datasets/euroc/csv.h"
#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/euroc_writer.h"
#include "datasets/euroc/sensor_yaml.h"

namespace canopy::datasets {
namespace {

using EurocIo = test::FileTest;

// Reads every item with `next` until the end or an error; returns the final status.
template <class Reader, class Item>
Status drain(Expected<Reader> opened, std::vector<Item>* items) {
  if (!opened.isOk()) return opened.status();
  Reader reader = std::move(opened).value();
  Item item;
  for (;;) {
    Expected<bool> got = reader.next(&item);
    if (!got.isOk()) return got.status();
    if (!*got) return Status::ok();
    items->push_back(item);
  }
}

void expectError(const Status& s, StatusCode code, const std::string& where,
                 const std::string& what) {
  EXPECT_EQ(s.code(), code) << s.toString();
  EXPECT_NE(s.message().find(where), std::string::npos) << s.toString();
  EXPECT_NE(s.message().find(what), std::string::npos) << s.toString();
}

const char* kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m "
    "s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";

TEST_F(EurocIo, ImuRowsGyroFirst) {
  const std::string path =
      write("imu.csv", std::string(kImuHeader) +
                           "1403715273262142976,-0.002,0.017,0.077,9.08,"
                           "0.13,-3.69\r\n\n1403715273267142912, 1,2,3, 4,5,+6\n");
  std::vector<ImuSample> s;
  ASSERT_TRUE(drain(ImuCsvReader::open(path), &s).isOk());
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].t_ns, 1403715273262142976);
  EXPECT_EQ(s[0].gyro, Eigen::Vector3d(-0.002, 0.017, 0.077));
  EXPECT_EQ(s[0].acc, Eigen::Vector3d(9.08, 0.13, -3.69));
  EXPECT_EQ(s[1].t_ns, 1403715273267142912);
  EXPECT_EQ(s[1].acc, Eigen::Vector3d(4, 5, 6));
}

TEST_F(EurocIo, ImuErrorsNameFileAndLine) {
  std::vector<ImuSample> s;
  const std::string few =
      write("few.csv", std::string(kImuHeader) + "1,0,0,0,0,0,0\n2,0,0,0,0,0\n");
  expectError(drain(ImuCsvReader::open(few), &s), StatusCode::kParseError,
              "few.csv:3:", "expected 7 columns");
  const std::string text = write("text.csv", std::string(kImuHeader) + "1,0,0,x,0,0,0\n");
  expectError(drain(ImuCsvReader::open(text), &s), StatusCode::kParseError,
              "text.csv:2:", "'x' is not a number");
  const std::string nan = write("nan.csv", std::string(kImuHeader) + "1,0,0,0,nan,0,0\n");
  expectError(drain(ImuCsvReader::open(nan), &s), StatusCode::kParseError,
              "nan.csv:2:", "not finite");
  const std::string back =
      write("back.csv", std::string(kImuHeader) + "5,0,0,0,0,0,0\n4,0,0,0,0,0,0\n");
  expectError(drain(ImuCsvReader::open(back), &s), StatusCode::kParseError,
              "back.csv:3:", "goes back from 5");
  const std::string dup =
      write("dup.csv", std::string(kImuHeader) + "5,0,0,0,0,0,0\n5,0,0,0,0,0,0\n");
  expectError(drain(ImuCsvReader::open(dup), &s), StatusCode::kParseError, "dup.csv:3:", "repeats");
  const std::string ts = write("ts.csv", std::string(kImuHeader) + "1.5,0,0,0,0,0,0\n");
  expectError(drain(ImuCsvReader::open(ts), &s), StatusCode::kParseError,
              "ts.csv:2:", "not an integer");
  expectError(ImuCsvReader::open(dir_ + "/missing.csv").status(), StatusCode::kNotFound,
              "missing.csv", "no such file");
}

TEST_F(EurocIo, GroundTruthFullState) {
  const std::string path = write(
      "gt.csv",
      "#timestamp, p_RS_R_x [m], ...\n"
      "1403715524907143168,0.515356,1.996773,0.971104,0.161996,0.789985,-0.205376,0.554528,"
      "-0.002276,-0.009616,-0.005214,-0.002153,0.020744,0.075806,-0.013337,0.103464,0.093086\n");
  std::vector<GroundTruthState> s;
  ASSERT_TRUE(drain(GroundTruthCsvReader::open(path), &s).isOk());
  ASSERT_EQ(s.size(), 1u);
  const Eigen::Quaterniond q(0.161996, 0.789985, -0.205376, 0.554528);
  EXPECT_TRUE(s[0].T_w_b.rotation().isApprox(Rot3(q), 1e-12));
  EXPECT_EQ(s[0].T_w_b.translation(), Eigen::Vector3d(0.515356, 1.996773, 0.971104));
  EXPECT_EQ(s[0].v_w, Eigen::Vector3d(-0.002276, -0.009616, -0.005214));
  EXPECT_EQ(s[0].bias_gyro, Eigen::Vector3d(-0.002153, 0.020744, 0.075806));
  EXPECT_EQ(s[0].bias_acc, Eigen::Vector3d(-0.013337, 0.103464, 0.093086));

  const std::string bad = write("badq.csv", "1,0,0,0,2,0,0,0,0,0,0,0,0,0,0,0,0\n");
  expectError(drain(GroundTruthCsvReader::open(bad), &s), StatusCode::kParseError,
              "badq.csv:1:", "quaternion norm");
  const std::string pose_only = write("pose.csv", "1,0,0,0,1,0,0,0\n");
  expectError(drain(GroundTruthCsvReader::open(pose_only), &s), StatusCode::kParseError,
              "pose.csv:1:", "expected 17 columns");
}

TEST(EurocCsv, ParseSecondsToNs) {
  std::int64_t t = 0;
  ASSERT_TRUE(detail::parseSecondsToNs("1403715273.262142976", &t));
  EXPECT_EQ(t, 1403715273262142976);
  ASSERT_TRUE(detail::parseSecondsToNs("12.5", &t));
  EXPECT_EQ(t, 12500000000);
  ASSERT_TRUE(detail::parseSecondsToNs("0.0000000015", &t));  // rounds at the ns
  EXPECT_EQ(t, 2);
  ASSERT_TRUE(detail::parseSecondsToNs("1.5e3", &t));
  EXPECT_EQ(t, 1500000000000);
  ASSERT_TRUE(detail::parseSecondsToNs("-2.25", &t));
  EXPECT_EQ(t, -2250000000);
  EXPECT_FALSE(detail::parseSecondsToNs("", &t));
  EXPECT_FALSE(detail::parseSecondsToNs("1.2.3", &t));
  EXPECT_FALSE(detail::parseSecondsToNs("abc", &t));
}

TEST_F(EurocIo, ImageListPaths) {
  const std::string path =
      write("cam0/data.csv", "#timestamp [ns],filename\n10,10.png\n20,20.png\n");
  std::vector<ImageEntry> e;
  ASSERT_TRUE(drain(ImageListReader::open(path), &e).isOk());
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[1].t_ns, 20);
  EXPECT_EQ(e[1].filename, "20.png");
  EXPECT_EQ(e[1].path, dir_ + "/cam0/data/20.png");
}

const char* kTracksHeader =
    "#timestamp [ns],track_id,u_left [px],v_left [px],u_right [px],v_right [px]\n";

TEST_F(EurocIo, TracksGroupedByFrame) {
  const std::string path = write("tracks.csv", std::string(kTracksHeader) +
                                                   "100,0,10.5,20,5.5,20\n"
                                                   "100,3,1,2,nan,nan\n"
                                                   "200,-1,nan,nan,nan,nan\n"
                                                   "300,3,1.5,2.5,0.5,2.5\n");
  std::vector<StereoFrame> f;
  ASSERT_TRUE(drain(TracksCsvReader::open(path), &f).isOk());
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].t_ns, 100);
  ASSERT_EQ(f[0].observations.size(), 2u);
  EXPECT_EQ(f[0].observations[0].u_right, 5.5);
  EXPECT_TRUE(f[0].observations[0].hasRight());
  EXPECT_FALSE(f[0].observations[1].hasRight());
  EXPECT_EQ(f[1].t_ns, 200);
  EXPECT_TRUE(f[1].observations.empty());
  EXPECT_EQ(f[2].observations[0].track_id, 3);
  EXPECT_EQ(f[2].observations[0].v_left, 2.5);
}

TEST_F(EurocIo, TracksErrors) {
  std::vector<StereoFrame> f;
  const auto check = [&](const std::string& name, const std::string& rows, const char* line,
                         const char* what) {
    SCOPED_TRACE(name);
    f.clear();
    const std::string path = write(name, std::string(kTracksHeader) + rows);
    expectError(drain(TracksCsvReader::open(path), &f), StatusCode::kParseError,
                name + ":" + line + ":", what);
  };
  check("dup.csv", "1,4,1,1,0,1\n1,4,2,2,1,2\n", "3", "appears twice in frame 1");
  check("back.csv", "2,0,1,1,0,1\n1,0,1,1,0,1\n", "3", "goes back from 2");
  check("mixed.csv", "1,-1,nan,nan,nan,nan\n1,0,1,1,0,1\n", "3", "has a track_id -1 row");
  check("half.csv", "1,0,1,1,nan,1\n", "2", "must both be numbers or both nan");
  check("left.csv", "1,0,nan,1,0,1\n", "2", "left pixel must be finite");
  check("id.csv", "1,-2,1,1,0,1\n", "2", "track_id '-2'");
  check("cols.csv", "1,0,1,1,0\n", "2", "expected 6 columns");
}

TEST_F(EurocIo, WritersRoundTripExactly) {
  const std::string imu_path = dir_ + "/mav0/imu0/data.csv";
  const std::string gt_path = dir_ + "/mav0/state_groundtruth_estimate0/data.csv";
  const std::string tr_path = dir_ + "/mav0/tracks0/data.csv";
  Expected<ImuCsvWriter> imu = ImuCsvWriter::create(imu_path);
  Expected<GroundTruthCsvWriter> gt = GroundTruthCsvWriter::create(gt_path);
  Expected<TracksCsvWriter> tr = TracksCsvWriter::create(tr_path);
  ASSERT_TRUE(imu.isOk() && gt.isOk() && tr.isOk());
  std::vector<ImuSample> imu_in;
  std::vector<GroundTruthState> gt_in;
  std::vector<StereoFrame> tr_in;
  for (int k = 0; k < 50; ++k) {
    ImuSample s;
    s.t_ns = 1700000000000000000 + k * 5000000;
    s.gyro = Eigen::Vector3d(std::sin(k) / 3.0, 1e-17 * k, -0.1 * k);
    s.acc = Eigen::Vector3d(9.81 + 1.0 / (k + 3.0), std::exp(-k), 1e300 / (k + 1));
    imu_in.push_back(s);
    ASSERT_TRUE(imu.value().write(s).isOk());
    GroundTruthState g;
    g.t_ns = s.t_ns;
    g.T_w_b =
        Pose3(Rot3::exp(Eigen::Vector3d(0.1 * k, -0.2, 0.3 + k)), Eigen::Vector3d(k / 7.0, 2, 3));
    g.v_w = Eigen::Vector3d(1.0 / 3.0, k, -k);
    g.bias_gyro = Eigen::Vector3d::Constant(1e-5 * k);
    g.bias_acc = Eigen::Vector3d::Constant(-1e-3 / (k + 1));
    gt_in.push_back(g);
    ASSERT_TRUE(gt.value().write(g).isOk());
    if (k % 10 == 0) {
      StereoFrame f;
      f.t_ns = s.t_ns;
      if (k != 20) {  // frame 20 is empty
        StereoObservation a;
        a.track_id = k;
        a.u_left = 1.0 / 3.0;
        a.v_left = 479.999;
        a.u_right = -0.25;
        a.v_right = 479.999;
        StereoObservation b;
        b.track_id = k + 1;
        b.u_left = 100;
        b.v_left = 200;
        f.observations = {a, b};
      }
      tr_in.push_back(f);
      ASSERT_TRUE(tr.value().writeFrame(f).isOk());
    }
  }
  ASSERT_TRUE(imu.value().close().isOk());
  ASSERT_TRUE(gt.value().close().isOk());
  ASSERT_TRUE(tr.value().close().isOk());

  Expected<EurocSequence> seq = EurocSequence::open(dir_);
  ASSERT_TRUE(seq.isOk());
  std::vector<ImuSample> imu_out;
  std::vector<GroundTruthState> gt_out;
  std::vector<StereoFrame> tr_out;
  ASSERT_TRUE(drain(seq->openImu(), &imu_out).isOk());
  ASSERT_TRUE(drain(seq->openGroundTruth(), &gt_out).isOk());
  ASSERT_TRUE(drain(seq->openTracks(), &tr_out).isOk());
  ASSERT_EQ(imu_out.size(), imu_in.size());
  ASSERT_EQ(gt_out.size(), gt_in.size());
  ASSERT_EQ(tr_out.size(), tr_in.size());
  for (std::size_t i = 0; i < imu_in.size(); ++i) {
    EXPECT_EQ(imu_out[i].t_ns, imu_in[i].t_ns);
    EXPECT_EQ(imu_out[i].gyro, imu_in[i].gyro);  // bit-exact
    EXPECT_EQ(imu_out[i].acc, imu_in[i].acc);
    EXPECT_TRUE(gt_out[i].T_w_b.isApprox(gt_in[i].T_w_b, 1e-15));
    EXPECT_EQ(gt_out[i].T_w_b.translation(), gt_in[i].T_w_b.translation());
    EXPECT_EQ(gt_out[i].v_w, gt_in[i].v_w);
    EXPECT_EQ(gt_out[i].bias_gyro, gt_in[i].bias_gyro);
    EXPECT_EQ(gt_out[i].bias_acc, gt_in[i].bias_acc);
  }
  for (std::size_t i = 0; i < tr_in.size(); ++i) {
    EXPECT_EQ(tr_out[i].t_ns, tr_in[i].t_ns);
    ASSERT_EQ(tr_out[i].observations.size(), tr_in[i].observations.size());
    for (std::size_t j = 0; j < tr_in[i].observations.size(); ++j) {
      const StereoObservation& a = tr_out[i].observations[j];
      const StereoObservation& b = tr_in[i].observations[j];
      EXPECT_EQ(a.track_id, b.track_id);
      EXPECT_EQ(a.u_left, b.u_left);
      EXPECT_EQ(a.v_left, b.v_left);
      EXPECT_EQ(a.hasRight(), b.hasRight());
      if (b.hasRight()) {
        EXPECT_EQ(a.u_right, b.u_right);
        EXPECT_EQ(a.v_right, b.v_right);
      }
    }
  }
  EXPECT_TRUE(tr_out[2].observations.empty());
}

TEST_F(EurocIo, WritersRefuseBadInput) {
  Expected<ImuCsvWriter> imu = ImuCsvWriter::create(dir_ + "/imu.csv");
  ASSERT_TRUE(imu.isOk());
  ImuSample s;
  s.t_ns = 10;
  ASSERT_TRUE(imu.value().write(s).isOk());
  expectError(imu.value().write(s), StatusCode::kInvalidArgument, "imu.csv", "does not follow");
  s.t_ns = 20;
  s.acc.x() = std::numeric_limits<double>::quiet_NaN();
  expectError(imu.value().write(s), StatusCode::kInvalidArgument, "imu.csv", "non-finite");

  Expected<TracksCsvWriter> tr = TracksCsvWriter::create(dir_ + "/tracks.csv");
  ASSERT_TRUE(tr.isOk());
  StereoFrame f;
  f.t_ns = 1;
  StereoObservation o;
  o.track_id = -3;
  f.observations = {o};
  expectError(tr.value().writeFrame(f), StatusCode::kInvalidArgument, "tracks.csv",
              "negative track id");
  f.t_ns = 2;
  o.track_id = 1;
  f.observations = {o, o};
  expectError(tr.value().writeFrame(f), StatusCode::kInvalidArgument, "tracks.csv",
              "twice in one frame");
}

TEST_F(EurocIo, SensorYamlRoundTrip) {
  StereoTracksCalibration calib;
  calib.T_b_c =
      Pose3(Rot3::exp(Eigen::Vector3d(0.1, -1.5, 0.3)), Eigen::Vector3d(0.01, -0.06, 0.1));
  calib.fx = 458.654;
  calib.fy = 457.296;
  calib.cx = 367.215;
  calib.cy = 248.375;
  calib.baseline = 0.110073;
  calib.width = 752;
  calib.height = 480;
  calib.rate_hz = 20;
  calib.pixel_noise_sigma = 0.75;
  calib.comment = "a front end: with # and \"quotes\"";
  const std::string tracks_yaml = dir_ + "/mav0/tracks0/sensor.yaml";
  ASSERT_TRUE(writeStereoTracksYaml(calib, tracks_yaml).isOk());
  Expected<StereoTracksCalibration> back = readStereoTracksYaml(tracks_yaml);
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  EXPECT_TRUE(back->T_b_c.isApprox(calib.T_b_c, 1e-15));
  EXPECT_EQ(back->fx, calib.fx);
  EXPECT_EQ(back->cy, calib.cy);
  EXPECT_EQ(back->baseline, calib.baseline);
  EXPECT_EQ(back->width, 752);
  EXPECT_EQ(back->height, 480);
  EXPECT_EQ(back->rate_hz, 20);
  ASSERT_TRUE(back->pixel_noise_sigma.has_value());
  EXPECT_EQ(*back->pixel_noise_sigma, 0.75);
  EXPECT_EQ(back->comment, "a front end: with # and 'quotes'");

  ImuSensorInfo imu;
  imu.rate_hz = 200;
  imu.gyro_noise_density = 1.6968e-4;
  imu.gyro_random_walk = 1.9393e-5;
  imu.acc_noise_density = 2e-3;
  imu.acc_random_walk = 3e-3;
  const std::string imu_yaml = dir_ + "/mav0/imu0/sensor.yaml";
  ASSERT_TRUE(writeImuSensorYaml(imu, imu_yaml).isOk());
  Expected<ImuSensorInfo> imu_back = readImuSensorYaml(imu_yaml);
  ASSERT_TRUE(imu_back.isOk()) << imu_back.status().toString();
  EXPECT_EQ(imu_back->gyro_noise_density, imu.gyro_noise_density);
  EXPECT_EQ(imu_back->acc_random_walk, imu.acc_random_walk);
  EXPECT_TRUE(imu_back->T_b_s.isApprox(Pose3(), 0.0));

  CameraSensorInfo cam;
  cam.T_b_c = calib.T_b_c;
  cam.rate_hz = 20;
  cam.width = 752;
  cam.height = 480;
  cam.camera_model = "pinhole";
  cam.intrinsics = Eigen::Vector4d(458.654, 457.296, 367.215, 248.375);
  cam.distortion_model = "radial-tangential";
  cam.distortion_coefficients = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  cam.comment = "rendered: cam1";
  const std::string cam_yaml = dir_ + "/mav0/cam1/sensor.yaml";
  ASSERT_TRUE(writeCameraSensorYaml(cam, cam_yaml).isOk());
  Expected<CameraSensorInfo> cam_back = readCameraSensorYaml(cam_yaml);
  ASSERT_TRUE(cam_back.isOk()) << cam_back.status().toString();
  EXPECT_TRUE(cam_back->T_b_c.isApprox(cam.T_b_c, 1e-15));
  EXPECT_EQ(cam_back->rate_hz, 20);
  EXPECT_EQ(cam_back->width, 752);
  EXPECT_EQ(cam_back->height, 480);
  EXPECT_EQ(cam_back->camera_model, "pinhole");
  EXPECT_EQ(cam_back->intrinsics, cam.intrinsics);
  EXPECT_EQ(cam_back->distortion_model, "radial-tangential");
  EXPECT_EQ(cam_back->distortion_coefficients, cam.distortion_coefficients);
  EXPECT_EQ(cam_back->comment, cam.comment);
}

TEST_F(EurocIo, SensorYamlErrors) {
  const std::string missing = write("imu0/sensor.yaml",
                                    "%YAML:1.0\nsensor_type: imu\nT_BS:\n  cols: 4\n  rows: 4\n"
                                    "  data: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\nrate_hz: 200\n"
                                    "gyroscope_noise_density: 1e-4\n");
  Expected<ImuSensorInfo> imu = readImuSensorYaml(missing);
  ASSERT_FALSE(imu.isOk());
  EXPECT_EQ(imu.status().code(), StatusCode::kNotFound);
  EXPECT_NE(imu.status().message().find("gyroscope_random_walk"), std::string::npos);

  const std::string type = write("tracks0/sensor.yaml", "sensor_type: camera\n");
  Expected<StereoTracksCalibration> calib = readStereoTracksYaml(type);
  ASSERT_FALSE(calib.isOk());
  EXPECT_NE(calib.status().message().find("expected 'stereo_tracks'"), std::string::npos);

  const std::string notrot =
      write("bad/sensor.yaml",
            "sensor_type: stereo_tracks\nT_BS:\n  cols: 4\n  rows: 4\n"
            "  data: [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\nrate_hz: 20\nresolution: [752, 480]\n"
            "intrinsics: [1, 1, 0, 0]\nbaseline: 0.1\n");
  calib = readStereoTracksYaml(notrot);
  ASSERT_FALSE(calib.isOk());
  EXPECT_NE(calib.status().message().find("not a rotation"), std::string::npos);
  EXPECT_NE(calib.status().message().find("bad/sensor.yaml"), std::string::npos);

  const std::string baseline =
      write("neg/sensor.yaml",
            "sensor_type: stereo_tracks\nT_BS:\n  cols: 4\n  rows: 4\n"
            "  data: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\nrate_hz: 20\nresolution: [752, 480]\n"
            "intrinsics: [1, 1, 0, 0]\nbaseline: -0.1\n");
  calib = readStereoTracksYaml(baseline);
  ASSERT_FALSE(calib.isOk());
  EXPECT_NE(calib.status().message().find("baseline"), std::string::npos);
  EXPECT_NE(calib.status().message().find("must be > 0"), std::string::npos);
}

TEST_F(EurocIo, SequenceFindsMav0) {
  std::filesystem::create_directories(dir_ + "/seq/mav0/imu0");
  Expected<EurocSequence> outer = EurocSequence::open(dir_ + "/seq");
  ASSERT_TRUE(outer.isOk());
  EXPECT_EQ(outer->mav0(), dir_ + "/seq/mav0");
  EXPECT_TRUE(outer->hasSensor("imu0"));
  EXPECT_FALSE(outer->hasSensor("cam0"));
  Expected<EurocSequence> inner = EurocSequence::open(dir_ + "/seq/mav0");
  ASSERT_TRUE(inner.isOk());
  EXPECT_EQ(inner->mav0(), dir_ + "/seq/mav0");
  EXPECT_EQ(EurocSequence::open(dir_ + "/nothing").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(outer->openImu().status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace canopy::datasets
