#include "smart_factors/smart_stereo_factor.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "core/graph/factor_pool.h"

namespace canopy {
namespace {

SmartStereoFactor::State fromTriangulation(TriangulationStatus status) {
  switch (status) {
    case TriangulationStatus::kValid:
      return SmartStereoFactor::State::kValid;
    case TriangulationStatus::kDegenerate:
      return SmartStereoFactor::State::kDegenerate;
    case TriangulationStatus::kBehindCamera:
      return SmartStereoFactor::State::kBehindCamera;
    case TriangulationStatus::kOutlier:
      return SmartStereoFactor::State::kOutlier;
    case TriangulationStatus::kFarPoint:
      return SmartStereoFactor::State::kFarPoint;
  }
  return SmartStereoFactor::State::kDegenerate;
}

// Largest change of an entry of [R | t] (GTSAM's Pose3::equals tolerance).
double poseChange(const Pose3& a, const Pose3& b) {
  const double dR = (a.rotation().matrix() - b.rotation().matrix()).cwiseAbs().maxCoeff();
  const double dt = (a.translation() - b.translation()).cwiseAbs().maxCoeff();
  return std::max(dR, dt);
}

std::string keyList(const std::vector<Key>& keys) {
  std::string s;
  for (Key k : keys) s += " " + k.toString();
  return s;
}

const std::vector<Key> kNoKeys;
const std::vector<int> kNoDims;

}  // namespace

const char* toString(SmartStereoFactor::State state) {
  switch (state) {
    case SmartStereoFactor::State::kUntriangulated:
      return "untriangulated";
    case SmartStereoFactor::State::kValid:
      return "valid";
    case SmartStereoFactor::State::kDegenerate:
      return "degenerate";
    case SmartStereoFactor::State::kBehindCamera:
      return "behind camera";
    case SmartStereoFactor::State::kOutlier:
      return "outlier";
    case SmartStereoFactor::State::kFarPoint:
      return "far point";
  }
  return "unknown";
}

Expected<NoiseModel> observationNoise(const SmartStereoParams& params) {
  Expected<NoiseModel> noise = NoiseModel::isotropic(3, params.pixel_sigma);
  if (!noise.isOk()) {
    return Status(StatusCode::kInvalidArgument,
                  "SmartStereoFactor: pixel_sigma: " + noise.status().message());
  }
  if (params.robust.kind != RobustLoss::Kind::kNone) {
    noise = noise.value().withRobustLoss(params.robust);
    if (!noise.isOk()) {
      return Status(StatusCode::kInvalidArgument,
                    "SmartStereoFactor: robust loss: " + noise.status().message());
    }
  }
  return noise;
}

StereoMeasurement usedMeasurement(const StereoMeasurement& z, double min_disparity) {
  StereoMeasurement used = z;
  if (isMono(z) || !(z[0] - z[1] >= min_disparity)) {
    used[1] = std::numeric_limits<double>::quiet_NaN();
  }
  return used;
}

Expected<std::unique_ptr<SmartStereoFactor>> SmartStereoFactor::create(
    const std::vector<StereoObservation>& observations, const StereoCamera& camera,
    const SmartStereoParams& params) {
  Expected<NoiseModel> noise = observationNoise(params);
  if (!noise.isOk()) return noise.status();
  if (observations.empty()) {
    return Status(StatusCode::kInvalidArgument, "SmartStereoFactor: no observations");
  }
  for (std::size_t i = 0; i < observations.size(); ++i) {
    CANOPY_RETURN_IF_ERROR(checkObservation(observations, i, observations[i]));
  }
  std::vector<std::unique_ptr<SmartStereoFactor>>& pooled = pool();
  if (!pooled.empty()) {
    std::unique_ptr<SmartStereoFactor> f = std::move(pooled.back());
    pooled.pop_back();
    f->assign(observations, camera, params, std::move(noise).value());
    return f;
  }
  return std::unique_ptr<SmartStereoFactor>(
      new SmartStereoFactor(observations, camera, params, std::move(noise).value()));
}

std::vector<std::unique_ptr<SmartStereoFactor>>& SmartStereoFactor::pool() {
  return factorPool<SmartStereoFactor>();
}

void SmartStereoFactor::recycle(std::unique_ptr<NonlinearFactor> factor) {
  recycleIntoPool<SmartStereoFactor>(std::move(factor), kPoolCapacity);
}

int SmartStereoFactor::pooledFactors() { return static_cast<int>(pool().size()); }

Status SmartStereoFactor::checkObservation(const std::vector<StereoObservation>& observations,
                                           std::size_t count, const StereoObservation& o) {
  if (!std::isfinite(o.z[0]) || !std::isfinite(o.z[2])) {
    return Status(StatusCode::kInvalidArgument, "SmartStereoFactor: observation from " +
                                                    o.pose.toString() +
                                                    " has a non-finite u_left or v");
  }
  for (std::size_t j = 0; j < count; ++j) {
    if (observations[j].pose == o.pose) {
      return Status(StatusCode::kAlreadyExists, "SmartStereoFactor: pose " + o.pose.toString() +
                                                    " is observed twice (observations " +
                                                    std::to_string(j) + " and " +
                                                    std::to_string(count) + ")");
    }
  }
  return Status::ok();
}

Status SmartStereoFactor::addObservation(const StereoObservation& observation) {
  CANOPY_RETURN_IF_ERROR(checkObservation(observations_, observations_.size(), observation));
  saved_.state = state_;
  saved_.triangulation_state = triangulation_state_;
  saved_.point = point_;
  saved_.has_seed = has_seed_;
  saved_.T_w_c_triangulated.assign(T_w_c_triangulated_.begin(), T_w_c_triangulated_.end());
  saved_.valid = true;
  observations_.push_back(observation);
  appendKey(observation.pose);
  z_.push_back(usedMeasurement(observation.z, params_.triangulation.min_disparity));
  rows_ += isMono(z_.back()) ? 2 : 3;
  dims_.push_back(6);
  T_w_c_triangulated_.emplace_back();
  // The landmark seen once more barely moves: its next triangulation starts from here.
  has_seed_ = triangulation_state_ == State::kValid;
  state_ = State::kUntriangulated;
  triangulation_state_ = State::kUntriangulated;
  return Status::ok();
}

void SmartStereoFactor::undoAddObservation() {
  if (!saved_.valid) return;
  saved_.valid = false;
  observations_.pop_back();
  popKey();
  rows_ -= isMono(z_.back()) ? 2 : 3;
  z_.pop_back();
  dims_.pop_back();
  T_w_c_triangulated_.pop_back();
  state_ = saved_.state;
  triangulation_state_ = saved_.triangulation_state;
  point_ = saved_.point;
  has_seed_ = saved_.has_seed;
  std::copy(saved_.T_w_c_triangulated.begin(), saved_.T_w_c_triangulated.end(),
            T_w_c_triangulated_.begin());
}

Expected<std::unique_ptr<SmartStereoFactor>> SmartStereoFactor::withObservation(
    const StereoObservation& observation) const {
  std::vector<StereoObservation> more = observations_;
  more.push_back(observation);
  Expected<std::unique_ptr<SmartStereoFactor>> f = create(more, camera_, params_);
  // The landmark seen once more barely moves: its first triangulation starts from here.
  if (f.isOk() && triangulation_state_ == State::kValid) {
    (*f)->point_ = point_;
    (*f)->has_seed_ = true;
  }
  return f;
}

SmartStereoFactor::SmartStereoFactor(const std::vector<StereoObservation>& observations,
                                     const StereoCamera& camera, const SmartStereoParams& params,
                                     NoiseModel noise)
    : NonlinearFactor({}, noise), camera_(camera) {
  assign(observations, camera, params, std::move(noise));
}

void SmartStereoFactor::assign(const std::vector<StereoObservation>& observations,
                               const StereoCamera& camera, const SmartStereoParams& params,
                               NoiseModel noise) {
  reinitialize(std::move(noise));
  camera_ = camera;
  params_ = params;
  inv_sigma_ = 1.0 / params.pixel_sigma;
  const std::size_t capacity =
      std::max(observations.size(), static_cast<std::size_t>(std::max(params.view_capacity, 0)));
  reserveKeys(capacity);
  for (const StereoObservation& o : observations) appendKey(o.pose);
  observations_.reserve(capacity);
  observations_.assign(observations.begin(), observations.end());
  dims_.reserve(capacity);
  dims_.assign(observations.size(), 6);
  z_.reserve(capacity);
  z_.clear();
  rows_ = 0;
  for (const StereoObservation& o : observations) {
    z_.push_back(usedMeasurement(o.z, params_.triangulation.min_disparity));
    rows_ += isMono(z_.back()) ? 2 : 3;
  }
  T_w_c_triangulated_.reserve(capacity);
  T_w_c_triangulated_.assign(observations.size(), Pose3());
  state_ = State::kUntriangulated;
  triangulation_state_ = State::kUntriangulated;
  point_ = Eigen::Vector3d::Zero();
  has_seed_ = false;
  saved_.valid = false;
  saved_.state = State::kUntriangulated;
  saved_.triangulation_state = State::kUntriangulated;
  saved_.point = Eigen::Vector3d::Zero();
  saved_.has_seed = false;
  saved_.T_w_c_triangulated.reserve(capacity);
  saved_.T_w_c_triangulated.clear();
}

void SmartStereoFactor::addProjectionFactors(Key landmark, FactorGraph* graph) const {
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    graph->emplace<StereoProjectionFactor>(observations_[i].pose, landmark, z_[i], camera_,
                                           noiseModel());
  }
}

SmartStereoFactor::Scratch& SmartStereoFactor::scratch(int views) {
  thread_local Scratch s;
  const std::size_t m = static_cast<std::size_t>(views);
  s.T_w_b.resize(m);
  s.T_w_c.resize(m);
  s.blocks.resize(m);
  return s;
}

bool SmartStereoFactor::hasSchurForm() const {
  return params_.linearization == SmartStereoParams::Linearization::kHessian;
}

SmartStereoFactor::LinearForm SmartStereoFactor::linearForm() const {
  return params_.linearization == SmartStereoParams::Linearization::kHessian
             ? LinearForm::kHessian
             : LinearForm::kJacobian;
}

Status SmartStereoFactor::updateTriangulation(const Values& values) const {
  const int m = numViews();
  Scratch& s = scratch(m);
  for (int i = 0; i < m; ++i) {
    const Pose3* T = values.find<Pose3>(observations_[i].pose);
    if (T == nullptr) {
      const Status st = values.check<Pose3>(observations_[i].pose);
      return Status(st.code(), "smart stereo factor on" + keyList(keys()) + ": " + st.message());
    }
    s.T_w_b[i] = *T;
    s.T_w_c[i] = camera_.cameraPose(*T);
  }
  bool retriangulate = triangulation_state_ == State::kUntriangulated;
  for (int i = 0; i < m && !retriangulate; ++i) {
    retriangulate = poseChange(s.T_w_c[i], T_w_c_triangulated_[i]) >
                    params_.triangulation.retriangulation_threshold;
  }
  if (!retriangulate) return Status::ok();
  // From the previous point when there is one (triangulation.h: the same point, without
  // the linear step).
  const bool warm = has_seed_ || triangulation_state_ == State::kValid;
  const TriangulationResult result =
      warm ? canopy::triangulateFrom(camera_.calibration(), s.T_w_c, z_, point_,
                                     params_.triangulation)
           : canopy::triangulate(camera_.calibration(), s.T_w_c, z_, params_.triangulation);
  has_seed_ = false;
  triangulation_state_ = fromTriangulation(result.status);
  point_ = result.point;
  std::copy(s.T_w_c.begin(), s.T_w_c.end(), T_w_c_triangulated_.begin());
  return Status::ok();
}

Eigen::Matrix<double, 3, 6> SmartStereoFactor::ViewBlock::F() const {
  Eigen::Matrix<double, 3, 6> F;
  F.leftCols<3>().noalias() = A * Rot3::hat(q);
  F.rightCols<3>() = -A;
  return F;
}

Status SmartStereoFactor::evaluate(const Values& values, const Values* first_estimates,
                                   bool jacobians, double* error) const {
  CANOPY_RETURN_IF_ERROR(updateTriangulation(values));
  *error = 0.0;
  if (triangulation_state_ != State::kValid) {
    state_ = triangulation_state_;
    return Status::ok();
  }
  Scratch& s = scratch(numViews());
  double total = 0.0;
  for (int i = 0; i < numViews(); ++i) {
    ViewBlock& blk = s.blocks[i];
    // The pose's first estimate, where the Jacobians are taken instead (header comment).
    const Pose3* T_bar = nullptr;
    if (jacobians && first_estimates != nullptr && first_estimates->exists(observations_[i].pose)) {
      T_bar = first_estimates->find<Pose3>(observations_[i].pose);
      if (T_bar == nullptr) {
        const Status st = first_estimates->check<Pose3>(observations_[i].pose);
        return Status(st.code(), "smart stereo factor on" + keyList(keys()) +
                                     ": first estimate: " + st.message());
      }
    }
    const bool here = jacobians && T_bar == nullptr;
    StereoMeasurement zhat;
    if (!camera_.projectBody(s.T_w_b[i], point_, &zhat, &blk.q, here ? &blk.A : nullptr)) {
      state_ = State::kBehindCamera;  // the cached point is behind a camera at these poses
      return Status::ok();
    }
    StereoMeasurement zhat_bar;
    if (T_bar != nullptr && !camera_.projectBody(*T_bar, point_, &zhat_bar, &blk.q, &blk.A)) {
      state_ = State::kBehindCamera;  // ... or at the first estimate of this pose
      return Status::ok();
    }
    Eigen::Vector3d r = inv_sigma_ * (zhat - z_[i]);
    const bool mono = isMono(z_[i]);
    if (mono) r[1] = 0.0;
    const double sq = r.squaredNorm();
    total += noiseModel().errorFromWhitened(sq);
    if (!jacobians) continue;
    const double scale = noiseModel().robustScale(sq);
    blk.b = -scale * r;
    blk.A *= scale * inv_sigma_;
    if (mono) blk.A.row(1).setZero();
    // E = A · d p_b / d p_w = A·R_w_bᵀ, at the pose the Jacobians are taken at.
    const Pose3& T_jacobian = T_bar != nullptr ? *T_bar : s.T_w_b[i];
    blk.E.noalias() = blk.A * T_jacobian.rotation().matrix().transpose();
    if (!blk.A.allFinite() || !blk.q.allFinite() || !blk.E.allFinite()) {
      return Status(StatusCode::kNonFinite,
                    "smart stereo factor on" + keyList(keys()) + ": Jacobian is not finite");
    }
  }
  if (!std::isfinite(total)) {
    return Status(StatusCode::kNonFinite,
                  "smart stereo factor on" + keyList(keys()) + ": residual is not finite");
  }
  state_ = State::kValid;
  *error = total;
  return Status::ok();
}

Status SmartStereoFactor::error(const Values& values, double* error) const {
  return evaluate(values, nullptr, false, error);
}

Expected<SmartStereoFactor::State> SmartStereoFactor::triangulate(const Values& values) const {
  double e = 0.0;
  const Status st = evaluate(values, nullptr, false, &e);
  if (!st.isOk()) return st;
  return state_;
}

void SmartStereoFactor::degenerateJacobian(JacobianFactor* out) const {
  if (params_.degeneracy == SmartStereoParams::Degeneracy::kZeroFactor) {
    out->reset(keys(), dims_, 0);
  } else {
    out->reset(kNoKeys, kNoDims, 0);
  }
}

void SmartStereoFactor::degenerateSchur(SchurFactor* out) const {
  if (params_.degeneracy == SmartStereoParams::Degeneracy::kZeroFactor) {
    out->reset(keys(), dims_);
  } else {
    out->reset(kNoKeys, kNoDims);
  }
  out->setZero();
}

Status SmartStereoFactor::linearizeSchur(const Values& values, SchurFactor* out) const {
  return linearizeSchurAt(values, nullptr, out);
}

Status SmartStereoFactor::linearizeSchurFej(const Values& values, const Values& first_estimates,
                                            SchurFactor* out) const {
  return linearizeSchurAt(values, &first_estimates, out);
}

Status SmartStereoFactor::linearizeHessianFej(const Values& values, const Values& first_estimates,
                                              HessianFactor* out) const {
  SchurFactor& schur = scratch(numViews()).schur;
  CANOPY_RETURN_IF_ERROR(linearizeSchurAt(values, &first_estimates, &schur));
  schur.toHessian(out);
  return Status::ok();
}

Status SmartStereoFactor::linearizeFej(const Values& values, const Values& first_estimates,
                                       JacobianFactor* out) const {
  return linearizeJacobianAt(values, &first_estimates, out);
}

Status SmartStereoFactor::linearizeSchurAt(const Values& values, const Values* first_estimates,
                                           SchurFactor* out) const {
  double e = 0.0;
  CANOPY_RETURN_IF_ERROR(evaluate(values, first_estimates, true, &e));
  if (state_ != State::kValid) {
    degenerateSchur(out);
    return Status::ok();
  }
  Eigen::Matrix3d EtE = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Etb = Eigen::Vector3d::Zero();
  double btb = 0.0;
  const Scratch& s = scratch(numViews());
  for (const ViewBlock& blk : s.blocks) {
    EtE.noalias() += blk.E.transpose() * blk.E;
    Etb.noalias() += blk.E.transpose() * blk.b;
    btb += blk.b.squaredNorm();
  }
  // EᵀE = L·Lᵀ: the landmark's information must be positive definite (a valid
  // triangulation guarantees it up to round-off; a zero robust weight can still remove it).
  const Eigen::LLT<Eigen::Matrix3d> llt(EtE);
  const Eigen::Vector3d pivots = llt.matrixL().toDenseMatrix().diagonal().cwiseAbs2();
  if (llt.info() != Eigen::Success || !(pivots.minCoeff() > 1e-12 * pivots.maxCoeff())) {
    state_ = State::kDegenerate;
    degenerateSchur(out);
    return Status::ok();
  }
  // L⁻¹ (lower triangular), so that U_i = F_iᵀE_i·L⁻ᵀ and u_b = L⁻¹·Eᵀb (schur_factor.h).
  const Eigen::Matrix3d L_inv = llt.matrixL().solve(Eigen::Matrix3d::Identity());
  out->reset(keys(), dims_);
  for (int i = 0; i < numViews(); ++i) {
    // With F = A·G, G = [H −I], H = hat(q) (ViewBlock) and Hᵀ = −H, every pose block is a
    // 3x3 product: with M = AᵀA,
    //   FᵀF = GᵀMG = [−H·MH  −(MH)ᵀ; −MH  M],  Fᵀb = Gᵀ·Aᵀb = [−H·Aᵀb; −Aᵀb],
    //   U = FᵀE·L⁻ᵀ = Gᵀ·N = [−H·N; −N] with N = AᵀE·L⁻ᵀ,
    // about half the multiplications of the 3x6 products. Formed in fixed-size temporaries,
    // then copied into the factor's blocks: a product assigned straight into a dynamic-size
    // block is evaluated with run-time sizes.
    const ViewBlock& blk = s.blocks[i];
    const Eigen::Matrix3d H = Rot3::hat(blk.q);
    const Eigen::Matrix3d M = blk.A.transpose() * blk.A;
    const Eigen::Matrix3d MH = M * H;
    const Eigen::Vector3d Atb = blk.A.transpose() * blk.b;
    const Eigen::Matrix3d N = (blk.A.transpose() * blk.E) * L_inv.transpose();
    Eigen::Matrix<double, 6, 6> FtF;
    FtF.topLeftCorner<3, 3>().noalias() = -H * MH;
    // Exactly symmetric, as the product FᵀF was (round-off makes H·MH slightly not).
    FtF.topLeftCorner<3, 3>().triangularView<Eigen::StrictlyUpper>() =
        FtF.topLeftCorner<3, 3>().transpose();
    FtF.topRightCorner<3, 3>() = -MH.transpose();
    FtF.bottomLeftCorner<3, 3>() = -MH;
    FtF.bottomRightCorner<3, 3>() = M;
    Eigen::Matrix<double, 6, 1> Ftb;
    Ftb.head<3>().noalias() = -H * Atb;
    Ftb.tail<3>() = -Atb;
    Eigen::Matrix<double, 6, 3> U;
    U.topRows<3>().noalias() = -H * N;
    U.bottomRows<3>() = -N;
    out->D(i) = FtF;
    out->d(i) = Ftb;
    out->U(i) = U;
  }
  out->ub().noalias() = (L_inv * Etb).transpose();
  out->c() = btb;
  return Status::ok();
}

Status SmartStereoFactor::linearizeHessian(const Values& values, HessianFactor* out) const {
  SchurFactor& schur = scratch(numViews()).schur;
  CANOPY_RETURN_IF_ERROR(linearizeSchur(values, &schur));
  schur.toHessian(out);
  return Status::ok();
}

Status SmartStereoFactor::linearize(const Values& values, JacobianFactor* out) const {
  return linearizeJacobianAt(values, nullptr, out);
}

Status SmartStereoFactor::linearizeJacobianAt(const Values& values, const Values* first_estimates,
                                              JacobianFactor* out) const {
  double e = 0.0;
  CANOPY_RETURN_IF_ERROR(evaluate(values, first_estimates, true, &e));
  if (state_ != State::kValid) {
    degenerateJacobian(out);
    return Status::ok();
  }
  const int m = numViews();
  const int rows = rows_;
  const int cols = 3 + 6 * m + 1;
  Scratch& s = scratch(m);
  Eigen::MatrixXd& W = s.workspace;
  W.resize(rows, cols);  // no allocation while the views do not change
  W.setZero();
  // [E F b], the u_right row left out of mono views.
  int row = 0;
  for (int i = 0; i < m; ++i) {
    const ViewBlock& blk = s.blocks[i];
    const Eigen::Matrix<double, 3, 6> F = blk.F();
    const bool mono = isMono(z_[i]);
    for (int k = 0; k < 3; ++k) {
      if (mono && k == 1) continue;
      W.block<1, 3>(row, 0) = blk.E.row(k);
      W.block<1, 6>(row, 3 + 6 * i) = F.row(k);
      W(row, cols - 1) = blk.b[k];
      ++row;
    }
  }
  // Three Householder reflections zero E below its first three rows; the rows below are
  // Q_Nᵀ[F b] (Golub & Van Loan, "Matrix Computations", 4th ed., Alg. 5.2.1). Column k of W
  // holds the Householder vector while it is applied.
  for (int k = 0; k < 3 && k < rows; ++k) {
    const int len = rows - k;
    auto v = W.col(k).segment(k, len);
    const double norm = v.norm();
    if (norm == 0.0) continue;
    const double alpha = v[0] > 0.0 ? -norm : norm;
    v[0] -= alpha;
    const double vv = v.squaredNorm();
    for (int j = k + 1; j < cols; ++j) {
      auto c = W.col(j).segment(k, len);
      c -= (2.0 * v.dot(c) / vv) * v;
    }
  }
  const int out_rows = std::max(rows - 3, 0);
  out->reset(keys(), dims_, out_rows);
  out->matrix() = W.bottomRightCorner(out_rows, cols - 3);
  return Status::ok();
}

Expected<std::unique_ptr<LinearizedFactor>> SmartStereoFactor::freeze(const Values& values) const {
  HessianFactor hessian;
  JacobianFactor jacobian;
  const bool use_hessian = linearForm() == LinearForm::kHessian;
  CANOPY_RETURN_IF_ERROR(use_hessian ? linearizeHessian(values, &hessian)
                                     : linearize(values, &jacobian));
  if (state_ != State::kValid) {
    return Status(StatusCode::kFailedPrecondition, "smart stereo factor on" + keyList(keys()) +
                                                       ": landmark is " + toString(state_) +
                                                       ", nothing to freeze");
  }
  Values x0;
  x0.reserve(observations_.size());
  const Scratch& s = scratch(numViews());
  for (int i = 0; i < numViews(); ++i) x0.insertOrAssign(observations_[i].pose, s.T_w_b[i]);
  return use_hessian ? LinearizedFactor::fromHessian(std::move(hessian), x0)
                     : LinearizedFactor::fromJacobian(std::move(jacobian), x0);
}

}  // namespace canopy
