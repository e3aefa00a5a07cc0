// Real data: the EuRoC IMU parameter files as shipped (EuRoC sensor.yaml, OpenVINS's Kalibr
// imu chain), and preintegration of the real V1_02_medium IMU against the full-state ground
// truth: 0.5 s windows with the ground-truth biases, the prediction compared with the ground
// truth at the window end, normalized by the propagated covariance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/data_path.h"
#include "vio/imu/imu_params.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {
namespace {

constexpr const char* kEurocImuYaml = "kimera_micro_euroc/mav0/imu0/sensor.yaml";
constexpr const char* kKalibrYaml = "openvins_config_euroc/kalibr_imu_chain.yaml";
constexpr const char* kGroundTruth = "openvins_euroc_mav/V1_02_medium.csv";
constexpr const char* kImu = "kimera_v102_excerpt/mav0/imu0/data.csv";

// Rows of a EuRoC csv: the timestamp [ns] and the other columns as doubles.
struct CsvRow {
  std::int64_t t_ns;
  std::vector<double> values;
};

std::vector<CsvRow> readCsv(const std::string& path, std::size_t columns) {
  std::vector<CsvRow> rows;
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ls(line);
    CsvRow row;
    ls >> row.t_ns;
    double x;
    while (ls >> x) row.values.push_back(x);
    EXPECT_EQ(row.values.size(), columns) << path << ": " << line;
    rows.push_back(std::move(row));
  }
  return rows;
}

TEST(ImuParamsRealData, LoadsEurocSensorYaml) {
  CANOPY_SKIP_IF_NO_DATA(kEurocImuYaml);
  const Expected<ImuParams> p = ImuParams::fromEurocYaml(test::dataPath(kEurocImuYaml));
  ASSERT_TRUE(p.isOk()) << p.status().toString();
  EXPECT_DOUBLE_EQ(p->gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(p->gyro_random_walk, 1.9393e-05);
  EXPECT_DOUBLE_EQ(p->accel_noise_density, 2.0e-3);
  EXPECT_DOUBLE_EQ(p->accel_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(p->rate_hz, 200.0);
  EXPECT_TRUE(p->T_b_s.isApprox(Pose3(), 0.0));
}

TEST(ImuParamsRealData, LoadsKalibrImuChain) {
  CANOPY_SKIP_IF_NO_DATA(kKalibrYaml);
  const Expected<ImuParams> p = ImuParams::fromKalibrYaml(test::dataPath(kKalibrYaml));
  ASSERT_TRUE(p.isOk()) << p.status().toString();
  EXPECT_DOUBLE_EQ(p->gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(p->accel_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(p->rate_hz, 200.0);
  const Expected<ImuParams> missing =
      ImuParams::fromKalibrYaml(test::dataPath(kKalibrYaml), "imu1");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
}

TEST(ImuPreintegrationRealData, V102WindowsAreConsistentWithTheNoiseModel) {
  CANOPY_SKIP_IF_NO_DATA(kGroundTruth);
  CANOPY_SKIP_IF_NO_DATA(kImu);
  CANOPY_SKIP_IF_NO_DATA(kEurocImuYaml);
  const Expected<ImuParams> params = ImuParams::fromEurocYaml(test::dataPath(kEurocImuYaml));
  ASSERT_TRUE(params.isOk()) << params.status().toString();
  const std::vector<CsvRow> gt = readCsv(test::dataPath(kGroundTruth), 16);
  const std::vector<CsvRow> imu_rows = readCsv(test::dataPath(kImu), 6);
  ASSERT_GT(gt.size(), 1000u);
  ASSERT_GT(imu_rows.size(), 1000u);
  std::vector<ImuSample> imu;
  for (const CsvRow& r : imu_rows) {
    ImuSample s;
    s.t_ns = r.t_ns;
    s.gyro = Eigen::Vector3d(r.values[0], r.values[1], r.values[2]);
    s.acc = Eigen::Vector3d(r.values[3], r.values[4], r.values[5]);
    imu.push_back(s);
  }
  // Ground truth: p, q (w x y z), v, gyro bias, accel bias.
  const auto state = [](const CsvRow& r) {
    const Eigen::Quaterniond q(r.values[3], r.values[4], r.values[5], r.values[6]);
    return NavState(Rot3(q), Eigen::Vector3d(r.values[0], r.values[1], r.values[2]),
                    Eigen::Vector3d(r.values[7], r.values[8], r.values[9]));
  };
  const auto bias = [](const CsvRow& r) {
    return ImuBias(Eigen::Vector3d(r.values[13], r.values[14], r.values[15]),
                   Eigen::Vector3d(r.values[10], r.values[11], r.values[12]));
  };

  // Non-overlapping windows of 100 ground-truth samples (0.5 s at 200 Hz) inside the IMU
  // excerpt; each predicted from the ground truth at its start with the ground-truth bias.
  struct Window {
    std::size_t a, b;
  };
  std::vector<Window> windows;
  for (std::size_t a = 0; a + 100 < gt.size(); a += 100) {
    if (gt[a].t_ns >= imu.front().t_ns && gt[a + 100].t_ns <= imu.back().t_ns) {
      windows.push_back({a, a + 100});
    }
  }
  ASSERT_GE(windows.size(), 70u);

  struct Stats {
    double nees = 0, rot = 0, pos = 0, vel = 0;  // mean NEES: 9-dim and per 3-dim block
    double rms_rot = 0, rms_pos = 0, rms_vel = 0;
    int n = 0;
  };
  // Over the windows with index parity `parity` (-1: all).
  const auto evaluate = [&](const ImuParams& p, int parity) {
    Stats s;
    ImuPreintegrator pim(p);
    for (std::size_t w = 0; w < windows.size(); ++w) {
      if (parity >= 0 && static_cast<int>(w % 2) != parity) continue;
      const CsvRow& ga = gt[windows[w].a];
      const CsvRow& gb = gt[windows[w].b];
      pim.reset(bias(ga));
      const Status st = pim.integrateInterval(imu, ga.t_ns, gb.t_ns, ImuInterpolation::kLinear);
      EXPECT_TRUE(st.isOk()) << st.toString();
      const NavState xa = state(ga), xb = state(gb);
      Vector9d r;
      pim.computeError(xa.pose(), xa.velocity(), xb.pose(), xb.velocity(), bias(ga), &r, nullptr,
                       nullptr, nullptr, nullptr, nullptr);
      const Matrix9d P = pim.navCovariance();
      s.nees += r.dot(P.ldlt().solve(r));
      s.rot += r.head<3>().dot(P.topLeftCorner<3, 3>().ldlt().solve(r.head<3>()));
      s.pos += r.segment<3>(3).dot(P.block<3, 3>(3, 3).ldlt().solve(r.segment<3>(3)));
      s.vel += r.segment<3>(6).dot(P.block<3, 3>(6, 6).ldlt().solve(r.segment<3>(6)));
      s.rms_rot += r.head<3>().squaredNorm();
      s.rms_pos += r.segment<3>(3).squaredNorm();
      s.rms_vel += r.segment<3>(6).squaredNorm();
      ++s.n;
    }
    for (double* x : {&s.nees, &s.rot, &s.pos, &s.vel}) *x /= s.n;
    for (double* x : {&s.rms_rot, &s.rms_pos, &s.rms_vel}) *x = std::sqrt(*x / s.n);
    return s;
  };
  const auto print = [](const char* what, const ImuParams& p, const Stats& s) {
    std::printf(
        "{\"test\": \"imu_realdata_v102\", \"noise\": \"%s\", \"accel_noise_density\": %.4g, "
        "\"gyro_noise_density\": %.4g, \"windows\": %d, \"window_s\": 0.5, "
        "\"mean_nees9\": %.3f, \"mean_nees_rot3\": %.3f, \"mean_nees_pos3\": %.3f, "
        "\"mean_nees_vel3\": %.3f, \"rms_rot_rad\": %.3g, \"rms_pos_m\": %.3g, "
        "\"rms_vel_mps\": %.3g}\n",
        what, p.accel_noise_density, p.gyro_noise_density, s.n, s.nees, s.rot, s.pos, s.vel,
        s.rms_rot, s.rms_pos, s.rms_vel);
  };

  // 1. The datasheet densities of sensor.yaml. On the flying MAV the IMU is much noisier than
  // its datasheet (motor vibration): the NEES is far above 9 (reported, not asserted).
  const Stats datasheet = evaluate(*params, -1);
  print("sensor.yaml", *params, datasheet);
  EXPECT_GT(datasheet.nees, 9.0);

  // 2. Consistency of the propagated covariance: the two white-noise densities are fitted on
  // the even windows (σ_g from the rotation block, σ_a from the velocity block, a few
  // fixed-point steps σ ← σ·√(NEES_block/3)), then the *odd* windows, which the fit never
  // saw, are checked: the full 9-dim NEES (which also depends on the position block and all
  // the cross-covariances, none of them fitted) must be within a factor of 3 of 9.
  ImuParams fitted = *params;
  for (int iter = 0; iter < 4; ++iter) {
    const Stats s = evaluate(fitted, 0);
    fitted.gyro_noise_density *= std::sqrt(s.rot / 3.0);
    fitted.accel_noise_density *= std::sqrt(s.vel / 3.0);
  }
  print("fitted on even windows", fitted, evaluate(fitted, 0));
  const Stats held_out = evaluate(fitted, 1);
  print("held-out odd windows", fitted, held_out);
  EXPECT_GT(held_out.nees, 3.0);
  EXPECT_LT(held_out.nees, 27.0);
  EXPECT_GT(held_out.pos, 1.0);
  EXPECT_LT(held_out.pos, 9.0);
}

}  // namespace
}  // namespace canopy::vio
