// The simulator with a recorded IMU (Simulator::createRecorded, simulateRecording): the samples
// as recorded (CRLF files too), clipped to the trajectory, frames at their timestamps, the
// ground truth's biases from the trajectory file, the datasheet sensor.yaml.
#include <gtest/gtest.h>

#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/sensor_yaml.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulation_writer.h"
#include "datasets/simulator/simulator.h"
#include "tests/support/file_fixture.h"

namespace canopy::datasets {
namespace {

constexpr std::int64_t kStart = kProceduralStartNs;
constexpr std::int64_t kImuPeriod = 5000000;

// Recorded-looking IMU rows from 1 s before the trajectory to 11 s after its start (the
// trajectory lasts 10 s), stamps jittered by a few hundred ns, CRLF line endings.
std::string imuCsv(std::int64_t offset_ns, std::vector<ImuSample>* samples) {
  std::ostringstream os;
  os.precision(17);
  os << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
        "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\r\n";
  for (int k = 0; k < 2400; ++k) {
    ImuSample s;
    s.t_ns = kStart - 1000000000 + offset_ns + k * kImuPeriod + (k % 3) * 300;
    s.gyro = Eigen::Vector3d(0.001 * k, -0.5, 0.25);
    s.acc = Eigen::Vector3d(9.5, 0.01 * (k % 7), -0.125 * k);
    os << s.t_ns << "," << s.gyro.x() << "," << s.gyro.y() << "," << s.gyro.z() << "," << s.acc.x()
       << "," << s.acc.y() << "," << s.acc.z() << "\r\n";
    samples->push_back(s);
  }
  return os.str();
}

// The circle trajectory as an ASL state csv (200 Hz, 10 s) whose biases grow linearly:
// b_g = (1e-3 t, 0, 0), b_a = (0, 2e-3 t, 0) with t in seconds from the start.
std::string stateCsv() {
  std::ostringstream os;
  os.precision(17);
  os << "#timestamp,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bwx,bwy,bwz,bax,bay,baz\n";
  for (int k = 0; k <= 2000; ++k) {
    const double t = k * 0.005;
    const Expected<Pose3> T = proceduralPose("circle", t);
    const Eigen::Quaterniond q = T->rotation().quaternion();
    const Eigen::Vector3d& p = T->translation();
    os << kStart + k * kImuPeriod << "," << p.x() << "," << p.y() << "," << p.z() << "," << q.w()
       << "," << q.x() << "," << q.y() << "," << q.z() << ",0,0,0," << 1e-3 * t << ",0,0,0,"
       << 2e-3 * t << ",0\n";
  }
  return os.str();
}

// The index of the first sample at or after t_ns.
std::size_t firstAtOrAfter(const std::vector<ImuSample>& samples, std::int64_t t_ns) {
  std::size_t k = 0;
  while (k < samples.size() && samples[k].t_ns < t_ns) ++k;
  return k;
}

using SimulatorRecorded = canopy::test::FileTest;

TEST_F(SimulatorRecorded, ReadsACrlfImuFileAsRecorded) {
  std::vector<ImuSample> written;
  const std::string path = write("imu0.csv", imuCsv(0, &written));
  Expected<std::vector<ImuSample>> read = readImuFile(path);
  ASSERT_TRUE(read.isOk()) << read.status().toString();
  ASSERT_EQ(read->size(), written.size());
  for (std::size_t k = 0; k < written.size(); k += 97) {
    EXPECT_EQ((*read)[k].t_ns, written[k].t_ns);
    EXPECT_EQ((*read)[k].gyro, written[k].gyro) << k;
    EXPECT_EQ((*read)[k].acc, written[k].acc) << k;
  }
}

TEST_F(SimulatorRecorded, ClipsToTheTrajectoryAndTakesTheSamplesAsRecorded) {
  std::vector<ImuSample> recorded;
  const std::string imu_path = write("imu0.csv", imuCsv(0, &recorded));
  const std::string truth_path = write("truth.csv", stateCsv());
  SimulatorConfig config;
  config.gyro_noise_density = 1.0;  // not what a recorded IMU's sensor.yaml says
  bool poses_only = true;
  Expected<Simulator> made = simulateRecording(truth_path, imu_path, config, 3, 0.0, &poses_only);
  ASSERT_TRUE(made.isOk()) << made.status().toString();
  EXPECT_FALSE(poses_only);
  Simulator sim = std::move(made).value();
  ASSERT_TRUE(sim.recordedImu());
  // The samples before the spline's start (the file's first second and the spline's first
  // knot interval) are left out; at its end one IMU period is kept free.
  const std::size_t first = firstAtOrAfter(recorded, sim.trajectory().startNs());
  EXPECT_GE(first, 200u);
  EXPECT_LT(first, 210u);
  EXPECT_EQ(sim.stats().imu_clipped_before, static_cast<std::int64_t>(first));
  EXPECT_EQ(
      sim.stats().imu_clipped_after,
      static_cast<std::int64_t>(
          recorded.size() - firstAtOrAfter(recorded, sim.trajectory().endNs() - kImuPeriod + 1)));
  EXPECT_EQ(sim.stats().imu_clipped_before + sim.sampleCount() + sim.stats().imu_clipped_after,
            static_cast<std::int64_t>(recorded.size()));
  const ImuSensorInfo info = sim.imuSensorInfo();
  EXPECT_EQ(info.gyro_noise_density, 1.6968e-4);  // the ADIS16448 datasheet
  EXPECT_EQ(info.acc_random_walk, 3.0e-3);
  EXPECT_NE(info.comment.find(imu_path), std::string::npos);

  SimulationStep step;
  std::size_t k = first;
  int frames = 0;
  while (sim.next(&step)) {
    const ImuSample& r = recorded[k];
    ASSERT_EQ(step.imu.t_ns, r.t_ns);
    EXPECT_EQ(step.imu.gyro, r.gyro);
    EXPECT_EQ(step.imu.acc, r.acc);
    EXPECT_EQ(step.state.t_ns, r.t_ns);
    const double t = static_cast<double>(r.t_ns - kStart) * 1e-9;
    EXPECT_NEAR(step.state.bias_gyro.x(), 1e-3 * t, 1e-12);
    EXPECT_NEAR(step.state.bias_acc.y(), 2e-3 * t, 1e-12);
    if ((k - first) % 10 == 0) {
      ASSERT_TRUE(step.has_frame) << k;
      EXPECT_EQ(step.frame.t_ns, r.t_ns);
      EXPECT_FALSE(step.frame.observations.empty());
      ++frames;
    } else {
      EXPECT_FALSE(step.has_frame);
    }
    ++k;
  }
  EXPECT_EQ(frames, sim.stats().frames);
  EXPECT_GE(frames, 195);  // 10 s at 20 Hz, less the last IMU period
}

TEST_F(SimulatorRecorded, WritesTheRecordingIntoTheDataset) {
  std::vector<ImuSample> recorded;
  const std::string imu_path = write("in/imu0.csv", imuCsv(0, &recorded));
  const std::string truth_path = write("in/truth.csv", stateCsv());
  Expected<Simulator> made = simulateRecording(truth_path, imu_path, SimulatorConfig(), 3, 2.0);
  ASSERT_TRUE(made.isOk()) << made.status().toString();
  Simulator sim = std::move(made).value();
  EXPECT_EQ(sim.sampleCount(), 400);  // the duration
  ASSERT_TRUE(writeSimulationEuroc(&sim, dir_ + "/out").isOk());
  Expected<EurocSequence> seq = EurocSequence::open(dir_ + "/out");
  ASSERT_TRUE(seq.isOk());
  Expected<ImuCsvReader> imu = seq->openImu();
  ASSERT_TRUE(imu.isOk());
  ImuSample s;
  const std::size_t first = firstAtOrAfter(recorded, sim.trajectory().startNs());
  std::size_t k = first;
  for (;;) {
    Expected<bool> got = imu.value().next(&s);
    ASSERT_TRUE(got.isOk()) << got.status().toString();
    if (!*got) break;
    ASSERT_EQ(s.t_ns, recorded[k].t_ns);
    EXPECT_EQ(s.gyro, recorded[k].gyro);  // written with round-trip precision
    EXPECT_EQ(s.acc, recorded[k].acc);
    ++k;
  }
  EXPECT_EQ(k, first + 400);
  Expected<ImuSensorInfo> info = seq->imuInfo();
  ASSERT_TRUE(info.isOk());
  EXPECT_EQ(info->gyro_noise_density, 1.6968e-4);
  EXPECT_EQ(info->acc_noise_density, 2.0e-3);
  EXPECT_EQ(info->gyro_random_walk, 1.9393e-5);
  EXPECT_EQ(info->acc_random_walk, 3.0e-3);
}

TEST_F(SimulatorRecorded, ARecordingOnAnotherClockIsAnErrorNamingTheFile) {
  std::vector<ImuSample> recorded;
  const std::string imu_path = write("imu0.csv", imuCsv(1000000000000LL, &recorded));
  const std::string truth_path = write("truth.csv", stateCsv());
  Expected<Simulator> made = simulateRecording(truth_path, imu_path, SimulatorConfig(), 3, 0.0);
  ASSERT_FALSE(made.isOk());
  EXPECT_EQ(made.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(made.status().message().find(imu_path), std::string::npos) << made.status().message();
  EXPECT_NE(made.status().message().find("does not overlap"), std::string::npos);
}

TEST_F(SimulatorRecorded, PosesOnlyGiveZeroBiases) {
  std::vector<ImuSample> recorded;
  const std::string imu_path = write("imu0.csv", imuCsv(0, &recorded));
  std::ostringstream tum;
  tum.precision(17);
  for (int k = 0; k <= 200; ++k) {
    const Expected<Pose3> T = proceduralPose("circle", k * 0.05);
    const Eigen::Quaterniond q = T->rotation().quaternion();
    tum << static_cast<double>(kStart) * 1e-9 + k * 0.05 << " " << T->translation().x() << " "
        << T->translation().y() << " " << T->translation().z() << " " << q.x() << " " << q.y()
        << " " << q.z() << " " << q.w() << "\n";
  }
  const std::string truth_path = write("truth.txt", tum.str());
  bool poses_only = false;
  Expected<Simulator> made =
      simulateRecording(truth_path, imu_path, SimulatorConfig(), 3, 1.0, &poses_only);
  ASSERT_TRUE(made.isOk()) << made.status().toString();
  EXPECT_TRUE(poses_only);
  Simulator sim = std::move(made).value();
  SimulationStep step;
  ASSERT_TRUE(sim.next(&step));
  EXPECT_TRUE(step.state.bias_gyro.isZero(0.0));
  EXPECT_TRUE(step.state.bias_acc.isZero(0.0));
  EXPECT_NE(sim.groundTruthComment().find("zero biases"), std::string::npos);
}

}  // namespace
}  // namespace canopy::datasets
