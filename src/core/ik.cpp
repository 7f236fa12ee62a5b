// The inverse kinematics of a task-space reference (ik.hpp).
#include "elregion/ik.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace elregion {

TaskIK::TaskIK(std::shared_ptr<const ArmModel> model, Vec lower, Vec upper, IKParams params)
    : arm_(std::move(model)), lower_(std::move(lower)), upper_(std::move(upper)),
      params_(params) {
  const Eigen::Index n = arm_.n();
  require(lower_.size() == n && upper_.size() == n, "the IK needs one limit pair per joint");
  require(!lower_.hasNaN() && !upper_.hasNaN() && (lower_.array() <= upper_.array()).all(),
          "the IK's joint limits must be ordered (lower <= upper)");
  require(params_.tolerance > 0 && params_.iterations >= 0 && params_.first_iterations >= 0 &&
              params_.max_step > 0 && params_.damping >= 0 && params_.band > 0 &&
              params_.feedback >= 0 && params_.feedback_speed > 0 &&
              params_.posture_gain >= 0 && params_.posture_speed > 0,
          "IK settings: tolerance, max_step, band, feedback_speed, posture_speed > 0; the "
          "others >= 0");
  held_ = Eigen::Array<bool, Eigen::Dynamic, 1>::Constant(n, false);
  JA_ = Mat::Zero(arm_.m(), n);
  z_ = Vec::Zero(n);
  dz_ = Vec::Zero(n);
  step_ = Vec::Zero(n);
  q_ = v_ = a_ = Vec::Zero(n);
}

void IKState::resize(Eigen::Index n) {
  q = dq = ddq = q_rest = jerk = Vec::Zero(n);
}

TaskIK::TaskIK(const TaskIK& other)
    : TaskIK(other.arm_.shared(), other.lower_, other.upper_, other.params_) {}

void TaskIK::clip(Vec& q) const { q = q.cwiseMax(lower_).cwiseMin(upper_); }

Vec3 TaskIK::position_of(const VecIn& x_d) const {
  const Mat& S = arm_.model().info().selection;
  require(!arm_.pose() && x_d.size() == S.rows(),
          "a position target needs one value per task coordinate");
  return S.leftCols<3>().transpose() * x_d;
}

void TaskIK::damped_solve(const TaskVec& b, Vec& x, TaskVec* y_out) {
  if (!decomposed_) {
    JA_ = arm_.J;
    for (Eigen::Index j = 0; j < JA_.cols(); ++j)
      if (held_[j]) JA_.col(j).setZero();
    // On MatJ, the type of the law's eigen-decompositions: Eigen's solver compiled once.
    const MatJ A = JA_ * JA_.transpose();
    const Eigen::SelfAdjointEigenSolver<MatJ> eig(A);
    const auto& ev = eig.eigenvalues();
    const double smin2 = std::max(ev.minCoeff(), 0.0);
    const double band2 = params_.band * params_.band;
    double lambda2 = 0.0;
    if (smin2 < band2) {  // λ² = λ_max² (1 − σ²/band²)²: continuous, with its slope, at the band
      const double r = 1.0 - smin2 / band2;
      lambda2 = params_.damping * params_.damping * r * r;
    }
    vectors_ = eig.eigenvectors();
    smallest_ = smin2;
    lambda2_ = lambda2;
    inverse_.resize(ev.size());
    for (Eigen::Index i = 0; i < ev.size(); ++i) {
      const double d = std::max(ev[i], 0.0) + lambda2;
      inverse_[i] = d > 0.0 ? 1.0 / d : 0.0;
    }
    decomposed_ = true;
  }
  const TaskVec y = vectors_ * inverse_.cwiseProduct(vectors_.transpose() * b);
  x.noalias() = JA_.transpose() * y;
  if (y_out != nullptr) *y_out = y;
}

bool TaskIK::hold_blocked(const Vec& q, const Vec& step) {
  bool more = false;
  for (Eigen::Index j = 0; j < q.size(); ++j) {
    if (held_[j]) continue;
    if ((q[j] <= lower_[j] && step[j] < 0.0) || (q[j] >= upper_[j] && step[j] > 0.0)) {
      held_[j] = true;
      more = true;
    }
  }
  if (more) forget();
  return more;
}

double TaskIK::correct(Vec& q, const Vec3& p_d, const Mat3& R_d, int iterations) {
  const Eigen::Index n = q.size();
  for (int it = 0;; ++it) {
    arm_.kinematics(q);
    forget();
    error_ = arm_.task_error(p_d, R_d);
    const double residual = error_.norm();
    if (!(residual >= params_.tolerance) || it >= iterations) return residual;
    if (held_.any()) forget();
    held_.setConstant(false);
    for (Eigen::Index pass = 0; pass <= n; ++pass) {
      damped_solve(-error_, step_);
      if (!hold_blocked(q, step_)) break;
    }
    const double largest = step_.cwiseAbs().maxCoeff();
    if (largest > params_.max_step) step_ *= params_.max_step / largest;
    q += step_;
    clip(q);
  }
}

TaskVec TaskIK::feedback(double gain) const {
  const double size = gain * error_.norm();
  if (size <= params_.feedback_speed) return gain * error_;
  return (params_.feedback_speed / error_.norm()) * error_;
}

TaskVec TaskIK::feedback_rate(double gain, const TaskVec& error_rate) const {
  const double norm = error_.norm();
  if (gain * norm <= params_.feedback_speed) return gain * error_rate;
  const TaskVec unit = error_ / norm;  // d/dt (v e / |e|) = v (ė − ê (ê·ė)) / |e|
  return (params_.feedback_speed / norm) * (error_rate - unit * unit.dot(error_rate));
}

void TaskIK::velocity(const IKState& state, const Vec& q, const VecIn& dx_d, double gain,
                      Vec& dq) {
  const Eigen::Index n = q.size();
  held_.setConstant(false);
  forget();
  const TaskVec b = dx_d - feedback(gain);  // the path's rate, and the error's decay
  for (Eigen::Index pass = 0; pass <= n; ++pass) {
    z_ = (posture_ * weight_) * (state.q_rest - q);
    for (Eigen::Index j = 0; j < n; ++j)
      if (held_[j]) z_[j] = 0.0;
    TaskVec Jz;  // the products straight into inline vectors: nothing allocated
    Jz.noalias() = arm_.J * z_;
    damped_solve(b - Jz, step_, &y_);
    dq = step_ + z_;
    if (!hold_blocked(q, dq)) break;
  }
}

void TaskIK::acceleration(const IKState& state, const Vec& q, const Vec& dq, const VecIn& dx_d,
                          const VecIn& ddx_d, double gain, Vec& ddq) {
  const Eigen::Index n = q.size();
  arm_.kinematics_dot(q, dq);  // J as decomposed (the same q), and J̇ at (q, q̇)
  TaskVec error_rate;
  error_rate.noalias() = arm_.J * dq;
  error_rate -= dx_d;
  for (Eigen::Index pass = 0; pass <= n; ++pass) {
    dz_ = posture_ * (dweight_ * (state.q_rest - q) - weight_ * dq);
    z_.noalias() = arm_.dJ.transpose() * y_;  // J̇ᵀ y: the rate of the inverse itself
    for (Eigen::Index j = 0; j < n; ++j)
      if (held_[j]) dz_[j] = z_[j] = 0.0;
    TaskVec rhs = ddx_d - feedback_rate(gain, error_rate);
    rhs.noalias() -= arm_.dJ * dq;
    rhs.noalias() -= arm_.J * dz_;
    rhs.noalias() -= JA_ * z_;
    if (lambda2_ > 0.0) {  // d/dt (J Jᵀ + λ² I)⁻¹ has a term in the rate of λ²
      const TaskVec v = vectors_.col(0);  // σ_min²'s eigenvector (the eigenvalues increase)
      VecJ Jv;
      Jv.noalias() = JA_.transpose() * v;
      TaskVec dJJv;
      dJJv.noalias() = arm_.dJ * Jv;
      const double dsmallest = 2.0 * v.dot(dJJv);
      const double band2 = params_.band * params_.band;
      const double dlambda2 = params_.damping * params_.damping * 2.0 *
                              (1.0 - smallest_ / band2) * (-dsmallest / band2);
      rhs -= dlambda2 * y_;
    }
    damped_solve(rhs, step_);
    ddq = step_ + dz_ + z_;
    bool more = false;  // a joint at rest on a limit that this would push past: held
    for (Eigen::Index j = 0; j < n; ++j) {
      if (held_[j] || dq[j] != 0.0) continue;
      if ((q[j] <= lower_[j] && ddq[j] < 0.0) || (q[j] >= upper_[j] && ddq[j] > 0.0)) {
        held_[j] = true;
        more = true;
      }
    }
    if (!more) break;
    forget();
  }
}

double TaskIK::solve(IKState& state, double t, const Vec3& p_d, const Mat3& R_d,
                     const VecIn& dx_d, const VecIn& ddx_d, const VecIn& seed) {
  const Eigen::Index n = arm_.n(), m = arm_.m();
  require(dx_d.size() == m && ddx_d.size() == m,
          "the target's velocity and acceleration need one value per task coordinate");
  Vec& q = q_;
  int iterations = params_.iterations;
  const double h = state.started ? std::max(t - state.t, 0.0) : 0.0;
  if (state.started) {
    q = state.q + h * state.dq + (0.5 * h * h) * state.ddq;
    if (state.has_jerk) q += (h * h * h / 6.0) * state.jerk;
  } else {
    require(seed.size() == n, "the IK's seed needs one value per joint");
    q = seed;
    iterations = params_.first_iterations;
  }
  clip(q);
  const double residual = correct(q, p_d, R_d, iterations);  // arm_: the pass at q
  if (!state.started) state.q_rest = q;
  // The feedback that removes what the predictor left, stable on any grid (gain·h <= 0.5).
  const double gain = h > 0.0 ? std::min(params_.feedback, 0.5 / h) : params_.feedback;
  // The posture term of a redundant arm acts while the path moves: w = |ẋ_d| / (|ẋ_d| + v0).
  const double speed = dx_d.norm(), v0 = params_.posture_speed;
  posture_ = n > m ? params_.posture_gain : 0.0;
  weight_ = speed / (speed + v0);
  dweight_ = speed > 0.0 ? v0 * (dx_d.dot(ddx_d) / speed) / ((speed + v0) * (speed + v0)) : 0.0;
  Vec &dq = v_, &ddq = a_;
  velocity(state, q, dx_d, gain, dq);
  acceleration(state, q, dq, dx_d, ddx_d, gain, ddq);
  if (state.started && h > 0.0) {
    state.jerk = (ddq - state.ddq) / h;
    state.has_jerk = true;
  } else if (!state.started) {
    state.has_jerk = false;
  }
  state.started = true;
  state.t = t;
  state.q = q;
  state.dq = dq;
  state.ddq = ddq;
  return residual;
}

}  // namespace elregion
