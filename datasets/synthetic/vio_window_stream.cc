#include "datasets/synthetic/vio_window_stream.h"

#include <algorithm>
#include <cmath>

#include "core/graph/prior_factor.h"
#include "core/manifold/rot3.h"

namespace canopy {
namespace {

Eigen::Matrix3d hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

double gauss(std::mt19937& rng) { return std::normal_distribution<double>(0.0, 1.0)(rng); }

Eigen::Vector3d gauss3(std::mt19937& rng, double sigma) {
  return Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)) * sigma;
}

}  // namespace

StateBetweenFactor::StateBetweenFactor(const std::array<Key, 6>& keys, const Pose3& T_i_j,
                                       const Eigen::Vector3d& dv, NoiseModel noise)
    : FixedSizeFactor(keys, std::move(noise)), T_i_j_(T_i_j), dv_(dv) {}

bool StateBetweenFactor::evaluate(const Pose3& T_w_i, const Eigen::Vector3d& v_i,
                                  const ImuBias& b_i, const Pose3& T_w_j,
                                  const Eigen::Vector3d& v_j, const ImuBias& b_j, Residual* r,
                                  Jp* d_T_i, Jv* d_v_i, Jb* d_b_i, Jp* d_T_j, Jv* d_v_j,
                                  Jb* d_b_j) const {
  // Pose part as BetweenFactor<Pose3>: e = T_i⁻¹T_j, r = Log(Z⁻¹e), dr/de = Jr⁻¹(r),
  // de/dT_j = I, de/dT_i = -Ad(e⁻¹).
  const Pose3 e = T_w_i.inverse() * T_w_j;
  const Pose3::Tangent rp = e.boxminus(T_i_j_);
  r->head<6>() = rp;
  r->segment<3>(6) = v_j - v_i - dv_;
  r->tail<6>() = b_j.boxminus(b_i);
  if (d_T_i != nullptr || d_T_j != nullptr) {
    const Pose3::Jacobian d_r_d_e = Pose3::rightJacobianInverse(rp);
    if (d_T_i != nullptr) {
      d_T_i->setZero();
      d_T_i->topRows<6>() = -d_r_d_e * e.inverse().adjoint();
    }
    if (d_T_j != nullptr) {
      d_T_j->setZero();
      d_T_j->topRows<6>() = d_r_d_e;
    }
  }
  if (d_v_i != nullptr) {
    d_v_i->setZero();
    d_v_i->middleRows<3>(6) = -Eigen::Matrix3d::Identity();
  }
  if (d_v_j != nullptr) {
    d_v_j->setZero();
    d_v_j->middleRows<3>(6) = Eigen::Matrix3d::Identity();
  }
  if (d_b_i != nullptr) {
    d_b_i->setZero();
    d_b_i->bottomRows<6>() = -Eigen::Matrix<double, 6, 6>::Identity();
  }
  if (d_b_j != nullptr) {
    d_b_j->setZero();
    d_b_j->bottomRows<6>() = Eigen::Matrix<double, 6, 6>::Identity();
  }
  return true;
}

MultiPoseFactor::MultiPoseFactor(const std::vector<Key>& poses,
                                 const std::vector<Eigen::Vector3d>& measured, double sigma)
    : NonlinearFactor(poses, NoiseModel::unit(3 * static_cast<int>(measured.size()))),
      measured_(measured),
      inv_sigma_(1.0 / sigma) {
  CANOPY_CHECK(poses.size() == measured.size() + 1 && poses.size() >= 2)
      << "MultiPoseFactor: " << poses.size() << " poses, " << measured.size() << " measurements";
}

Status MultiPoseFactor::residual(const Values& values, Eigen::VectorXd* r,
                                 JacobianFactor* jac) const {
  const std::vector<Key>& k = keys();
  const Pose3* T0 = values.find<Pose3>(k[0]);
  if (T0 == nullptr)
    return Status(StatusCode::kNotFound, "MultiPoseFactor: no Pose3 for " + k[0].toString());
  const int m = static_cast<int>(measured_.size());
  if (jac != nullptr) {
    jac->reset(k, std::vector<int>(k.size(), 6), 3 * m);
    jac->matrix().setZero();
  }
  r->resize(3 * m);
  const Eigen::Matrix3d R0t = T0->rotation().matrix().transpose();
  for (int i = 0; i < m; ++i) {
    const Pose3* Ti = values.find<Pose3>(k[i + 1]);
    if (Ti == nullptr)
      return Status(StatusCode::kNotFound, "MultiPoseFactor: no Pose3 for " + k[i + 1].toString());
    const Eigen::Vector3d p = R0t * (Ti->translation() - T0->translation());
    r->segment<3>(3 * i) = inv_sigma_ * (p - measured_[i]);
    if (jac != nullptr) {
      // δ_0 = (ω0, ρ0): R0 → R0·Exp(ω0), t0 → t0 + R0·ρ0, so dp = hat(p)·ω0 - ρ0;
      // δ_m: t_m → t_m + R_m·ρ_m, so dp = R0ᵀR_m·ρ_m.
      jac->A(0).block<3, 3>(3 * i, 0) = inv_sigma_ * hat(p);
      jac->A(0).block<3, 3>(3 * i, 3) = -inv_sigma_ * Eigen::Matrix3d::Identity();
      jac->A(i + 1).block<3, 3>(3 * i, 3) = inv_sigma_ * R0t * Ti->rotation().matrix();
    }
  }
  if (!r->allFinite())
    return Status(StatusCode::kNonFinite, "MultiPoseFactor: residual not finite");
  return Status::ok();
}

Status MultiPoseFactor::error(const Values& values, double* error) const {
  Eigen::VectorXd r;
  CANOPY_RETURN_IF_ERROR(residual(values, &r, nullptr));
  *error = 0.5 * r.squaredNorm();
  return Status::ok();
}

Status MultiPoseFactor::linearize(const Values& values, JacobianFactor* out) const {
  Eigen::VectorXd r;
  CANOPY_RETURN_IF_ERROR(residual(values, &r, out));
  out->b() = -r;
  return Status::ok();
}

VioWindowStream::VioWindowStream(const VioWindowStreamOptions& options)
    : options_(options), rng_(options.seed) {
  CANOPY_CHECK(options.lag_keyframes >= 2 && options.min_span >= 2 &&
               options.max_span >= options.min_span)
      << "VioWindowStream: bad options";
}

std::int64_t VioWindowStream::lagNs() const {
  return static_cast<std::int64_t>(options_.lag_keyframes - 1) * options_.keyframe_period_ns;
}

Pose3 VioWindowStream::trueAt(double t) const {
  // A figure-eight-like loop at 1–2 m/s with gentle height and heading changes.
  const Eigen::Vector3d p(6.0 * std::sin(0.2 * t), 4.0 * std::sin(0.4 * t),
                          1.0 + 0.5 * std::sin(0.3 * t));
  const Eigen::Vector3d w(0.05 * std::sin(0.5 * t), 0.05 * std::cos(0.3 * t), 0.2 * t);
  return Pose3(Rot3::exp(w), p);
}

void VioWindowStream::extendTruth(int k) {
  const double dt = 1e-9 * static_cast<double>(options_.keyframe_period_ns);
  const double t = k * dt;
  truth_.push_back(trueAt(t));
  const double h = 1e-4;
  truth_v_.push_back((trueAt(t + h).translation() - trueAt(t - h).translation()) / (2 * h));
  const int keep = std::max(options_.lag_keyframes, options_.max_span) + 1;
  while (static_cast<int>(truth_.size()) > keep) {
    truth_.pop_front();
    truth_v_.pop_front();
    ++base_;
  }
}

std::unique_ptr<MultiPoseFactor> VioWindowStream::makeMultiPose(int first, int span) {
  std::vector<Key> poses;
  std::vector<Eigen::Vector3d> measured;
  const Pose3& T0 = truePose(first);
  for (int i = 0; i < span; ++i) {
    poses.push_back(X(first + i));
    if (i == 0) continue;
    const Eigen::Vector3d p =
        T0.rotation().matrix().transpose() * (truePose(first + i).translation() - T0.translation());
    measured.push_back(p + gauss3(rng_, options_.sigma_multi));
  }
  return std::make_unique<MultiPoseFactor>(poses, measured, options_.sigma_multi);
}

VioWindowStep VioWindowStream::next() {
  CANOPY_CHECK(pending_oldest_.empty()) << "VioWindowStream: acknowledge() the previous step";
  VioWindowStep step;
  const int k = ++k_;
  extendTruth(k);
  const std::int64_t t_ns = static_cast<std::int64_t>(k) * options_.keyframe_period_ns;
  const Pose3& T = truePose(k);
  const Pose3 T_init = T.boxplus([&] {
    Pose3::Tangent d;
    d << gauss3(rng_, 0.1 * options_.init_noise), gauss3(rng_, options_.init_noise);
    return d;
  }());
  (void)step.values.insert(X(k), T_init);
  (void)step.values.insert(V(k),
                           Eigen::Vector3d(truth_v_.back() + gauss3(rng_, options_.init_noise)));
  (void)step.values.insert(B(k), ImuBias());
  for (Key key : {X(k), V(k), B(k)}) step.timestamps[key] = t_ns;

  if (k == 0) {
    step.factors.emplace<PriorFactor<Pose3>>(X(0), T, NoiseModel::isotropic(6, 1e-3).value());
    step.factors.emplace<PriorFactor<Eigen::Vector3d>>(V(0), truth_v_.back(),
                                                       NoiseModel::isotropic(3, 1e-2).value());
    step.factors.emplace<PriorFactor<ImuBias>>(B(0), ImuBias(),
                                               NoiseModel::isotropic(6, 1e-2).value());
  } else {
    Pose3::Tangent noise;
    noise << gauss3(rng_, options_.sigma_rotation), gauss3(rng_, options_.sigma_translation);
    const Pose3 Z = (truePose(k - 1).inverse() * T).boxplus(noise);
    const Eigen::Vector3d dv =
        truth_v_.back() - truth_v_[truth_v_.size() - 2] + gauss3(rng_, options_.sigma_velocity);
    Eigen::Matrix<double, 15, 1> sigmas;
    sigmas << Eigen::Vector3d::Constant(options_.sigma_rotation),
        Eigen::Vector3d::Constant(options_.sigma_translation),
        Eigen::Vector3d::Constant(options_.sigma_velocity),
        Eigen::Matrix<double, 6, 1>::Constant(options_.sigma_bias);
    step.factors.emplace<StateBetweenFactor>(
        std::array<Key, 6>{X(k - 1), V(k - 1), B(k - 1), X(k), V(k), B(k)}, Z, dv,
        NoiseModel::diagonal(sigmas).value());
  }

  // Multi-pose factors whose oldest pose leaves the window in this update are removed now
  // (poses older than k - lag + 1 are marginalized); new ones keep the count.
  const int first_kept = std::max(0, k - options_.lag_keyframes + 1);
  std::vector<Live> kept;
  for (const Live& l : live_) {
    if (l.oldest < first_kept) {
      step.remove.push_back(l.slot);
    } else {
      kept.push_back(l);
    }
  }
  live_ = std::move(kept);
  const int available = k - first_kept + 1;
  if (available >= options_.min_span) {
    const int missing = options_.multi_pose_factors - static_cast<int>(live_.size());
    for (int i = 0; i < missing; ++i) {
      const int max_span = std::min(options_.max_span, available);
      const int span =
          options_.min_span +
          static_cast<int>(rng_() % static_cast<unsigned>(max_span - options_.min_span + 1));
      // End at the newest pose most of the time, like tracks that are still alive.
      const int last =
          rng_() % 4 == 0
              ? k - static_cast<int>(rng_() % static_cast<unsigned>(available - span + 1))
              : k;
      const int first = last - span + 1;
      pending_index_.push_back(static_cast<int>(step.factors.numSlots()));
      pending_oldest_.push_back(first);
      step.factors.add(makeMultiPose(first, span));
    }
  }
  if (pending_oldest_.empty()) pending_oldest_.push_back(-1);  // marks a step to acknowledge
  return step;
}

void VioWindowStream::acknowledge(const std::vector<FactorSlot>& new_factor_slots) {
  for (std::size_t i = 0; i < pending_index_.size(); ++i) {
    live_.push_back({pending_oldest_[i], new_factor_slots.at(pending_index_[i])});
  }
  pending_index_.clear();
  pending_oldest_.clear();
}

}  // namespace canopy
