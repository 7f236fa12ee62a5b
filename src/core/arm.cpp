// Arm: kinematics, inertia, Coriolis, gravity and forward dynamics through the explicitly
// instantiated algorithms of libpinocchio_default (Eigen::Ref<const VectorXd> arguments: a call
// with another vector type would compile the whole algorithm again from its headers). The same
// Pinocchio calls, in the same order, as elregion/robot.py's Robot.update and friends.
#include "arm_work.hpp"

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/config.hpp>
#include <pinocchio/spatial/explog.hpp>

#include <chrono>

namespace elregion {

namespace {
using Ref = Eigen::Ref<const Eigen::VectorXd>;
}  // namespace

std::string pinocchio_version() { return PINOCCHIO_VERSION; }

Measure measure_from_name(const std::string& name) {
  if (name == "abs_det") return Measure::abs_det;
  if (name == "sigma_min") return Measure::sigma_min;
  if (name == "manipulability") return Measure::manipulability;
  throw InvalidArgument("unknown singularity measure '" + name +
                        "': expected abs_det, sigma_min or manipulability");
}

const char* measure_name(Measure kind) {
  switch (kind) {
    case Measure::abs_det: return "abs_det";
    case Measure::sigma_min: return "sigma_min";
    default: return "manipulability";
  }
}

Arm::Arm(std::shared_ptr<const ArmModel> model) : model_(std::move(model)) {
  require(model_ != nullptr, "an arm needs a model");
  work_ = std::make_unique<Work>(model_->impl().model);
  const int n = model_->n();
  p.setZero();
  R.setIdentity();
  J = Mat::Zero(m(), n);
  dJ = Mat::Zero(m(), n);
  M = Mat::Zero(n, n);
  C = Mat::Zero(n, n);
  G = Vec::Zero(n);
}

Arm::Arm(const Arm& other) : Arm(other.model_) {}

Arm::~Arm() = default;

void Arm::kinematics(const VecIn& q) {
  const pin::Model& model = model_->impl().model;
  pin::Data& data = work_->data;
  const auto frame = static_cast<pin::FrameIndex>(model_->frame());
  pin::computeJointJacobians(model, data, Ref(q));
  pin::updateFramePlacement(model, data, frame);
  p = data.oMf[frame].translation();
  R = data.oMf[frame].rotation();
  work_->J6.setZero();
  pin::getFrameJacobian(model, data, frame, kLWA, work_->J6);
  J.noalias() = model_->info().selection * work_->J6;
}

void Arm::kinematics_dot(const VecIn& q, const VecIn& dq) {
  const pin::Model& model = model_->impl().model;
  pin::Data& data = work_->data;
  const auto frame = static_cast<pin::FrameIndex>(model_->frame());
  pin::computeJointJacobiansTimeVariation(model, data, Ref(q), Ref(dq));
  pin::updateFramePlacement(model, data, frame);
  p = data.oMf[frame].translation();
  R = data.oMf[frame].rotation();
  work_->J6.setZero();
  pin::getFrameJacobian(model, data, frame, kLWA, work_->J6);
  work_->dJ6.setZero();
  pin::getFrameJacobianTimeVariation(model, data, frame, kLWA, work_->dJ6);
  const Mat& S = model_->info().selection;
  J.noalias() = S * work_->J6;
  dJ.noalias() = S * work_->dJ6;
}

void Arm::dynamics(const VecIn& q, const VecIn& dq) {
  const pin::Model& model = model_->impl().model;
  pin::Data& data = work_->data;
  M = pin::crba(model, data, Ref(q), pin::Convention::LOCAL);
  for (Eigen::Index i = 0; i < M.rows(); ++i)  // crba fills the upper triangle
    for (Eigen::Index j = 0; j < i; ++j) M(i, j) = M(j, i);
  C = pin::computeCoriolisMatrix(model, data, Ref(q), Ref(dq));
  G = pin::computeGeneralizedGravity(model, data, Ref(q));
}

const Vec& Arm::gravity(const VecIn& q) {
  return pin::computeGeneralizedGravity(model_->impl().model, work_->data, Ref(q));
}

Mat Arm::mass_matrix(const VecIn& q) {
  Mat out = pin::crba(model_->impl().model, work_->data, Ref(q), pin::Convention::LOCAL);
  for (Eigen::Index i = 0; i < out.rows(); ++i)
    for (Eigen::Index j = 0; j < i; ++j) out(i, j) = out(j, i);
  return out;
}

Mat Arm::jacobian_at(const VecIn& q) {
  const pin::Model& model = model_->impl().model;
  pin::Data& data = work_->data;
  const auto frame = static_cast<pin::FrameIndex>(model_->frame());
  pin::computeJointJacobians(model, data, Ref(q));
  pin::updateFramePlacement(model, data, frame);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6 = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(
      6, model.nv);
  pin::getFrameJacobian(model, data, frame, kLWA, J6);
  return model_->info().selection * J6;
}

void Arm::jacobian_at(const VecIn& q, MatJ& out) {
  const pin::Model& model = model_->impl().model;
  pin::Data& data = work_->data;
  const auto frame = static_cast<pin::FrameIndex>(model_->frame());
  pin::computeJointJacobians(model, data, Ref(q));
  pin::updateFramePlacement(model, data, frame);
  work_->H6.setZero();  // a spare 6 × n: J of the last pass stays in J6
  pin::getFrameJacobian(model, data, frame, kLWA, work_->H6);
  out.noalias() = model_->info().selection * work_->H6;
}

const Vec& Arm::forward_dynamics(const VecIn& q, const VecIn& dq, const VecIn& tau) {
  return pin::aba(model_->impl().model, work_->data, Ref(q), Ref(dq), Ref(tau),
                  pin::Convention::LOCAL);
}

double Arm::time_pinocchio(const VecIn& q, const VecIn& dq, int repeats) {
  const pin::Model& model = model_->impl().model;
  pin::Data& data = work_->data;
  const auto frame = static_cast<pin::FrameIndex>(model_->frame());
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < repeats; ++i) {  // bench.py's pinocchio_calls
    pin::computeJointJacobiansTimeVariation(model, data, Ref(q), Ref(dq));
    pin::updateFramePlacement(model, data, frame);
    pin::getFrameJacobian(model, data, frame, kLWA, work_->J6);
    pin::getFrameJacobianTimeVariation(model, data, frame, kLWA, work_->dJ6);
    pin::crba(model, data, Ref(q), pin::Convention::LOCAL);
    pin::computeCoriolisMatrix(model, data, Ref(q), Ref(dq));
    pin::computeGeneralizedGravity(model, data, Ref(q));
  }
  const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
  return took.count() / repeats;
}

TaskVec Arm::coordinates() const {
  const Mat& S = model_->info().selection;
  if (!pose()) return S.leftCols<3>() * p;
  Eigen::Matrix<double, 6, 1> twist;
  twist << p, pin::log3(R);
  return S * twist;
}

TaskVec Arm::task_error(const Vec3& p_d, const Mat3& R_d) const {
  const Mat& S = model_->info().selection;
  if (!pose()) return S.leftCols<3>() * (p - p_d);
  Eigen::Matrix<double, 6, 1> twist;
  const Mat3 rel = R * R_d.transpose();
  twist << p - p_d, pin::log3(rel);
  return S * twist;
}

double Arm::orientation_error(const Mat3& R, const Mat3& R_d) {
  const Mat3 rel = R * R_d.transpose();
  return pin::log3(rel).norm();
}

}  // namespace elregion
