// The stateless baselines (baselines.hpp), as elregion/controllers/dls.py, transpose.py and
// servo.py state them, operation for operation.
#include "elregion/baselines.hpp"

#include "linalg.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace elregion {

namespace {

// numpy.linalg.pinv: V diag(1/σ) Uᵀ, σ ≤ 1e-15 σ_max dropped (inline: no heap allocation).
MatJ pseudo_inverse(const MatJ& A) {
  // Eigen's SVD leaves its results unwritten for a non-finite matrix: NaN instead.
  if (!A.allFinite()) return MatJ::Constant(A.cols(), A.rows(), kNaN);
  VecJ s;
  MatJ U, V;
  jacobi_svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV, s, &U, &V);
  const double cutoff = 1e-15 * (s.size() ? s[0] : 0.0);
  VecJ inv = VecJ::Zero(s.size());
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s[i] > cutoff) inv[i] = 1.0 / s[i];
  MatJ Vs = V * inv.asDiagonal();
  MatJ out;
  out.noalias() = Vs * U.transpose();
  return out;
}

// servo.py's condition_number: σ_max/σ_min (inf where σ_min = 0).
double condition_number(const VecJ& sv) {
  const double lo = sv[sv.size() - 1];
  return lo > 0 ? sv[0] / lo : std::numeric_limits<double>::infinity();
}

// servo.py's velocity_limit_scale.
double velocity_limit_scale(const VecJ& dq, const Vec& limit) {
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

ArmLaw::ArmLaw(std::shared_ptr<const ArmModel> model, Vec torque_limit,
                             std::vector<ChannelSpec> channels)
    : arm_(std::move(model)), limit_(std::move(torque_limit)), channels_(std::move(channels)) {
  require(limit_.size() == arm_.n() && (limit_.array() > 0).all(),
          "torque_limit: one limit > 0 per joint [N·m]");
}

InverseJacobianLaw::InverseJacobianLaw(std::shared_ptr<const ArmModel> model,
                                                     DLSParams params, bool damped,
                                                     Vec torque_limit)
    : ArmLaw(std::move(model), std::move(torque_limit),
                    {{"sigma_min", {}}, {"damping", {}}}),
      p_(params), damped_(damped) {
  require(p_.sigma_threshold > 0.0, "dls.sigma_threshold must be > 0 [m]");
}

std::unique_ptr<Law> InverseJacobianLaw::fresh() const {
  return std::make_unique<InverseJacobianLaw>(arm_.shared(), p_, damped_, limit_);
}

void InverseJacobianLaw::compute(double, const VecIn& q, const VecIn& dq,
                                        const Reference& ref, Vec& tau, Vec& tau_raw,
                                        double* log) {
  // Every intermediate is inline (VecJ, MatJ, TaskVec): a step allocates nothing.
  Arm& a = arm_;
  a.kinematics_dot(q, dq);
  a.dynamics(q, dq);
  const MatJ J = a.J;
  const Eigen::Index m = J.rows(), n = J.cols();
  const TaskVec dx = a.task_error(ref.p_d, ref.R_d);
  const TaskVec ddx = J * dq - ref.dx_d;
  TaskVec dJdq;
  dJdq.noalias() = a.dJ * dq;
  const TaskVec a_x = ((ref.ddx_d - p_.kd * ddx) - p_.kp * dx) - dJdq;
  const VecJ sv = singular_values_inline(J);
  const double sigma_min = sv[sv.size() - 1];
  double lam2 = 0.0;
  if (damped_ && sigma_min < p_.sigma_threshold) {
    const double r = sigma_min / p_.sigma_threshold;
    lam2 = p_.lambda_max * p_.lambda_max * (1.0 - r * r);
  }
  MatJ J_inv;
  if (damped_) {
    MatJ JJt = J * J.transpose();
    JJt.diagonal().array() += lam2;
    const MatJ JJt_inv = Eigen::PartialPivLU<MatJ>(JJt).inverse();
    J_inv.noalias() = J.transpose() * JJt_inv;
  } else if (m == n) {
    Eigen::PartialPivLU<MatJ> lu(J);
    bool singular = false;  // numpy.linalg.inv raises on an exact zero pivot: pinv then
    for (Eigen::Index i = 0; i < n; ++i) singular = singular || lu.matrixLU()(i, i) == 0.0;
    J_inv = singular ? pseudo_inverse(J) : MatJ(lu.inverse());
  } else {
    J_inv = pseudo_inverse(J);
  }
  VecJ ddq = J_inv * a_x;
  if (n > m) {
    MatJ N = -J_inv * J;
    N.diagonal().array() += 1.0;
    const VecJ posture = (ref.ddq_d - p_.posture_gain * (q - ref.q_d)) -
                         p_.joint_damping * (dq - ref.dq_d);
    ddq += N * posture;
  }
  tau_raw.noalias() = a.M * ddq;  // products straight into the output: no temporary
  tau_raw.noalias() += a.C * dq;
  tau_raw += a.G;
  saturate(tau_raw, limit_, tau);
  log[0] = sigma_min;
  log[1] = std::sqrt(lam2);
}

TransposeLaw::TransposeLaw(std::shared_ptr<const ArmModel> model,
                                         TransposeParams params, Vec torque_limit)
    : ArmLaw(std::move(model), std::move(torque_limit), {}), p_(params) {}

std::unique_ptr<Law> TransposeLaw::fresh() const {
  return std::make_unique<TransposeLaw>(arm_.shared(), p_, limit_);
}

void TransposeLaw::compute(double, const VecIn& q, const VecIn& dq, const Reference& ref,
                                  Vec& tau, Vec& tau_raw, double*) {
  Arm& a = arm_;
  a.kinematics(q);
  const TaskVec dx = a.task_error(ref.p_d, ref.R_d);
  TaskVec ddx;
  ddx.noalias() = a.J * dq;
  ddx -= ref.dx_d;
  const TaskVec force = -p_.kp * dx - p_.kd * ddx;
  tau_raw.noalias() = a.J.transpose() * force;  // straight into the output: no temporary
  tau_raw += a.gravity(q);
  tau_raw -= p_.joint_damping * dq;
  saturate(tau_raw, limit_, tau);
}

double singularity_scale(double kappa, bool approaching, double lower, double hard_stop,
                         double leaving_multiplier) {
  if (!(kappa < hard_stop)) return 0.0;  // also NaN
  if (kappa <= lower) return 1.0;
  const double upper =
      approaching ? hard_stop : lower + leaving_multiplier * (hard_stop - lower);
  return 1.0 - (kappa - lower) / (upper - lower);
}

ServoLaw::ServoLaw(std::shared_ptr<const ArmModel> model, ServoParams params,
                                 Vec velocity_limit, Vec torque_limit)
    : ArmLaw(std::move(model), std::move(torque_limit),
                    {{"condition_number", {}}, {"servo_scale", {}}}),
      p_(params), velocity_limit_(std::move(velocity_limit)) {
  require(velocity_limit_.size() == arm_.n(), "servo: one velocity limit per joint");
  require(p_.hard_stop_singularity_threshold > p_.lower_singularity_threshold,
          "servo: the hard stop must lie above the lower threshold");
}

std::unique_ptr<Law> ServoLaw::fresh() const {
  return std::make_unique<ServoLaw>(arm_.shared(), p_, velocity_limit_, limit_);
}

void ServoLaw::compute(double, const VecIn& q, const VecIn& dq, const Reference& ref,
                              Vec& tau, Vec& tau_raw, double* log) {
  // Every intermediate is inline (VecJ, MatJ, TaskVec): a step allocates nothing.
  Arm& a = arm_;
  a.kinematics_dot(q, dq);
  a.dynamics(q, dq);
  const MatJ J = a.J;
  const Eigen::Index n = J.cols();
  const TaskVec dx = a.task_error(ref.p_d, ref.R_d);
  const TaskVec v = ref.dx_d - p_.kx * dx;
  const TaskVec dv = ref.ddx_d - p_.kx * (J * dq - ref.dx_d);
  VecJ bias;
  bias.noalias() = a.C * dq;
  bias += a.G;
  if (!J.allFinite()) {  // no SVD of a non-finite Jacobian (Eigen leaves it unwritten)
    tau_raw.setConstant(kNaN);
    tau.setConstant(kNaN);
    log[0] = log[1] = kNaN;
    return;
  }
  VecJ sv;
  MatJ U;
  jacobi_svd(J, Eigen::ComputeThinU, sv, &U, nullptr);
  const double kappa = condition_number(sv);
  const MatJ J_pinv = pseudo_inverse(J);
  bool approaching = true;  // the probe costs a Jacobian: only where the direction matters
  const double lo = p_.lower_singularity_threshold, hi = p_.hard_stop_singularity_threshold;
  if (lo < kappa && kappa < hi) {
    TaskVec u = U.col(sv.size() - 1);
    const VecJ q_probe = q + J_pinv * (u * p_.singularity_step_scale);
    MatJ J_probe;
    a.jacobian_at(q_probe, J_probe);
    if (condition_number(singular_values_inline(J_probe)) <= kappa) u = -u;
    approaching = u.dot(v) > 0;
  }
  const double s =
      singularity_scale(kappa, approaching, lo, hi, p_.leaving_singularity_threshold_multiplier);
  VecJ dq_r = s * (J_pinv * v);
  TaskVec dJdq;
  dJdq.noalias() = a.dJ * dq;
  const TaskVec dv_bias = dv - dJdq;
  VecJ ddq_ff = s * (J_pinv * dv_bias);
  if (n > J.rows() && p_.posture_gain > 0) {
    MatJ N = -J_pinv * J;
    N.diagonal().array() += 1.0;
    const VecJ posture = p_.posture_gain * (ref.q_d - q);
    dq_r = dq_r + N * posture;
  }
  if (p_.velocity_limits) {
    const double c = velocity_limit_scale(dq_r, velocity_limit_);
    dq_r = c * dq_r;
    ddq_ff = c * ddq_ff;
  }
  const VecJ ddq_r = ddq_ff + p_.kv * (dq_r - dq);
  tau_raw.noalias() = a.M * ddq_r;
  tau_raw += bias;
  saturate(tau_raw, limit_, tau);
  log[0] = kappa;
  log[1] = s;
}

}  // namespace elregion
