// Private to the core: an Arm's workspace (Pinocchio's data, the frame's 6 × n Jacobians and its
// kinematic Hessian), allocated once with the Arm.
#pragma once

#include "pin_impl.hpp"

namespace elregion {

// The frame Jacobians' reference frame, as Robot.jacobian gives them.
constexpr auto kLWA = pin::LOCAL_WORLD_ALIGNED;

struct Arm::Work {
  explicit Work(const pin::Model& model)
      : data(model), J6(Mat::Zero(6, model.nv)), dJ6(Mat::Zero(6, model.nv)),
        H6(Mat::Zero(6, model.nv)), hessian(6, model.nv, model.nv) {}
  pin::Data data;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6, dJ6, H6;
  pin::Data::Tensor3x hessian;  // the frame's kinematic Hessian (6, n, n)
};

}  // namespace elregion
