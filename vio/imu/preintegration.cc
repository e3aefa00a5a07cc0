#include "vio/imu/preintegration.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/common/check.h"

namespace canopy::vio {
namespace {

constexpr double kNsToS = 1e-9;

bool isPositiveFinite(double x) { return std::isfinite(x) && x > 0.0; }

std::string sampleName(const ImuSample& s) { return "IMU sample at t = " + std::to_string(s.t_ns); }

}  // namespace

ImuPreintegrator::ImuPreintegrator(const ImuParams& params, const ImuBias& bias_lin, Mode mode)
    : params_(params), mode_(mode) {
  const Status st = params_.validate();
  CANOPY_CHECK(st.isOk()) << st.toString();
  rotate_samples_ = !params_.T_b_s.rotation().isApprox(Rot3::identity(), 0.0);
  reset(bias_lin);
}

void ImuPreintegrator::reset(const ImuBias& bias_lin) {
  bias_lin_ = bias_lin;
  delta_R_ = Rot3::identity();
  delta_p_.setZero();
  delta_v_.setZero();
  delta_t_ = 0.0;
  num_samples_ = 0;
  dR_dbg_.setZero();
  dP_dba_.setZero();
  dP_dbg_.setZero();
  dV_dba_.setZero();
  dV_dbg_.setZero();
  cov_.setZero();
}

Status ImuPreintegrator::integrate(const Eigen::Vector3d& acc, const Eigen::Vector3d& gyro,
                                   double dt) {
  if (!isPositiveFinite(dt)) {
    return Status(StatusCode::kInvalidArgument,
                  "ImuPreintegrator::integrate: dt = " + std::to_string(dt) +
                      " s is not positive and finite");
  }
  if (!acc.allFinite() || !gyro.allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "ImuPreintegrator::integrate: a sample value is not finite (after " +
                      std::to_string(num_samples_) + " samples)");
  }
  integrateChecked(acc, gyro, dt);
  return Status::ok();
}

// One step of the delta update, the bias-Jacobian recursion (Forster Appendix B) and the
// error propagation of eq. (62) extended by the bias error (see the header).
//
// Forster's eq. (24) rotates the step's specific force with ΔR at the start of the step.
// That is first order: it misses ½·ΔR·(ω̂ × â)·dt² per step, which at 200 Hz with 1 rad/s of
// roll or pitch against the 9.8 m/s² of gravity accumulates to ~1 cm/s over 0.5 s, several
// times the accelerometer noise. Here the specific force is rotated with the attitude at the
// middle of the step, ΔR_m = ΔR·Exp(½ω̂dt), which makes the scheme second order (global error
// O(dt²)) at the price of a Jr(½ω̂dt) in the Jacobians:
//   Δp ← Δp + Δv·dt + ½·ΔR_m·â·dt²,  Δv ← Δv + ΔR_m·â·dt,  ΔR ← ΔR·Exp(ω̂dt).
// With ΔR(b + δ) = ΔR·Exp(J_R·δ_g): ΔR_m(b + δ) = ΔR_m·Exp(G·δ_g), G = Hᵀ·J_R - ½dt·Jr(½ω̂dt)·M,
// H = Exp(½ω̂dt), M = R_b_s, so ∂(ΔR_m·â)/∂b_g = -ΔR_m·hat(â)·G and ∂(ΔR_m·â)/∂b_a = -ΔR_m·M.
void ImuPreintegrator::integrateChecked(const Eigen::Vector3d& acc, const Eigen::Vector3d& gyro,
                                        double dt) {
  const double dt2 = dt * dt;
  // Body-frame, bias-corrected sample.
  Eigen::Vector3d a = acc - bias_lin_.acc;
  Eigen::Vector3d w = gyro - bias_lin_.gyro;
  if (rotate_samples_) {
    const Eigen::Matrix3d& M = params_.T_b_s.rotation().matrix();
    a = M * a;
    w = M * w;
  }
  const Eigen::Vector3d theta = w * dt;
  const Rot3 dR = Rot3::exp(theta);
  const Eigen::Matrix3d H = Rot3::exp(0.5 * theta).matrix();
  const Eigen::Matrix3d Rm = delta_R_.matrix() * H;  // attitude at mid-step
  Eigen::Matrix3d Jr = Rot3::rightJacobian(theta);
  Eigen::Matrix3d Jr_half = Rot3::rightJacobian(0.5 * theta);
  Eigen::Matrix3d RmM = Rm;  // ΔR_m·M
  if (rotate_samples_) {
    const Eigen::Matrix3d& M = params_.T_b_s.rotation().matrix();
    Jr = Jr * M;  // from here on Jr·M and Jr(½θ)·M
    Jr_half = Jr_half * M;
    RmM = Rm * M;
  }
  const Eigen::Matrix3d Rm_hat_a = Rm * Rot3::hat(a);
  const Eigen::Matrix3d Ht = H.transpose();
  const Eigen::Matrix3d dRt = dR.matrix().transpose();

  // Error-state transition A (9x9, order θ, p, v): R_true = ΔR·Exp(δθ) rotates the mid-step
  // force by -ΔR_m·hat(â)·Hᵀ·δθ.
  Matrix9d A = Matrix9d::Identity();
  A.block<3, 3>(0, 0) = dRt;
  A.block<3, 3>(3, 0) = -0.5 * dt2 * Rm_hat_a * Ht;
  A.block<3, 3>(3, 6) = dt * Eigen::Matrix3d::Identity();
  A.block<3, 3>(6, 0) = -dt * Rm_hat_a * Ht;

  // Measurement noise: discrete densities σ²/dt (eq. 51), mapped through Jr·M·dt and
  // (½ΔR_m·M·dt², ΔR_m·M·dt). Since M and ΔR_m are rotations and the noise is isotropic, the
  // mapped accelerometer blocks are multiples of the identity. (The gyro noise also turns ΔR_m
  // by ½Jr(½θ)·M·dt·η_g; its effect on Δv is O(dt²) smaller than the accelerometer's and is
  // left out.)
  const double var_g = params_.gyro_noise_density * params_.gyro_noise_density / dt;
  const double var_a = params_.accel_noise_density * params_.accel_noise_density / dt;
  const double var_int = params_.integration_sigma * params_.integration_sigma * dt;
  const Eigen::Matrix3d I3 = Eigen::Matrix3d::Identity();

  // Products on fixed-size copies of the blocks (Eigen's small-matrix kernels are much
  // faster on plain matrices than on blocks of the 15x15).
  const Matrix9d P_old = cov_.topLeftCorner<9, 9>();
  const Matrix9d AP = A * P_old;
  Matrix9d P;
  P.noalias() = AP * A.transpose();
  if (mode_ == Mode::kCombined) {
    // Bias coupling Bb (9x6, columns b_a, b_g): the step's direct dependence on the bias.
    const Eigen::Matrix3d dv_dbg_direct = (0.5 * dt) * Rm_hat_a * Jr_half;
    Eigen::Matrix<double, 9, 6> Bb = Eigen::Matrix<double, 9, 6>::Zero();
    Bb.block<3, 3>(0, 3) = -dt * Jr;
    Bb.block<3, 3>(3, 0) = -0.5 * dt2 * RmM;
    Bb.block<3, 3>(3, 3) = 0.5 * dt2 * dv_dbg_direct;
    Bb.block<3, 3>(6, 0) = -dt * RmM;
    Bb.block<3, 3>(6, 3) = dt * dv_dbg_direct;
    const Eigen::Matrix<double, 9, 6> C_old = cov_.topRightCorner<9, 6>();
    const Eigen::Matrix<double, 6, 6> S_old = cov_.bottomRightCorner<6, 6>();
    Eigen::Matrix<double, 9, 6> AC;
    AC.noalias() = A * C_old;
    Eigen::Matrix<double, 9, 6> C_new = AC;
    C_new.noalias() += Bb * S_old;
    P.noalias() += C_new * Bb.transpose();
    P.noalias() += Bb * AC.transpose();
    cov_.topRightCorner<9, 6>() = C_new;
    cov_.bottomLeftCorner<6, 9>() = C_new.transpose();
    const double var_bg = params_.gyro_random_walk * params_.gyro_random_walk * dt;
    const double var_ba = params_.accel_random_walk * params_.accel_random_walk * dt;
    cov_.block<3, 3>(9, 9).diagonal().array() += var_ba;
    cov_.block<3, 3>(12, 12).diagonal().array() += var_bg;
  }
  P.block<3, 3>(0, 0).noalias() += (var_g * dt2) * (Jr * Jr.transpose());
  P.block<3, 3>(3, 3) += (0.25 * var_a * dt2 * dt2 + var_int) * I3;
  P.block<3, 3>(3, 6) += (0.5 * var_a * dt2 * dt) * I3;
  P.block<3, 3>(6, 3) += (0.5 * var_a * dt2 * dt) * I3;
  P.block<3, 3>(6, 6) += (var_a * dt2) * I3;
  cov_.topLeftCorner<9, 9>() = 0.5 * (P + P.transpose());

  // Bias Jacobians, with the pre-step ΔR, ∂ΔR/∂b_g and ∂Δv/∂b.
  const Eigen::Matrix3d G = Ht * dR_dbg_ - (0.5 * dt) * Jr_half;
  const Eigen::Matrix3d dfdbg = -Rm_hat_a * G;  // ∂(ΔR_m·â)/∂b_g
  dP_dba_ += dt * dV_dba_ - (0.5 * dt2) * RmM;
  dP_dbg_ += dt * dV_dbg_ + (0.5 * dt2) * dfdbg;
  dV_dba_ -= dt * RmM;
  dV_dbg_ += dt * dfdbg;
  dR_dbg_ = dRt * dR_dbg_ - dt * Jr;

  const Eigen::Vector3d Ra = Rm * a;
  delta_p_ += dt * delta_v_ + (0.5 * dt2) * Ra;
  delta_v_ += dt * Ra;
  delta_R_ = delta_R_ * dR;
  delta_t_ += dt;
  ++num_samples_;
}

Status ImuPreintegrator::integrateInterval(const ImuSample* samples, std::size_t count,
                                           std::int64_t t_begin_ns, std::int64_t t_end_ns,
                                           ImuInterpolation interpolation) {
  if (t_end_ns <= t_begin_ns) {
    return Status(StatusCode::kInvalidArgument,
                  "ImuPreintegrator::integrateInterval: interval [" + std::to_string(t_begin_ns) +
                      ", " + std::to_string(t_end_ns) + "] ns is empty or reversed");
  }
  if (count < 2) {
    return Status(StatusCode::kFailedPrecondition,
                  "ImuPreintegrator::integrateInterval: " + std::to_string(count) +
                      " samples cannot cover [" + std::to_string(t_begin_ns) + ", " +
                      std::to_string(t_end_ns) + "] ns");
  }
  for (std::size_t k = 0; k < count; ++k) {
    if (!samples[k].acc.allFinite() || !samples[k].gyro.allFinite()) {
      return Status(StatusCode::kInvalidArgument, "ImuPreintegrator::integrateInterval: " +
                                                      sampleName(samples[k]) + " is not finite");
    }
    if (k > 0 && samples[k].t_ns <= samples[k - 1].t_ns) {
      return Status(StatusCode::kInvalidArgument,
                    "ImuPreintegrator::integrateInterval: time goes backwards or repeats: " +
                        sampleName(samples[k]) +
                        " follows t = " + std::to_string(samples[k - 1].t_ns));
    }
  }
  if (samples[0].t_ns > t_begin_ns || samples[count - 1].t_ns < t_end_ns) {
    return Status(StatusCode::kFailedPrecondition,
                  "ImuPreintegrator::integrateInterval: samples [" +
                      std::to_string(samples[0].t_ns) + ", " +
                      std::to_string(samples[count - 1].t_ns) + "] ns do not cover [" +
                      std::to_string(t_begin_ns) + ", " + std::to_string(t_end_ns) + "] ns");
  }
  // The last sample at or before t_begin: its interval contains t_begin.
  const ImuSample* first =
      std::upper_bound(samples, samples + count, t_begin_ns,
                       [](std::int64_t t, const ImuSample& s) { return t < s.t_ns; }) -
      1;
  for (const ImuSample* s = first; s + 1 < samples + count && s->t_ns < t_end_ns; ++s) {
    const ImuSample& next = *(s + 1);
    const std::int64_t a = std::max(s->t_ns, t_begin_ns);
    const std::int64_t b = std::min(next.t_ns, t_end_ns);
    const double dt = static_cast<double>(b - a) * kNsToS;
    if (interpolation == ImuInterpolation::kZeroOrderHold) {
      integrateChecked(s->acc, s->gyro, dt);
    } else {
      // Signal at the midpoint of [a, b]: weight of `next` at (a + b)/2.
      const double span = static_cast<double>(next.t_ns - s->t_ns);
      const double u = (0.5 * static_cast<double>(a + b) - static_cast<double>(s->t_ns)) / span;
      integrateChecked((1.0 - u) * s->acc + u * next.acc, (1.0 - u) * s->gyro + u * next.gyro, dt);
    }
  }
  return Status::ok();
}

Rot3 ImuPreintegrator::correctedDeltaR(const ImuBias& bias) const {
  return delta_R_ * Rot3::exp(dR_dbg_ * (bias.gyro - bias_lin_.gyro));
}

Eigen::Vector3d ImuPreintegrator::correctedDeltaP(const ImuBias& bias) const {
  return delta_p_ + dP_dba_ * (bias.acc - bias_lin_.acc) + dP_dbg_ * (bias.gyro - bias_lin_.gyro);
}

Eigen::Vector3d ImuPreintegrator::correctedDeltaV(const ImuBias& bias) const {
  return delta_v_ + dV_dba_ * (bias.acc - bias_lin_.acc) + dV_dbg_ * (bias.gyro - bias_lin_.gyro);
}

NavState ImuPreintegrator::predict(const NavState& state_i, const ImuBias& bias_i) const {
  const Rot3& R_i = state_i.attitude();
  const Eigen::Vector3d& g = params_.gravity_w;
  const double dt = delta_t_;
  const Eigen::Vector3d p_j = state_i.position() + dt * state_i.velocity() + (0.5 * dt * dt) * g +
                              R_i * correctedDeltaP(bias_i);
  const Eigen::Vector3d v_j = state_i.velocity() + dt * g + R_i * correctedDeltaV(bias_i);
  return NavState(R_i * correctedDeltaR(bias_i), p_j, v_j);
}

// Derivations (right perturbations R ← R·Exp(ε), p ← p + R·ρ, v ← v + δv, b ← b + δb):
//   E = ΔR(b)ᵀR_iᵀR_j = Exp(r_θ).
//   R_i: E ← ΔRᵀExp(-ε)ΔR·E = E·Exp(-R_jᵀR_i·ε), so ∂r_θ/∂ε_i = -Jr⁻¹(r_θ)·R_jᵀR_i.
//   R_j: E ← E·Exp(ε), so ∂r_θ/∂ε_j = Jr⁻¹(r_θ).
//   b_g: ΔR(b + δ) = ΔR(b)·Exp(Jr(φ)·∂ΔR/∂b_g·δ) with φ = ∂ΔR/∂b_g·(b_g - b̄_g), so
//        ∂r_θ/∂b_g = -Jr⁻¹(r_θ)·Eᵀ·Jr(φ)·∂ΔR/∂b_g (Forster eq. (44) and Appendix C).
//   R_iᵀq ← Exp(-ε)R_iᵀq ≈ R_iᵀq + hat(R_iᵀq)·ε gives the rotation columns of r_p and r_v.
void ImuPreintegrator::computeError(
    const Pose3& T_w_i, const Eigen::Vector3d& v_i, const Pose3& T_w_j, const Eigen::Vector3d& v_j,
    const ImuBias& bias_i, Vector9d* r, Eigen::Matrix<double, 9, 6>* d_r_d_T_i,
    Eigen::Matrix<double, 9, 3>* d_r_d_v_i, Eigen::Matrix<double, 9, 6>* d_r_d_T_j,
    Eigen::Matrix<double, 9, 3>* d_r_d_v_j, Eigen::Matrix<double, 9, 6>* d_r_d_b_i) const {
  const Eigen::Vector3d dba = bias_i.acc - bias_lin_.acc;
  const Eigen::Vector3d dbg = bias_i.gyro - bias_lin_.gyro;
  const Eigen::Vector3d phi = dR_dbg_ * dbg;
  const Eigen::Matrix3d dR_hat = delta_R_.matrix() * Rot3::exp(phi).matrix();
  const Eigen::Vector3d dp_hat = delta_p_ + dP_dba_ * dba + dP_dbg_ * dbg;
  const Eigen::Vector3d dv_hat = delta_v_ + dV_dba_ * dba + dV_dbg_ * dbg;

  const Eigen::Matrix3d& R_i = T_w_i.rotation().matrix();
  const Eigen::Matrix3d& R_j = T_w_j.rotation().matrix();
  const Eigen::Matrix3d R_it = R_i.transpose();
  const Eigen::Vector3d& g = params_.gravity_w;
  const double dt = delta_t_;
  const Eigen::Vector3d q_p =
      T_w_j.translation() - T_w_i.translation() - dt * v_i - (0.5 * dt * dt) * g;
  const Eigen::Vector3d q_v = v_j - v_i - dt * g;
  const Eigen::Vector3d Rq_p = R_it * q_p;
  const Eigen::Vector3d Rq_v = R_it * q_v;

  const Eigen::Matrix3d E = dR_hat.transpose() * R_it * R_j;
  const Eigen::Vector3d r_theta = Rot3(E).log();
  r->segment<3>(0) = r_theta;
  r->segment<3>(3) = Rq_p - dp_hat;
  r->segment<3>(6) = Rq_v - dv_hat;

  if (d_r_d_T_i == nullptr && d_r_d_v_i == nullptr && d_r_d_T_j == nullptr &&
      d_r_d_v_j == nullptr && d_r_d_b_i == nullptr) {
    return;
  }
  const Eigen::Matrix3d Jr_inv = Rot3::rightJacobianInverse(r_theta);
  if (d_r_d_T_i != nullptr) {
    d_r_d_T_i->setZero();
    d_r_d_T_i->block<3, 3>(0, 0) = -Jr_inv * R_j.transpose() * R_i;
    d_r_d_T_i->block<3, 3>(3, 0) = Rot3::hat(Rq_p);
    d_r_d_T_i->block<3, 3>(3, 3) = -Eigen::Matrix3d::Identity();
    d_r_d_T_i->block<3, 3>(6, 0) = Rot3::hat(Rq_v);
  }
  if (d_r_d_v_i != nullptr) {
    d_r_d_v_i->block<3, 3>(0, 0).setZero();
    d_r_d_v_i->block<3, 3>(3, 0) = -dt * R_it;
    d_r_d_v_i->block<3, 3>(6, 0) = -R_it;
  }
  if (d_r_d_T_j != nullptr) {
    d_r_d_T_j->setZero();
    d_r_d_T_j->block<3, 3>(0, 0) = Jr_inv;
    d_r_d_T_j->block<3, 3>(3, 3) = R_it * R_j;
  }
  if (d_r_d_v_j != nullptr) {
    d_r_d_v_j->block<6, 3>(0, 0).setZero();
    d_r_d_v_j->block<3, 3>(6, 0) = R_it;
  }
  if (d_r_d_b_i != nullptr) {
    d_r_d_b_i->block<3, 3>(0, 0).setZero();
    d_r_d_b_i->block<3, 3>(0, 3) = -Jr_inv * E.transpose() * Rot3::rightJacobian(phi) * dR_dbg_;
    d_r_d_b_i->block<3, 3>(3, 0) = -dP_dba_;
    d_r_d_b_i->block<3, 3>(3, 3) = -dP_dbg_;
    d_r_d_b_i->block<3, 3>(6, 0) = -dV_dba_;
    d_r_d_b_i->block<3, 3>(6, 3) = -dV_dbg_;
  }
}

}  // namespace canopy::vio
