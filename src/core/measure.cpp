// The gradient of the singularity measure of the task Jacobian at any q: elregion/singularity.py
// (SingularityMeasure.value_and_gradient) on Robot.jacobian_and_hessian, the same Pinocchio calls
// (the kinematic Hessian), the same arithmetic (the measures themselves: linalg.cpp).
#include "arm_work.hpp"
#include "linalg.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace elregion {

namespace {

// J at q into `J`, and the frame's kinematic Hessian into work.hessian.
void jacobian_with_hessian(const ArmModel& arm, Arm::Work& work, const VecIn& q, MatJ& J) {
  const pin::Model& model = arm.impl().model;
  pin::Data& data = work.data;
  const auto frame = static_cast<pin::FrameIndex>(arm.frame());
  pin::computeJointJacobians(model, data, Eigen::Ref<const Vec>(q));
  pin::updateFramePlacement(model, data, frame);
  work.H6.setZero();
  pin::getFrameJacobian(model, data, frame, kLWA, work.H6);
  J.noalias() = arm.info().selection * work.H6;
  pin::computeJointKinematicHessians(model, data);
  work.hessian.setZero();
  pin::getFrameKinematicHessian(model, data, frame, kLWA, work.hessian);
}

// H[k] = ∂J/∂q_k (m, n) from the Hessian of jacobian_with_hessian: the tensor's (r, j, k).
void hessian_slice(const ArmModel& arm, Arm::Work& work, Eigen::Index k, MatJ& H) {
  const Eigen::Index nv = work.H6.cols();
  for (Eigen::Index j = 0; j < nv; ++j)
    for (Eigen::Index r = 0; r < 6; ++r) work.H6(r, j) = work.hessian(r, j, k);
  H.noalias() = arm.info().selection * work.H6;
}

}  // namespace

void Arm::jacobian_and_hessian(const VecIn& q, Mat& J_out, std::vector<Mat>& H) {
  MatJ J, Hk;
  jacobian_with_hessian(*model_, *work_, q, J);
  J_out = J;
  H.assign(static_cast<std::size_t>(J.cols()), Mat());
  for (Eigen::Index k = 0; k < J.cols(); ++k) {
    hessian_slice(*model_, *work_, k, Hk);
    H[static_cast<std::size_t>(k)] = Hk;
  }
}

double Arm::measure_and_gradient(Measure kind, const VecIn& q, Vec& grad) {
  VecJ g;
  const double s = measure_and_gradient(kind, q, g);
  grad = g;
  return s;
}

double Arm::measure_and_gradient(Measure kind, const VecIn& q, VecJ& grad) {
  MatJ Jq;
  jacobian_with_hessian(*model_, *work_, q, Jq);
  const Eigen::Index n = Jq.cols();
  if (!Jq.allFinite()) {  // Eigen's SVD leaves its results unwritten for a non-finite matrix
    grad = VecJ::Constant(n, kNaN);
    return kNaN;
  }
  VecJ sv;
  MatJ U, V;
  jacobi_svd(Jq, Eigen::ComputeThinU | Eigen::ComputeThinV, sv, &U, &V);
  const Eigen::Index k = sv.size();
  // dsv(i, c) = u_iᵀ (∂J/∂q_c) v_i
  MatJ dsv(k, n), Hc, HV;
  for (Eigen::Index c = 0; c < n; ++c) {
    hessian_slice(*model_, *work_, c, Hc);
    HV.noalias() = Hc * V;
    for (Eigen::Index i = 0; i < k; ++i) dsv(i, c) = U.col(i).dot(HV.col(i));
  }
  if (kind == Measure::sigma_min) {
    grad = dsv.row(k - 1).transpose();
    return sv[k - 1];
  }
  // Π σ_i and its gradient Σ_i (Π_{l≠i} σ_l) ∂σ_i/∂q (numpy's products, left to right)
  double s = 1.0;
  for (Eigen::Index i = 0; i < k; ++i) s *= sv[i];
  grad = VecJ::Zero(n);
  for (Eigen::Index c = 0; c < n; ++c) {
    double sum = 0.0;
    for (Eigen::Index i = 0; i < k; ++i) {
      double others = 1.0;
      for (Eigen::Index l = 0; l < k; ++l)
        if (l != i) others *= sv[l];
      sum += others * dsv(i, c);
    }
    grad[c] = sum;
  }
  return s;
}

}  // namespace elregion
