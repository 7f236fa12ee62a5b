// The singularity measure and its gradient at any q: elregion/singularity.py
// (SingularityMeasure.value, value_and_gradient) on elregion/robot.py's Robot.jacobian and
// Robot.jacobian_and_hessian, the same Pinocchio calls. Its own translation unit: the kinematic
// Hessian's header is large and only the measure regions need it.
#include "core.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>

#include <Eigen/SVD>

#include <stdexcept>

namespace elcore {

namespace {
constexpr auto kLWA = pin::LOCAL_WORLD_ALIGNED;
}

Mat ArmCore::jacobian_at(const VecIn& q) {
  pin::computeJointJacobians(model_, data_, q);
  pin::updateFramePlacement(model_, data_, frame_);
  Mat J6 = Mat::Zero(6, model_.nv);
  pin::getFrameJacobian(model_, data_, frame_, kLWA, J6);
  return selection_ * J6;
}

void ArmCore::jacobian_and_hessian(const VecIn& q, Mat& J, std::vector<Mat>& H) {
  const auto nv = model_.nv;
  pin::computeJointJacobians(model_, data_, q);
  pin::updateFramePlacement(model_, data_, frame_);
  Mat J6 = Mat::Zero(6, nv);
  pin::getFrameJacobian(model_, data_, frame_, kLWA, J6);
  J = selection_ * J6;
  pin::computeJointKinematicHessians(model_, data_);
  pin::Data::Tensor3x hessian(6, nv, nv);
  hessian.setZero();
  pin::getFrameKinematicHessian(model_, data_, frame_, kLWA, hessian);
  // H[k](r, j) = ∂J(r, j)/∂q_k: the tensor's (r, j, k), column-major as the binding's buffer.
  H.assign(static_cast<std::size_t>(nv), Mat());
  Mat H6(6, nv);
  for (Eigen::Index k = 0; k < nv; ++k) {
    for (Eigen::Index j = 0; j < nv; ++j)
      for (Eigen::Index r = 0; r < 6; ++r) H6(r, j) = hessian(r, j, k);
    H[static_cast<std::size_t>(k)] = selection_ * H6;
  }
}

double ArmCore::measure_and_gradient(const std::string& kind, const VecIn& q, Vec& grad) {
  if (kind != "abs_det" && kind != "sigma_min" && kind != "manipulability")
    throw std::invalid_argument("unknown singularity measure " + kind);
  Mat J;
  std::vector<Mat> H;
  jacobian_and_hessian(q, J, H);
  const Eigen::Index n = J.cols();
  Eigen::JacobiSVD<Mat> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Vec& sv = svd.singularValues();
  const Mat& U = svd.matrixU();
  const Mat& V = svd.matrixV();
  const Eigen::Index k = sv.size();
  // dsv(i, c) = u_iᵀ (∂J/∂q_c) v_i
  Mat dsv(k, n);
  for (Eigen::Index c = 0; c < n; ++c) {
    const Mat HV = H[static_cast<std::size_t>(c)] * V;
    for (Eigen::Index i = 0; i < k; ++i) dsv(i, c) = U.col(i).dot(HV.col(i));
  }
  if (kind == "sigma_min") {
    grad = dsv.row(k - 1).transpose();
    return sv[k - 1];
  }
  // Π σ_i and its gradient Σ_i (Π_{l≠i} σ_l) ∂σ_i/∂q (numpy's products, left to right)
  double s = 1.0;
  for (Eigen::Index i = 0; i < k; ++i) s *= sv[i];
  grad = Vec::Zero(n);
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

}  // namespace elcore
