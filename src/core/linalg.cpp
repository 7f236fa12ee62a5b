// The singularity measures of a task Jacobian (elregion/singularity.py,
// SingularityMeasure.of_jacobian) and the core's one instantiation of Eigen's SVD on inline
// matrices (linalg.hpp): Eigen alone (measure.cpp has the measure's gradient, which needs
// Pinocchio's kinematic Hessian).
#include "elregion/arm.hpp"
#include "linalg.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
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

}  // namespace elregion
