// ImuRatePropagator: the state between keyframes at the IMU rate (issue 17, section 2): the
// newest keyframe estimate propagated with the IMU samples since its time, for control.
//
// The propagator is anchored at a keyframe (time t_k, state, bias, optionally its 15x15
// marginal covariance) and preintegrates the samples after it incrementally, one sample
// interval per integrate() call (an ImuPreintegrator at the keyframe's bias; nothing is
// re-integrated from the keyframe when the state is asked for). The state at t is
//   R = R_k·ΔR,  p = p_k + v_kΔt + ½gΔt² + R_k·Δp,  v = v_k + gΔt + R_k·Δv,  b = b_k
// (ImuPreintegrator::predict; the bias's random walk has zero mean).
//
// Conventions are those of KeyframeOutput: T_w_b, v_w (world), ImuBias, and the covariance
// in the order (δθ, δp, δv, δb_a, δb_g) of the smoother's tangent spaces (Pose3 right
// perturbation (ω, ρ), which to first order is (R·Exp(δθ), p + R·δp); velocity in the world;
// bias additive). With the keyframe's covariance P_k and the preintegration's covariance Q
// (the combined covariance of the preintegration error (δθ, δp, δv, δb), see
// vio/imu/preintegration.h), the covariance at t is (first-order propagation, Forster et al.,
// TRO 2017, eq. (44) for the bias terms):
//   P = A·P_k·Aᵀ + G·Q·Gᵀ,
//   A (rows θ, p, v, b; columns θ_k, p_k, v_k, b_a, b_g):
//     θ: [ΔRᵀ,             0,    0,          0,           ∂ΔR/∂b_g ]
//     p: [-ΔRᵀ·hat(Δp),    ΔRᵀ,  Δt·Rᵀ,      ΔRᵀ·∂Δp/∂b_a, ΔRᵀ·∂Δp/∂b_g]
//     v: [-R_k·hat(Δv),    0,    I,          R_k·∂Δv/∂b_a, R_k·∂Δv/∂b_g]
//     b: [0,               0,    0,          I,           I (block diagonal)]
//   G = diag(I, ΔRᵀ, R_k, I, I),
// with R = R_k·ΔR the propagated attitude (the position perturbation is in the propagated
// body frame, the velocity's in the world).
//
// Between samples the state is extrapolated with the newest sample held (up to max_gap_ns
// after it). A sample interval longer than max_gap_ns (an IMU gap) stops the propagation
// until the next anchor: predict() then reports the gap.
//
// integrate() and predict() use fixed-size types only: no allocation.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "core/common/expected.h"
#include "core/common/status.h"
#include "core/manifold/imu_bias.h"
#include "core/manifold/nav_state.h"
#include "vio/imu/imu_params.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {

// The IMU-rate state at t_ns, in the conventions of KeyframeOutput.
struct ImuRateState {
  std::int64_t t_ns = 0;
  std::uint64_t keyframe_index = 0;  // the keyframe it was propagated from
  std::int64_t keyframe_t_ns = 0;
  Pose3 T_w_b;
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  ImuBias bias;
  // Present when the keyframe's output carried its marginal covariance
  // (BackendParams::covariance_every_n_keyframes, Backend::requestCovariance()).
  std::optional<Matrix15d> covariance;
};

class ImuRatePropagator {
 public:
  // `imu` must be valid (ImuParams::validate()).
  ImuRatePropagator(const ImuParams& imu, ImuInterpolation interpolation,
                    std::int64_t max_gap_ns);

  // Starts from the keyframe `index` at t_ns. No samples are integrated yet.
  void anchor(std::uint64_t index, std::int64_t t_ns, const NavState& state, const ImuBias& bias,
              const std::optional<Matrix15d>& covariance);
  // Not anchored (before the first keyframe).
  void clear();
  bool anchored() const { return anchored_; }

  // Integrates the sample interval [previous.t_ns, sample.t_ns] (the part after the anchor
  // time; nothing when sample.t_ns is not after it), the signal between them as
  // `interpolation` says. The pairs must follow each other (previous is the sample of the
  // last call). kInvalidArgument for time not increasing or a non-finite sample (nothing
  // changes); an interval longer than max_gap_ns stops the propagation (see predict()).
  Status integrate(const ImuSample& previous, const ImuSample& sample);

  // The state at t_ns: kFailedPrecondition when not anchored or after an IMU gap (naming it);
  // kInvalidArgument when t_ns is before the newest integrated time (or the anchor) or more than
  // max_gap_ns after it.
  Expected<ImuRateState> predict(std::int64_t t_ns) const;

  // The time up to which the samples are integrated (the anchor time before the first).
  std::int64_t integratedUntil() const { return t_ns_; }
  const ImuPreintegrator& preintegrator() const { return pim_; }

 private:
  // The state and (when the anchor had one) covariance for the preintegration `pim`.
  ImuRateState stateFor(const ImuPreintegrator& pim, std::int64_t t_ns) const;

  ImuInterpolation interpolation_;
  std::int64_t max_gap_ns_;
  bool anchored_ = false;
  std::uint64_t index_ = 0;
  std::int64_t anchor_t_ns_ = 0;
  NavState state_;
  ImuBias bias_;
  std::optional<Matrix15d> covariance_;
  ImuPreintegrator pim_;
  std::int64_t t_ns_ = 0;  // integrated up to
  ImuSample last_;         // the newest sample (held for extrapolation)
  bool has_last_ = false;
  std::int64_t gap_from_ns_ = -1, gap_to_ns_ = -1;  // the IMU gap that stopped it (-1: none)
};

}  // namespace canopy::vio
