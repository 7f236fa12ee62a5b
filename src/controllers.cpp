// The stateless baselines of the core, as elregion/controllers/dls.py, servo.py and
// transpose.py compute them, operation for operation.
#include "core.hpp"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace elcore {

Vec singular_values(const Mat& J) {
  Eigen::JacobiSVD<Mat> svd(J);
  return svd.singularValues();  // in decreasing order, as numpy's
}

namespace {

template <typename Matrix>
double measure_of_any(const std::string& kind, const Matrix& J) {
  if (J.rows() == 2) {  // the closed forms of SingularityMeasure.of_jacobian
    if (kind == "abs_det" && J.cols() == 2) return std::abs(J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0));
    const Matrix JJt = J * J.transpose();
    const double a = JJt(0, 0), b = JJt(0, 1), c = JJt(1, 1);
    const double half = 0.5 * (a - c);
    const double root = std::sqrt(half * half + b * b);
    const double lo = std::max(0.5 * (a + c) - root, 0.0), hi = 0.5 * (a + c) + root;
    return kind == "sigma_min" ? std::sqrt(lo) : std::sqrt(lo * hi);
  }
  Eigen::JacobiSVD<Matrix> svd(J);
  const auto& sv = svd.singularValues();  // in decreasing order, as numpy's
  if (kind == "sigma_min") return sv[sv.size() - 1];
  return sv.prod();
}

}  // namespace

double measure_of(const std::string& kind, const Mat& J) { return measure_of_any(kind, J); }

double measure_of_inline(const std::string& kind, const MatJ& J) {
  return measure_of_any(kind, J);
}

namespace {

// numpy.linalg.pinv: V diag(1/σ) Uᵀ, σ ≤ 1e-15 σ_max dropped.
Mat pseudo_inverse(const Mat& A) {
  Eigen::JacobiSVD<Mat> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Vec& s = svd.singularValues();
  const double cutoff = 1e-15 * (s.size() ? s[0] : 0.0);
  Vec inv = Vec::Zero(s.size());
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s[i] > cutoff) inv[i] = 1.0 / s[i];
  return svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
}

}  // namespace

InverseJacobianCore::InverseJacobianCore(std::shared_ptr<ArmCore> arm, double kp, double kd,
                                         double sigma_threshold, double lambda_max,
                                         double posture_gain, double joint_damping, bool damped)
    : ControlCore(std::move(arm)), kp_(kp), kd_(kd), sigma_threshold_(sigma_threshold),
      lambda_max_(lambda_max), posture_gain_(posture_gain), joint_damping_(joint_damping),
      damped_(damped) {}

void InverseJacobianCore::compute(double, const Vec& q, const Vec& dq, const Reference& ref,
                                  Vec& tau_raw, double* log) {
  ArmCore& a = *arm_;
  a.kinematics_dot(q, dq);
  a.dynamics(q, dq);
  const Mat& J = a.J;
  const Eigen::Index m = J.rows(), n = J.cols();
  const Vec dx = a.task_error(ref.p_d, ref.R_d);
  const Vec ddx = J * dq - ref.dx_d;
  const Vec a_x = ((ref.ddx_d - kd_ * ddx) - kp_ * dx) - a.dJ * dq;
  const Vec sv = singular_values(J);
  const double sigma_min = sv[sv.size() - 1];
  double lam2 = 0.0;
  if (damped_ && sigma_min < sigma_threshold_) {
    const double r = sigma_min / sigma_threshold_;
    lam2 = lambda_max_ * lambda_max_ * (1.0 - r * r);
  }
  Mat J_inv;
  if (damped_) {
    const Mat JJt = J * J.transpose() + lam2 * Mat::Identity(m, m);
    J_inv = J.transpose() * JJt.partialPivLu().inverse();
  } else if (m == n) {
    Eigen::PartialPivLU<Mat> lu(J);
    bool singular = false;  // numpy.linalg.inv raises on an exact zero pivot: pinv then
    for (Eigen::Index i = 0; i < n; ++i) singular = singular || lu.matrixLU()(i, i) == 0.0;
    J_inv = singular ? pseudo_inverse(J) : Mat(lu.inverse());
  } else {
    J_inv = pseudo_inverse(J);
  }
  Vec ddq = J_inv * a_x;
  if (n > m) {
    const Mat N = Mat::Identity(n, n) - J_inv * J;
    const Vec posture = (ref.ddq_d - posture_gain_ * (q - ref.q_d)) -
                        joint_damping_ * (dq - ref.dq_d);
    ddq += N * posture;
  }
  tau_raw = (a.M * ddq + a.C * dq) + a.G;
  log[0] = sigma_min;
  log[1] = std::sqrt(lam2);
}

namespace {

// servo.py's condition_number: σ_max/σ_min (inf where σ_min = 0).
double condition_number(const Vec& sv) {
  const double lo = sv[sv.size() - 1];
  return lo > 0 ? sv[0] / lo : std::numeric_limits<double>::infinity();
}

// servo.py's singularity_scale.
double singularity_scale(double kappa, bool approaching, double lower, double hard_stop,
                         double leaving_multiplier) {
  if (!(kappa < hard_stop)) return 0.0;  // also NaN
  if (kappa <= lower) return 1.0;
  const double upper =
      approaching ? hard_stop : lower + leaving_multiplier * (hard_stop - lower);
  return 1.0 - (kappa - lower) / (upper - lower);
}

// servo.py's velocity_limit_scale.
double velocity_limit_scale(const Vec& dq, const Vec& limit) {
  double c = std::numeric_limits<double>::infinity();
  bool over = false;
  for (Eigen::Index j = 0; j < dq.size(); ++j) {
    if (std::abs(dq[j]) > limit[j]) {
      over = true;
      c = std::min(c, limit[j] / std::abs(dq[j]));
    }
  }
  return over ? c : 1.0;
}

}  // namespace

ServoCore::ServoCore(std::shared_ptr<ArmCore> arm, ServoGains gains)
    : ControlCore(std::move(arm)), g_(std::move(gains)) {
  if (g_.velocity_limit.size() != arm_->n())
    throw std::invalid_argument("servo: one velocity limit per joint");
  if (!(g_.hard_stop > g_.lower))
    throw std::invalid_argument("servo: the hard stop must lie above the lower threshold");
}

void ServoCore::compute(double, const Vec& q, const Vec& dq, const Reference& ref,
                        Vec& tau_raw, double* log) {
  ArmCore& a = *arm_;
  a.kinematics_dot(q, dq);
  a.dynamics(q, dq);
  const Mat& J = a.J;
  const Eigen::Index n = J.cols();
  const TaskVec dx = a.task_error(ref.p_d, ref.R_d);
  const Vec v = ref.dx_d - g_.kx * dx;
  const Vec dv = ref.ddx_d - g_.kx * (J * dq - ref.dx_d);
  const Vec bias = a.C * dq + a.G;
  Eigen::JacobiSVD<Mat> svd(J, Eigen::ComputeThinU);
  const Vec& sv = svd.singularValues();
  const double kappa = condition_number(sv);
  const Mat J_pinv = pseudo_inverse(J);
  bool approaching = true;  // the probe costs a Jacobian: only where the direction matters
  if (g_.lower < kappa && kappa < g_.hard_stop) {
    Vec u = svd.matrixU().col(sv.size() - 1);
    const Vec q_probe = q + J_pinv * (u * g_.step_scale);
    if (condition_number(singular_values(a.jacobian_at(q_probe))) <= kappa) u = -u;
    approaching = u.dot(v) > 0;
  }
  const double s =
      singularity_scale(kappa, approaching, g_.lower, g_.hard_stop, g_.leaving_multiplier);
  Vec dq_r = s * (J_pinv * v);
  Vec ddq_ff = s * (J_pinv * (dv - a.dJ * dq));
  if (n > J.rows() && g_.posture_gain > 0)
    dq_r = dq_r + (Mat::Identity(n, n) - J_pinv * J) * (g_.posture_gain * (ref.q_d - q));
  if (g_.velocity_limits) {
    const double c = velocity_limit_scale(dq_r, g_.velocity_limit);
    dq_r = c * dq_r;
    ddq_ff = c * ddq_ff;
  }
  const Vec ddq_r = ddq_ff + g_.kv * (dq_r - dq);
  tau_raw = a.M * ddq_r + bias;
  log[0] = kappa;
  log[1] = s;
}

TransposeCore::TransposeCore(std::shared_ptr<ArmCore> arm, double kp, double kd,
                             double joint_damping)
    : ControlCore(std::move(arm)), kp_(kp), kd_(kd), joint_damping_(joint_damping) {}

void TransposeCore::compute(double, const Vec& q, const Vec& dq, const Reference& ref,
                            Vec& tau_raw, double*) {
  ArmCore& a = *arm_;
  a.kinematics(q);
  const Vec dx = a.task_error(ref.p_d, ref.R_d);
  const Vec ddx = a.J * dq - ref.dx_d;
  const Vec force = -kp_ * dx - kd_ * ddx;
  tau_raw = (a.J.transpose() * force + a.gravity(q)) - joint_damping_ * dq;
}

}  // namespace elcore
