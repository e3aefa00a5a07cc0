#include "vio/tools/imu_noise.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace canopy::vio {
namespace {

// Densities the unit-covariance preintegrators give the terms they leave out: their share of a
// covariance is 1e-24 of the unit term's, far below double precision of the sums.
constexpr double kOff = 1e-12;

// The four unit-density parameter sets, in the order gyro white, acc white, gyro walk, acc walk.
std::array<ImuParams, 4> unitParams(const ImuNoiseOptions& options) {
  std::array<ImuParams, 4> p;
  for (int k = 0; k < 4; ++k) {
    p[k].gravity_w = options.gravity_w;
    p[k].gyro_noise_density = k == 0 ? 1.0 : kOff;
    p[k].accel_noise_density = k == 1 ? 1.0 : kOff;
    p[k].gyro_random_walk = k == 2 ? 1.0 : kOff;
    p[k].accel_random_walk = k == 3 ? 1.0 : kOff;
  }
  return p;
}

// Least squares min Σ w_l (m_l − a_lᵀx)² over x ≥ 0 (three unknowns): every subset of free
// unknowns is solved from the normal equations, the best feasible one kept.
struct Nnls3 {
  Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double mm = 0.0;  // Σ w m²

  void add(const Eigen::Vector3d& a, double m, double w) {
    N += w * a * a.transpose();
    b += w * m * a;
    mm += w * m * m;
  }
  Eigen::Vector3d solve() const {
    Eigen::Vector3d best = Eigen::Vector3d::Zero();
    double best_cost = mm;  // x = 0
    for (int mask = 1; mask < 8; ++mask) {
      Eigen::Matrix3d Ns = Eigen::Matrix3d::Identity();
      Eigen::Vector3d bs = Eigen::Vector3d::Zero();
      for (int r = 0; r < 3; ++r) {
        if (!(mask & (1 << r))) continue;
        bs[r] = b[r];
        for (int c = 0; c < 3; ++c) {
          if (mask & (1 << c)) Ns(r, c) = N(r, c);
        }
      }
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(Ns);
      if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) continue;
      const Eigen::Vector3d x = ldlt.solve(bs);
      if (!x.allFinite() || (x.array() < 0.0).any()) continue;
      const double cost = mm - 2.0 * b.dot(x) + x.dot(N * x);
      if (cost < best_cost) {
        best_cost = cost;
        best = x;
      }
    }
    return best;
  }
};

// The residuals and unit covariances of the windows of one length.
Expected<ImuNoiseWindows> windowsOfLength(const std::vector<ImuSample>& imu,
                                          const std::vector<datasets::GroundTruthState>& truth,
                                          double length_s, const ImuNoiseOptions& options) {
  ImuNoiseWindows w;
  w.length_s = length_s;
  const auto length_ns = static_cast<std::int64_t>(std::llround(length_s * 1e9));
  const auto max_gap_ns = static_cast<std::int64_t>(options.max_sample_gap_s * 1e9);
  const std::array<ImuParams, 4> params = unitParams(options);
  std::array<ImuPreintegrator, 4> pre = {ImuPreintegrator(params[0]), ImuPreintegrator(params[1]),
                                         ImuPreintegrator(params[2]), ImuPreintegrator(params[3])};
  const auto by_time = [](const datasets::GroundTruthState& s, std::int64_t t) {
    return s.t_ns < t;
  };
  const auto sample_before = [](std::int64_t t, const ImuSample& s) { return t < s.t_ns; };
  const auto sample_after = [](const ImuSample& s, std::int64_t t) { return s.t_ns < t; };
  auto i = std::lower_bound(truth.begin(), truth.end(), imu.front().t_ns, by_time);
  while (i != truth.end()) {
    const auto j = std::lower_bound(i, truth.end(), i->t_ns + length_ns, by_time);
    if (j == truth.end() || j->t_ns > imu.back().t_ns) break;
    // The samples covering [t_i, t_j]: the last at or before t_i to the first at or after t_j.
    const auto a = std::upper_bound(imu.begin(), imu.end(), i->t_ns, sample_before) - 1;
    const auto b = std::lower_bound(a, imu.end(), j->t_ns, sample_after);
    bool gap = false;
    for (auto s = a; s != b; ++s) gap = gap || (s + 1)->t_ns - s->t_ns > max_gap_ns;
    if (!gap) {
      const ImuBias bias(i->bias_acc, i->bias_gyro);
      for (ImuPreintegrator& p : pre) {
        p.reset(bias);
        const Status st = p.integrateInterval(&*a, static_cast<std::size_t>(b - a) + 1, i->t_ns,
                                              j->t_ns, options.interpolation);
        if (!st.isOk()) return st;
      }
      Vector9d r;
      pre[0].computeError(i->T_w_b, i->v_w, j->T_w_b, j->v_w, bias, &r, nullptr, nullptr, nullptr,
                          nullptr, nullptr);
      w.rot_sq_mean += r.head<3>().squaredNorm();
      w.vel_sq_mean += r.tail<3>().squaredNorm();
      const auto rot = [&](int k) { return pre[k].covariance().block<3, 3>(0, 0).trace(); };
      const auto vel = [&](int k) { return pre[k].covariance().block<3, 3>(6, 6).trace(); };
      w.rot_gyro_white += rot(0);
      w.rot_gyro_walk += rot(2);
      w.vel_acc_white += vel(1);
      w.vel_acc_walk += vel(3);
      w.vel_gyro_white += vel(0);
      w.vel_gyro_walk += vel(2);
      ++w.windows;
    }
    i = j;
  }
  if (w.windows < 10) {
    return Status(StatusCode::kInvalidArgument,
                  "windows of " + std::to_string(length_s) + " s: only " +
                      std::to_string(w.windows) +
                      " inside the IMU's span and without a gap (at least 10 needed)");
  }
  const double n = w.windows;
  for (double* v : {&w.rot_sq_mean, &w.vel_sq_mean, &w.rot_gyro_white, &w.rot_gyro_walk,
                    &w.vel_acc_white, &w.vel_acc_walk, &w.vel_gyro_white, &w.vel_gyro_walk}) {
    *v /= n;
  }
  w.gyro_density_alone = std::sqrt(w.rot_sq_mean / w.rot_gyro_white);
  w.acc_density_alone = std::sqrt(w.vel_sq_mean / w.vel_acc_white);
  return w;
}

// The longest stretch of the ground truth slower than the threshold, if long enough.
AllanResult staticSegment(const std::vector<datasets::GroundTruthState>& truth,
                          const ImuNoiseOptions& options) {
  AllanResult best;
  std::size_t start = 0;
  bool in = false;
  for (std::size_t k = 0; k <= truth.size(); ++k) {
    const bool still = k < truth.size() && truth[k].v_w.norm() < options.static_max_speed_mps;
    if (still && !in) {
      start = k;
      in = true;
    } else if (!still && in) {
      in = false;
      const std::int64_t b = truth[start].t_ns, e = truth[k - 1].t_ns;
      if (e - b > best.end_ns - best.begin_ns) {
        best.begin_ns = b;
        best.end_ns = e;
      }
    }
  }
  best.found = static_cast<double>(best.end_ns - best.begin_ns) * 1e-9 >= options.static_min_s;
  return best;
}

// The white-noise density of one axis by the overlapping Allan deviation: the median of
// σ(τ)·√τ over the τ = m·dt in [min_tau, max_tau] (m doubling).
double allanDensity(const std::vector<double>& theta, double dt, const ImuNoiseOptions& options) {
  const std::size_t n = theta.size() - 1;  // samples
  std::vector<double> densities;
  for (std::size_t m = 1; 4 * m <= n; m *= 2) {
    const double tau = static_cast<double>(m) * dt;
    if (tau < options.allan_min_tau_s || tau > options.allan_max_tau_s) continue;
    double sum = 0.0;
    for (std::size_t k = 0; k + 2 * m <= n; ++k) {
      const double d = theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k];
      sum += d * d;
    }
    const double avar = sum / (2.0 * tau * tau * static_cast<double>(n - 2 * m + 1));
    densities.push_back(std::sqrt(avar * tau));
  }
  if (densities.empty()) return 0.0;
  std::sort(densities.begin(), densities.end());
  return densities[densities.size() / 2];
}

void allanDeviation(const std::vector<ImuSample>& imu, const ImuNoiseOptions& options,
                    AllanResult* allan) {
  const auto from = std::lower_bound(imu.begin(), imu.end(), allan->begin_ns,
                                     [](const ImuSample& s, std::int64_t t) { return s.t_ns < t; });
  const auto to = std::upper_bound(from, imu.end(), allan->end_ns,
                                   [](std::int64_t t, const ImuSample& s) { return t < s.t_ns; });
  allan->samples = static_cast<int>(to - from);
  if (allan->samples < 8) {
    allan->found = false;
    return;
  }
  const double dt = static_cast<double>((to - 1)->t_ns - from->t_ns) * 1e-9 / (allan->samples - 1);
  std::vector<double> theta(static_cast<std::size_t>(allan->samples) + 1);
  for (int axis = 0; axis < 6; ++axis) {
    theta[0] = 0.0;
    std::size_t k = 0;
    for (auto s = from; s != to; ++s, ++k) {
      theta[k + 1] = theta[k] + (axis < 3 ? s->gyro[axis] : s->acc[axis - 3]) * dt;
    }
    const double d = allanDensity(theta, dt, options);
    if (axis < 3) {
      allan->gyro_axes[axis] = d;
    } else {
      allan->accel_axes[axis - 3] = d;
    }
  }
  allan->gyro_noise_density = allan->gyro_axes.mean();
  allan->accel_noise_density = allan->accel_axes.mean();
}

}  // namespace

Expected<ImuNoiseEstimate> estimateImuNoise(const std::vector<datasets::ImuSample>& imu_in,
                                            const std::vector<datasets::GroundTruthState>& truth,
                                            const ImuNoiseOptions& options) {
  if (imu_in.size() < 2 || truth.size() < 2) {
    return Status(StatusCode::kInvalidArgument,
                  "the IMU and the ground truth need at least two rows each");
  }
  std::vector<ImuSample> imu(imu_in.size());
  for (std::size_t k = 0; k < imu.size(); ++k) {
    imu[k].t_ns = imu_in[k].t_ns;
    imu[k].acc = imu_in[k].acc;
    imu[k].gyro = imu_in[k].gyro;
  }
  ImuNoiseEstimate e;
  Nnls3 rot, vel;
  for (double length : options.window_lengths_s) {
    if (!(length > 0.0) || !std::isfinite(length)) {
      return Status(StatusCode::kInvalidArgument,
                    "a window length of " + std::to_string(length) + " s: must be positive");
    }
    Expected<ImuNoiseWindows> w = windowsOfLength(imu, truth, length, options);
    if (!w.isOk()) return w.status();
    e.lengths.push_back(*w);
  }
  for (const ImuNoiseWindows& w : e.lengths) {
    rot.add(Eigen::Vector3d(w.rot_gyro_white, w.rot_gyro_walk, 1.0), w.rot_sq_mean,
            1.0 / (w.rot_sq_mean * w.rot_sq_mean));
  }
  const Eigen::Vector3d xr = rot.solve();
  for (const ImuNoiseWindows& w : e.lengths) {
    const double m = w.vel_sq_mean - xr[0] * w.vel_gyro_white - xr[1] * w.vel_gyro_walk;
    vel.add(Eigen::Vector3d(w.vel_acc_white, w.vel_acc_walk, 1.0), m,
            1.0 / (w.vel_sq_mean * w.vel_sq_mean));
  }
  const Eigen::Vector3d xv = vel.solve();
  e.gyro_noise_density = std::sqrt(xr[0]);
  e.gyro_random_walk = std::sqrt(xr[1]);
  e.rot_truth_floor = xr[2];
  e.accel_noise_density = std::sqrt(xv[0]);
  e.accel_random_walk = std::sqrt(xv[1]);
  e.vel_truth_floor = xv[2];
  e.allan = staticSegment(truth, options);
  if (e.allan.found) allanDeviation(imu, options, &e.allan);
  for (const auto& [name, value] : {std::pair<const char*, double>{"gyro noise density", xr[0]},
                                    {"gyro random walk", xr[1]},
                                    {"accelerometer noise density", xv[0]},
                                    {"accelerometer random walk", xv[1]}}) {
    if (!(value > 0.0)) {
      return Status(StatusCode::kInvalidArgument,
                    std::string("the fit leaves the ") + name +
                        " at zero: the windows do not show it (try other window lengths)");
    }
  }
  return e;
}

std::string sensorYamlFragment(const ImuNoiseEstimate& e, const std::string& comment) {
  std::ostringstream os;
  os.precision(4);
  os << std::scientific;
  os << "# " << comment << "\n";
  os << "# preintegrated windows of";
  for (const ImuNoiseWindows& w : e.lengths) os << " " << std::defaultfloat << w.length_s;
  os << " s (" << std::scientific;
  int windows = 0;
  for (const ImuNoiseWindows& w : e.lengths) windows += w.windows;
  os << std::defaultfloat << windows << " windows); ground-truth floor: rotation "
     << std::sqrt(e.rot_truth_floor / 3.0) << " rad, velocity "
     << std::sqrt(e.vel_truth_floor / 3.0) << " m/s per axis\n"
     << std::scientific;
  if (e.allan.found) {
    os << "# Allan deviation on the static segment " << e.allan.begin_ns << ".." << e.allan.end_ns
       << " ns (" << e.allan.samples << " samples): gyroscope " << e.allan.gyro_noise_density
       << ", accelerometer " << e.allan.accel_noise_density << "\n";
  } else {
    os << "# no static segment in the ground truth: no Allan deviation\n";
  }
  os << "gyroscope_noise_density: " << e.gyro_noise_density << "     # [ rad / s / sqrt(Hz) ]\n"
     << "gyroscope_random_walk: " << e.gyro_random_walk << "       # [ rad / s^2 / sqrt(Hz) ]\n"
     << "accelerometer_noise_density: " << e.accel_noise_density << " # [ m / s^2 / sqrt(Hz) ]\n"
     << "accelerometer_random_walk: " << e.accel_random_walk << "   # [ m / s^3 / sqrt(Hz) ]\n";
  return os.str();
}

}  // namespace canopy::vio
