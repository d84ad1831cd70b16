#include "render/body_motion.h"

namespace wallflow::render {

Eigen::Isometry3d PoseAfterMotion(const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& v_WB_B,
                                  const Eigen::Vector3d& w_WB_B, double dt_s) {
  Eigen::Isometry3d X2 = X_WB;
  const Eigen::Vector3d phi = w_WB_B * dt_s;
  const Eigen::Matrix3d R_half =
      phi.norm() > 0 ? Eigen::AngleAxisd(0.5 * phi.norm(), phi.normalized()).toRotationMatrix()
                     : Eigen::Matrix3d::Identity();
  X2.translation() += X_WB.linear() * R_half * v_WB_B * dt_s;
  X2.linear() = X_WB.linear() * R_half * R_half;
  return X2;
}

}  // namespace wallflow::render
