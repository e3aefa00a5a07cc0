// Factors on vectors of any size (values of type Eigen::VectorXd), whose dimension is known
// only at run time:
//   VectorPriorFactor:   r = x - prior
//   VectorBetweenFactor: r = (b - a) - z
// Both are linear: their linearization is exact, which the tests use to check the solvers
// against a dense least-squares solution.
#pragma once

#include <Eigen/Core>

#include "core/graph/factor.h"

namespace canopy {

class VectorPriorFactor : public NonlinearFactor {
 public:
  // `noise` must have prior.size() dimensions.
  VectorPriorFactor(Key key, const Eigen::VectorXd& prior, NoiseModel noise);
  Status error(const Values& values, double* error) const override;
  Status linearize(const Values& values, JacobianFactor* out) const override;

 private:
  Status residual(const Values& values, Eigen::VectorXd* r) const;
  Eigen::VectorXd prior_;
};

class VectorBetweenFactor : public NonlinearFactor {
 public:
  VectorBetweenFactor(Key a, Key b, const Eigen::VectorXd& measured, NoiseModel noise);
  Status error(const Values& values, double* error) const override;
  Status linearize(const Values& values, JacobianFactor* out) const override;

 private:
  Status residual(const Values& values, Eigen::VectorXd* r) const;
  Eigen::VectorXd measured_;
};

}  // namespace canopy
