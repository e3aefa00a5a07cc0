#include "core/manifold/nav_state.h"

namespace canopy {

NavState NavState::boxplus(const Tangent& delta) const {
  return NavState(R_.boxplus(delta.head<3>()), p_ + R_ * Eigen::Vector3d(delta.segment<3>(3)),
                  v_ + R_ * Eigen::Vector3d(delta.tail<3>()));
}

NavState::Tangent NavState::boxminus(const NavState& a) const {
  const Eigen::Matrix3d Rt = a.R_.matrix().transpose();
  Tangent d;
  d.head<3>() = R_.boxminus(a.R_);
  d.segment<3>(3) = Rt * (p_ - a.p_);
  d.tail<3>() = Rt * (v_ - a.v_);
  return d;
}

}  // namespace canopy
