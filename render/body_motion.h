#pragma once
/// \file
/// The body pose after a short constant motion: the second frame of a rendered
/// pair (`wallflow render --velocity`, the Python module's Renderer.render).

#include <Eigen/Geometry>

namespace wallflow::render {

/// X_WB after dt_s (s) at constant body velocity v_WB_B (m/s) and body rates
/// w_WB_B (rad/s): the rotation exp(w dt), the translation R_WB exp(w dt / 2)
/// v dt (exact for w = 0, first order in |w| dt otherwise).
Eigen::Isometry3d PoseAfterMotion(const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& v_WB_B,
                                  const Eigen::Vector3d& w_WB_B, double dt_s);

}  // namespace wallflow::render
