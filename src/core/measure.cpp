// The singularity measure of a task Jacobian and its gradient at any q: elregion/singularity.py
// (SingularityMeasure.of_jacobian, value_and_gradient) on Robot.jacobian_and_hessian, the same
// Pinocchio calls (the kinematic Hessian), the same arithmetic.
#include "arm_work.hpp"
#include "linalg.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

namespace elregion {

namespace {

// The singular values of a finite J through the one inline SVD: J itself when it fits in a
// MatJ, else the triangle R of Jᵀ = QR (or of J = QR), which has J's singular values and
// min(rows, cols) of each dimension: a task of at most 6 rows on any number of joints.
VecJ finite_singular_values(const Mat& J) {
  if (J.rows() <= kMaxJoints && J.cols() <= kMaxJoints) return singular_values_inline(MatJ(J));
  const bool wide = J.rows() < J.cols();
  const Eigen::Index k = std::min(J.rows(), J.cols());
  require(k <= kMaxJoints, "a matrix of more than 32 rows and 32 columns");
  const Eigen::HouseholderQR<Mat> qr(wide ? Mat(J.transpose()) : J);
  const MatJ R = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
  return singular_values_inline(R);
}

template <typename Matrix>
double measure_from_values(Measure kind, const Matrix& J) {
  if (!J.allFinite()) return kNaN;  // Eigen's SVD leaves its results unwritten then
  if (J.rows() == 2) {  // the closed forms of SingularityMeasure.of_jacobian
    if (kind == Measure::abs_det && J.cols() == 2)
      return std::abs(J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0));
    const Matrix JJt = J * J.transpose();
    const double a = JJt(0, 0), b = JJt(0, 1), c = JJt(1, 1);
    const double half = 0.5 * (a - c);
    const double root = std::sqrt(half * half + b * b);
    const double lo = std::max(0.5 * (a + c) - root, 0.0), hi = 0.5 * (a + c) + root;
    return kind == Measure::sigma_min ? std::sqrt(lo) : std::sqrt(lo * hi);
  }
  const VecJ sv = [&] {  // in decreasing order, as numpy's
    if constexpr (std::is_same_v<Matrix, MatJ>) return singular_values_inline(J);
    else return finite_singular_values(J);
  }();
  if (kind == Measure::sigma_min) return sv[sv.size() - 1];
  return sv.prod();
}

}  // namespace

void jacobi_svd(const MatJ& J, unsigned int options, VecJ& s, MatJ* U, MatJ* V) {
  Eigen::JacobiSVD<MatJ> svd(J, options);
  s = svd.singularValues();
  if (U != nullptr) *U = svd.matrixU();
  if (V != nullptr) *V = svd.matrixV();
}

double measure_of(Measure kind, const Mat& J) { return measure_from_values(kind, J); }

double measure_of_inline(Measure kind, const MatJ& J) { return measure_from_values(kind, J); }

Vec singular_values(const Mat& J) {
  if (!J.allFinite()) return Vec::Constant(std::min(J.rows(), J.cols()), kNaN);
  return finite_singular_values(J);
}

VecJ singular_values_inline(const MatJ& J) {
  if (!J.allFinite()) return VecJ::Constant(std::min(J.rows(), J.cols()), kNaN);
  VecJ s;
  jacobi_svd(J, 0, s, nullptr, nullptr);
  return s;
}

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
  Eigen::JacobiSVD<MatJ> svd(Jq, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const VecJ& sv = svd.singularValues();
  const MatJ& U = svd.matrixU();
  const MatJ& V = svd.matrixV();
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
