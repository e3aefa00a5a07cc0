// SmartStereoFactor: all stereo observations of one landmark, on the poses that saw it
// only. The landmark is not a variable: the factor triangulates it (triangulation.h) from
// the current poses and eliminates it from the linearization.
//
// Stacking the whitened observations i = 1..m (pose keys X(k_i), Pose3 T_w_b; the camera is
// T_w_b · T_b_c), the linear model about the triangulated point p is
//   ½‖F·δx + E·δp - b‖²,   F = blockdiag(F_i) (3x6 each), E = [E_i] (3x3 each), b = -r,
// and the factor is its minimum over δp (Schur complement of the landmark; e.g. Triggs et
// al., "Bundle adjustment — a modern synthesis", 2000, §6.1; Usenko et al., "Visual-inertial
// mapping with non-linear factor recovery", 2020, §IV for the equivalent null-space form):
//   Hessian form (linearizeHessian): G = FᵀF - FᵀE·P·EᵀF, g = Fᵀb - FᵀE·P·Eᵀb,
//                                     f = bᵀb - bᵀE·P·Eᵀb,  P = (EᵀE)⁻¹;
//   Jacobian form (linearize):       A = Qᵀ_N·F, b = Qᵀ_N·b with Q_N an orthonormal basis of
//                                     the left null space of E (Householder QR of E),
// the same quadratic (QᵀQ = I - E·P·Eᵀ). error() is Σ ρ(‖r_i‖) (½‖r_i‖² without a robust
// loss) at the triangulated point. A robust loss reweights each observation by √w(‖r_i‖)
// before the elimination (iteratively reweighted least squares).
//
// Mono observations (u_right missing, or a disparity below the triangulation's
// min_disparity) use only u_left and v. withObservation() makes the factor with one more
// observation; addObservation() adds it in place (a solver holding the factor is told of
// the new key through Isam2UpdateParams::extended_factor_keys), within the capacity reserved
// at creation (SmartStereoParams::view_capacity) without allocating, and
// undoAddObservation() takes it back when that update fails.
//
// The triangulated point is cached: it is recomputed only when some camera pose moved by
// more than triangulation.retriangulation_threshold since the last triangulation, and then
// by Gauss-Newton from the cached point (also from the point of the factor that
// withObservation() extended), the linear solution only when that fails. The cache is
// mutable, so evaluating one factor from two threads at once is not supported (solvers
// linearize a factor from one thread). The per-view blocks of a linearization (poses,
// Jacobians, the null-space workspace) are scratch of the calling thread, shared by all
// factors, not members: a factor keeps only its observations and triangulation cache (about
// 260 bytes per view of capacity instead of 700). Once a thread has linearized a factor
// with as many views, nothing allocates when a factor is linearized again into the same
// HessianFactor / JacobianFactor.
//
// When the landmark is not usable (state() other than kValid) the factor contributes no
// error, and its linearization follows SmartStereoParams::degeneracy; never an exception.
//
// First-estimate Jacobians (factor.h, linearizeFej and the like): the landmark is not a
// variable, so it has no first estimate; it stays the point p triangulated at the current
// poses x (as Basalt keeps landmarks at their current value, linearizing only the poses).
// With x̄ the poses at their first estimates, the linear model about (x, p) is
//   r_i(x_i ⊞ δ_i, p + δp) ≈ r_i(x_i, p) + F_i(x̄_i, p)·δ_i + E_i(x̄_i, p)·δp,
// i.e. F, E evaluated at (x̄, p) and b = -r at (x, p); the landmark is eliminated from that
// model exactly as above (the same G, g, f and Q_N formulas, Q_N from this E). The robust
// weights are those of the residuals at x. At x̄ = x this is the plain linearization
// (EᵀE·δp = -Eᵀb then holds δp ≈ 0 at the triangulated point; with FEJ Eᵀb ≠ 0 and the
// elimination carries that term into g).
//
// A new track's factor need not allocate either: recycle() takes back a factor the solver
// deleted (Isam2::setRemovedFactorSink) into a small pool of the calling thread, and create()
// re-initializes a pooled factor in place (its storage kept, every other member as a new
// factor's) before it allocates a new one.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "core/common/expected.h"
#include "core/graph/factor.h"
#include "core/graph/factor_graph.h"
#include "core/graph/linearized_factor.h"
#include "smart_factors/stereo_camera.h"
#include "smart_factors/stereo_projection_factor.h"
#include "smart_factors/triangulation.h"

namespace canopy {

struct SmartStereoParams {
  enum class Linearization {
    kHessian,   // linearForm() = kHessian: solvers that can ask for the Schur complement
    kJacobian,  // linearForm() = kJacobian: solvers use the null-space projected factor
  };
  enum class Degeneracy {
    kZeroFactor,     // a linear factor on all the pose keys with zero information
    kNoInformation,  // an empty linear factor (no keys, no rows)
  };
  Linearization linearization = Linearization::kHessian;
  Degeneracy degeneracy = Degeneracy::kZeroFactor;
  double pixel_sigma = 1.0;                // isotropic pixel noise [px], every coordinate
  RobustLoss robust = RobustLoss::none();  // on the whitened error of each observation
  TriangulationParams triangulation;
  // Views reserved at creation: extending a factor in place (addObservation) up to this many
  // views allocates nothing (e.g. the keyframes of a fixed-lag window). 0: only the views
  // given to create().
  int view_capacity = 0;
};

struct StereoObservation {
  Key pose;             // X(k): Pose3 T_w_b
  StereoMeasurement z;  // (u_left, u_right, v) [px], u_right NaN for mono
};

// The noise model of one observation under `params`: isotropic pixel_sigma on the three
// pixels, with params.robust on the whitened error (kInvalidArgument, named, when either is
// invalid). The smart factor's and that of the explicit-landmark factors standing for it.
Expected<NoiseModel> observationNoise(const SmartStereoParams& params);
// z with its right pixel unused (NaN) when it is missing or its disparity u_left - u_right is
// below min_disparity: the triangulation's rule, applied to every use of the measurement.
StereoMeasurement usedMeasurement(const StereoMeasurement& z, double min_disparity);

class SmartStereoFactor final : public NonlinearFactor {
 public:
  enum class State {
    kUntriangulated,  // not evaluated yet
    kValid,
    kDegenerate,
    kBehindCamera,  // at triangulation, or the cached point is behind a camera at these poses
    kOutlier,
    kFarPoint,
  };

  // kInvalidArgument for a σ that is not positive, a robust loss with k ≤ 0, or a
  // non-finite u_left or v; kAlreadyExists (naming the key) for two observations of one
  // pose, kInvalidArgument for no observations (a factor without keys has no place in a
  // graph; solvers may refuse it).
  static Expected<std::unique_ptr<SmartStereoFactor>> create(
      const std::vector<StereoObservation>& observations, const StereoCamera& camera,
      const SmartStereoParams& params = SmartStereoParams());

  // A factor nobody holds any more: a SmartStereoFactor joins this thread's pool, whose
  // factors create() reuses, unless the pool already holds kPoolCapacity; anything else (and
  // a factor the full pool does not take) is destroyed. Fits Isam2::FactorSink.
  static void recycle(std::unique_ptr<NonlinearFactor> factor);
  // Factors in this thread's pool (for tests).
  static int pooledFactors();
  // The back end's deletions and creations come in bursts of a few hundred (tracks that
  // start together leave together): canopy_bench_vio creates 2.7 factors per steady
  // keyframe from an empty pool with 64 (1.0 with 256; 0.5 with any capacity, when the live
  // count reaches a new peak). A pooled factor holds view_capacity views (~260 B each).
  static constexpr int kPoolCapacity = 256;

  // This factor with one more observation; kAlreadyExists when `observation.pose` is already
  // observed.
  Expected<std::unique_ptr<SmartStereoFactor>> withObservation(
      const StereoObservation& observation) const;

  // Adds `observation` to this factor in place (its pose key goes at the end of keys()). The
  // first triangulation afterwards starts from the current point, as for withObservation().
  // Errors as create(); on error nothing changes.
  Status addObservation(const StereoObservation& observation);
  // Restores the factor (observations, keys and triangulation cache) to what it was before
  // the last successful addObservation(): for a solver update with the extension that
  // failed. One level only: without an addObservation() since the last undo, nothing.
  void undoAddObservation();

  Status error(const Values& values, double* error) const override;
  // Null-space projected JacobianFactor on the pose keys, 3m - 3 rows for m stereo views
  // (2 per mono view).
  Status linearize(const Values& values, JacobianFactor* out) const override;
  LinearForm linearForm() const override;
  // Schur-complement HessianFactor on the pose keys (formed from linearizeSchur()).
  Status linearizeHessian(const Values& values, HessianFactor* out) const override;
  // The same Schur complement in factored form: O(m) storage, never the (6m+1)² matrix.
  bool hasSchurForm() const override;
  Status linearizeSchur(const Values& values, SchurFactor* out) const override;
  // The same three with first-estimate Jacobians (see the header comment).
  Status linearizeFej(const Values& values, const Values& first_estimates,
                      JacobianFactor* out) const override;
  Status linearizeHessianFej(const Values& values, const Values& first_estimates,
                             HessianFactor* out) const override;
  Status linearizeSchurFej(const Values& values, const Values& first_estimates,
                           SchurFactor* out) const override;

  // The factor's linearization at `values` (in its linearForm()), as a linear factor on its
  // pose keys that remembers `values` as its linearization point: used in place of this
  // factor from then on (before one of its poses is marginalized). kFailedPrecondition,
  // naming the state and the keys, when the landmark is not usable at `values`.
  Expected<std::unique_ptr<LinearizedFactor>> freeze(const Values& values) const;

  // The factor as the explicit-landmark problem it eliminates: one StereoProjectionFactor on
  // (X(k_i), landmark) per observation, with the measurement, noise model and robust loss
  // the factor uses, appended to *graph (for a landmark that outlives the window: its value
  // is point() after a valid triangulation). The sum of their errors at (poses, point())
  // is error() at the poses.
  void addProjectionFactors(Key landmark, FactorGraph* graph) const;

  // Triangulates at `values` if needed (see the cache above) and returns the state.
  Expected<State> triangulate(const Values& values) const;

  State state() const { return state_; }
  // The cached landmark in the world frame (valid when state() == kValid).
  const Eigen::Vector3d& point() const { return point_; }
  const std::vector<StereoObservation>& observations() const { return observations_; }
  int numViews() const { return static_cast<int>(observations_.size()); }
  const StereoCamera& camera() const { return camera_; }
  const SmartStereoParams& params() const { return params_; }

 private:
  // Per view: whitened (and robustly reweighted) blocks of the linear model
  // F·δT + E·δp = b. The pose block is kept factored, F = A·[hat(q)  −I] with A the
  // whitened d z / d p_b and q = p_b (StereoCamera::projectBody): the Schur complement's
  // blocks FᵀF, Fᵀb and FᵀE are then formed from 3x3 products.
  struct ViewBlock {
    Eigen::Matrix3d A;
    Eigen::Vector3d q;
    Eigen::Matrix3d E;
    Eigen::Vector3d b;
    Eigen::Matrix<double, 3, 6> F() const;
  };
  // The calling thread's scratch of one evaluation (see the header comment): filled by
  // evaluate(), read by the linearization that called it.
  struct Scratch {
    std::vector<Pose3> T_w_b;  // body poses at the current values
    std::vector<Pose3> T_w_c;  // camera poses at the current values
    std::vector<ViewBlock> blocks;
    Eigen::MatrixXd workspace;  // [E F b] for the null-space projection
    SchurFactor schur;          // linearizeHessian() forms the matrix from it
  };
  // This thread's scratch, its per-view arrays sized for `views` views.
  static Scratch& scratch(int views);

  SmartStereoFactor(const std::vector<StereoObservation>& observations, const StereoCamera& camera,
                    const SmartStereoParams& params, NoiseModel noise);
  // This thread's pool of recycled factors.
  static std::vector<std::unique_ptr<SmartStereoFactor>>& pool();
  // Everything a factor holds, as the constructor sets it (keys and storage of a pooled
  // factor reused): `observations` checked by create().
  void assign(const std::vector<StereoObservation>& observations, const StereoCamera& camera,
              const SmartStereoParams& params, NoiseModel noise);
  // Looks up the poses, re-triangulates when needed, and evaluates the whitened residuals
  // (and blocks A, q, E, b when `jacobians`, taken at the poses' first estimates where
  // `first_estimates` is given and holds them); *error gets the factor's error.
  Status evaluate(const Values& values, const Values* first_estimates, bool jacobians,
                  double* error) const;
  // The linearizations, with first-estimate Jacobians when `first_estimates` is given.
  Status linearizeSchurAt(const Values& values, const Values* first_estimates,
                          SchurFactor* out) const;
  Status linearizeJacobianAt(const Values& values, const Values* first_estimates,
                             JacobianFactor* out) const;
  Status updateTriangulation(const Values& values) const;
  // Checks a new observation: kInvalidArgument for a non-finite u_left or v, kAlreadyExists
  // when `observations` already has its pose.
  static Status checkObservation(const std::vector<StereoObservation>& observations,
                                 std::size_t count, const StereoObservation& o);
  void degenerateSchur(SchurFactor* out) const;
  void degenerateJacobian(JacobianFactor* out) const;

  std::vector<StereoObservation> observations_;
  std::vector<StereoMeasurement> z_;  // measurements with unused right pixels set to NaN
  std::vector<int> dims_;             // 6 per view
  StereoCamera camera_;
  SmartStereoParams params_;
  double inv_sigma_;
  int rows_ = 0;  // whitened rows: 3 per stereo view, 2 per mono view

  // Cache (see the header comment).
  mutable State state_ = State::kUntriangulated;
  mutable State triangulation_state_ = State::kUntriangulated;
  mutable Eigen::Vector3d point_ = Eigen::Vector3d::Zero();
  // point_ is the valid landmark of the factor this one extends (withObservation): the
  // first triangulation starts from it.
  mutable bool has_seed_ = false;
  mutable std::vector<Pose3> T_w_c_triangulated_;  // camera poses at the last triangulation
  // The cache as it was before the last addObservation() (for undoAddObservation()).
  struct SavedCache {
    bool valid = false;  // an addObservation() to undo
    State state = State::kUntriangulated;
    State triangulation_state = State::kUntriangulated;
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    bool has_seed = false;
    std::vector<Pose3> T_w_c_triangulated;
  };
  SavedCache saved_;
};

const char* toString(SmartStereoFactor::State state);

}  // namespace canopy
