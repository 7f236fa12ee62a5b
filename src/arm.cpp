// A robot with its task frame: elregion/robot.py's Robot.update, gravity, task coordinates and
// task error, the same Pinocchio calls in the same order.
#include "core.hpp"

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/spatial.hpp>

#include <chrono>
#include <stdexcept>

namespace elcore {

namespace {
constexpr auto kLWA = pin::LOCAL_WORLD_ALIGNED;
}

ArmCore::ArmCore(const ModelSpec& spec, int frame_parent, const Mat3& frame_rotation,
                 const Vec3& frame_translation, const Mat& selection, bool pose)
    : model_(build_model(spec)), selection_(selection), pose_(pose) {
  if (frame_parent < 0 || frame_parent > static_cast<int>(model_.njoints) - 1)
    throw std::invalid_argument("the task frame's parent joint is not in the model");
  if (selection.cols() != 6 || selection.rows() < 1 || selection.rows() > 6)
    throw std::invalid_argument("the task selection must have 6 columns and 1 to 6 rows");
  frame_ = model_.addFrame(pin::Frame("task_frame", static_cast<pin::JointIndex>(frame_parent),
                                      pin::SE3(frame_rotation, frame_translation),
                                      pin::OP_FRAME));
  data_ = pin::Data(model_);
  const auto nv = model_.nv;
  J6_ = Mat::Zero(6, nv);
  dJ6_ = Mat::Zero(6, nv);
}

void ArmCore::kinematics(const VecIn& q) {
  pin::computeJointJacobians(model_, data_, q);
  pin::updateFramePlacement(model_, data_, frame_);
  p = data_.oMf[frame_].translation();
  R = data_.oMf[frame_].rotation();
  J6_.setZero();
  pin::getFrameJacobian(model_, data_, frame_, kLWA, J6_);
  J.resize(selection_.rows(), J6_.cols());
  J.noalias() = selection_ * J6_;
}

void ArmCore::kinematics_dot(const VecIn& q, const VecIn& dq) {
  pin::computeJointJacobiansTimeVariation(model_, data_, q, dq);
  pin::updateFramePlacement(model_, data_, frame_);
  p = data_.oMf[frame_].translation();
  R = data_.oMf[frame_].rotation();
  J6_.setZero();
  pin::getFrameJacobian(model_, data_, frame_, kLWA, J6_);
  dJ6_.setZero();
  pin::getFrameJacobianTimeVariation(model_, data_, frame_, kLWA, dJ6_);
  J = selection_ * J6_;
  dJ = selection_ * dJ6_;
}

void ArmCore::dynamics(const VecIn& q, const VecIn& dq) {
  M = pin::crba(model_, data_, q, pin::Convention::LOCAL);
  for (Eigen::Index i = 0; i < M.rows(); ++i)  // crba fills the upper triangle
    for (Eigen::Index j = 0; j < i; ++j) M(i, j) = M(j, i);
  C = pin::computeCoriolisMatrix(model_, data_, q, dq);
  G = pin::computeGeneralizedGravity(model_, data_, q);
}

const Vec& ArmCore::gravity(const VecIn& q) {
  return pin::computeGeneralizedGravity(model_, data_, q);
}

const Vec& ArmCore::forward_dynamics(const VecIn& q, const VecIn& dq, const VecIn& tau) {
  return pin::aba(model_, data_, q, dq, tau, pin::Convention::LOCAL);
}

double ArmCore::time_pinocchio(const Vec& q, const Vec& dq, int repeats) {
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < repeats; ++i) {  // bench.py's pinocchio_calls
    pin::computeJointJacobiansTimeVariation(model_, data_, q, dq);
    pin::updateFramePlacement(model_, data_, frame_);
    pin::getFrameJacobian(model_, data_, frame_, kLWA, J6_);
    pin::getFrameJacobianTimeVariation(model_, data_, frame_, kLWA, dJ6_);
    pin::crba(model_, data_, q, pin::Convention::LOCAL);
    pin::computeCoriolisMatrix(model_, data_, q, dq);
    pin::computeGeneralizedGravity(model_, data_, q);
  }
  const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
  return took.count() / repeats;
}

TaskVec ArmCore::coordinates() const {
  if (!pose_) return selection_.leftCols<3>() * p;
  Eigen::Matrix<double, 6, 1> twist;
  twist << p, pin::log3(R);
  return selection_ * twist;
}

TaskVec ArmCore::task_error(const Vec3& p_d, const Mat3& R_d) const {
  if (!pose_) return selection_.leftCols<3>() * (p - p_d);
  Eigen::Matrix<double, 6, 1> twist;
  const Mat3 rel = R * R_d.transpose();
  twist << p - p_d, pin::log3(rel);
  return selection_ * twist;
}

double ArmCore::orientation_error(const Mat3& R, const Mat3& R_d) {
  const Mat3 rel = R * R_d.transpose();
  return pin::log3(rel).norm();
}

}  // namespace elcore
