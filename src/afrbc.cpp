// AFRBC in the core: the same operations, in the same order, as
// elregion/controllers/afrbc/controller.py (compute, advance), push.py (RegionPushes),
// elregion/potentials.py (region_push, task_pull), elregion/fuzzy (RuleBase._scalar2,
// JointGaussianBasis), elregion/controllers/observer.py and afrbc/approximator.py.
#include "afrbc.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace elcore {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

// Python's float modulo (the sign of the divisor), as regions/base.py's _wrap uses it.
double py_mod(double a, double b) {
  double r = std::fmod(a, b);
  if (r != 0.0 && ((r < 0.0) != (b < 0.0))) r += b;
  return r;
}

double wrap(double d) { return py_mod(d + M_PI, 2 * M_PI) - M_PI; }

// FuzzyVariable._window: the first firing set and the grades of the firing sets.
int window(const FuzzyInput& v, double x, double* grades, int& count) {
  const auto& c = v.centres;
  const int p = static_cast<int>(c.size());
  if (x != x) {  // NaN: every grade NaN, as Python's
    for (int i = 0; i < p; ++i) grades[i] = kNaN;
    count = p;
    return 0;
  }
  x = std::min(std::max(x, v.lo), v.hi);
  if (!v.gaussian) {
    if (x <= c[0]) {
      grades[0] = 1.0;
      count = 1;
      return 0;
    }
    if (x >= c[p - 1]) {
      grades[0] = 1.0;
      count = 1;
      return p - 1;
    }
    const int k = static_cast<int>(std::upper_bound(c.begin(), c.end(), x) - c.begin()) - 1;
    const double lo = c[k], hi = c[k + 1], w = hi - lo;
    grades[0] = (hi - x) / w;
    grades[1] = (x - lo) / w;
    count = 2;
    return k;
  }
  for (int i = 0; i < p; ++i) grades[i] = std::exp(-std::pow((x - c[i]) / v.sigmas[i], 2.0));
  count = p;
  return 0;
}

// lowpass of afrbc/state.py.
double lowpass(double last, double value, double h, double time_constant) {
  if (time_constant <= 0.0 || std::isnan(last) || !(h > 0.0)) return value;
  return last + (h / (time_constant + h)) * (value - last);
}

template <typename A, typename B>
double dot(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  return a.dot(b);
}

}  // namespace

double RuleBase2::operator()(double a, double b) const {
  if (a != a || b != b) return kNaN;
  double w1[64], w2[64];
  int n1 = 0, n2 = 0;
  const auto most = static_cast<std::size_t>(kFuzzyMaxSets);
  if (x1.centres.size() > most || x2.centres.size() > most)
    throw std::invalid_argument("at most 64 sets per fuzzy input");
  const int i = window(x1, a, w1, n1);
  const int j = window(x2, b, w2, n2);
  double num = 0.0;
  if (product) {
    for (int ia = 0; ia < n1; ++ia) {
      double row = 0.0;
      for (int jb = 0; jb < n2; ++jb) row += w2[jb] * rows(i + ia, j + jb);
      num += w1[ia] * row;
    }
    double s1 = 0.0, s2 = 0.0;
    for (int ia = 0; ia < n1; ++ia) s1 += w1[ia];
    for (int jb = 0; jb < n2; ++jb) s2 += w2[jb];
    return num / (s1 * s2);
  }
  double den = 0.0;
  for (int ia = 0; ia < n1; ++ia) {
    double row = 0.0, ws_sum = 0.0;
    for (int jb = 0; jb < n2; ++jb) {
      const double ws = w1[ia] < w2[jb] ? w1[ia] : w2[jb];
      row += ws * rows(i + ia, j + jb);
      ws_sum += ws;
    }
    num += row;
    den += ws_sum;
  }
  return num / den;
}

AFRBCCore::AFRBCCore(std::shared_ptr<ArmCore> arm, AFRBCSpec spec)
    : ControlCore(std::move(arm)), p_(std::move(spec)) {
  n_ = arm_->n();
  m_ = arm_->m();
  r_ = static_cast<Eigen::Index>(p_.regions.size());
  ri_ = static_cast<Eigen::Index>(p_.task_regions.size());
  redundant_ = n_ > m_;
  if (n_ > kMaxJoints)
    throw std::invalid_argument("the compiled AFRBC takes at most " +
                                std::to_string(kMaxJoints) + " joints");
  auto need = [&](const Vec& v, Eigen::Index size, const char* name) {
    if (v.size() != size) throw std::invalid_argument(std::string("AFRBC spec: ") + name +
                                                      " has the wrong size");
  };
  need(p_.K2, n_, "K2");
  need(p_.Lambda, n_, "Lambda");
  need(p_.torque_limit, n_, "torque_limit");
  if (p_.has_budget) need(p_.budget, n_, "budget");
  if (p_.mp < 0 || p_.mp > m_) throw std::invalid_argument("AFRBC spec: mp out of range");
  for (const auto& r : p_.regions) {
    if (r.shape < 0 || r.shape > 3) throw std::invalid_argument("region shape out of range");
    if (r.shape <= 1 && (r.joint < 0 || r.joint >= n_))
      throw std::invalid_argument("region joint out of range");
    if (r.joints.size() != r.values.size() || (r.shape == 2 && r.joints.empty()) ||
        (r.shape == 2 && r.revolutes.size() != r.joints.size()))
      throw std::invalid_argument("region joints: one value (and one revolute flag) each");
    // A value region's joints are distinct (its offset vector is inline); a measure region's
    // factors may name a joint twice (q_j = 0 and q_j = π).
    std::vector<bool> seen(static_cast<std::size_t>(n_), false);
    for (int j : r.joints) {
      if (j < 0 || j >= n_ || (r.shape == 2 && seen[static_cast<std::size_t>(j)]))
        throw std::invalid_argument("region joints: distinct joints of the arm");
      seen[static_cast<std::size_t>(j)] = true;
    }
    if (r.tuner < 0 || r.tuner > 4 || (r.tuner >= 3 && r.shape != 0))
      throw std::invalid_argument("region tuner: 0 to 2, or a table (3, 4) on a set q_j = c");
    if (r.shape == 3 && !(r.s_b > 0.0)) throw std::invalid_argument("region s_b must be > 0");
    if (r.shape == 3 && r.measure != "abs_det" && r.measure != "sigma_min" &&
        r.measure != "manipulability")
      throw std::invalid_argument("unknown singularity measure " + r.measure);
  }
  for (const auto& r : p_.task_regions) need(r.center, p_.mp, "task region centre");
  if (p_.fuzzy && p_.basis_full) {
    need(p_.gamma, n_, "gamma");
    need(p_.theta_max, n_, "theta_max");
    const auto inputs = static_cast<Eigen::Index>(p_.full_inputs.size());
    if (inputs != n_ && inputs != 2 * n_)
      throw std::invalid_argument("AFRBC spec: the full basis takes q or (q, q̇)");
    rows_ = 1;
    for (const auto& in : p_.full_inputs) {
      const auto sets = static_cast<Eigen::Index>(in.centres.size());
      if (sets < 1 || sets > kFuzzyMaxSets ||
          (in.gaussian && in.sigmas.size() != in.centres.size()))
        throw std::invalid_argument("AFRBC spec: 1 to 64 sets per basis input");
      if (rows_ > kFuzzyMaxRules / sets) throw std::invalid_argument("AFRBC spec: too many rules");
      rows_ *= sets;
    }
  } else if (p_.fuzzy) {
    need(p_.basis_lo, n_, "basis_lo");
    need(p_.basis_hi, n_, "basis_hi");
    need(p_.basis_inv_w, n_, "basis_inv_w");
    need(p_.gamma, n_, "gamma");
    need(p_.theta_max, n_, "theta_max");
    if (p_.basis_centres.rows() != n_ || p_.basis_centres.cols() < 2)
      throw std::invalid_argument("AFRBC spec: basis_centres must be (n, p)");
    const Eigen::Index sets = p_.basis_centres.cols();
    if (p_.basis_dq) need(p_.dq_centres, sets, "dq_centres");
    rows_ = p_.basis_dq ? sets * sets : sets;
  }
  dynamics_ = p_.use_nominal || p_.K2_matrix;
  // coefficients, k_p, k_x, theta_norm, push_norm, potential, z2, A1, alpha1, s,
  // budget_scale, torque_guard, [theta]: the order of AFRBC.channels.
  channels_ = static_cast<int>(r_ + 1 + ri_ + 3 + 3 * n_ + 1 + 2 +
                               (p_.log_theta ? rows_ * n_ : 0));
  // The workspaces, sized once.
  pu_.rho = Vec::Zero(r_);
  pu_.coefficients = Vec::Zero(r_);
  pu_.filtered = Vec::Zero(r_);
  pu_.weight = Vec::Zero(r_);
  pu_.side = Mat::Zero(r_, n_);
  if (p_.fuzzy) {
    if (!p_.basis_full) {
      mu_ = Mat::Zero(n_, p_.basis_centres.cols());
      nu_ = Mat::Zero(n_, p_.basis_centres.cols());
    }
    full_xi_ = Vec::Zero(p_.basis_full ? rows_ : 0);
    xi_ = Mat::Zero(rows_, n_);
    u_theta_rate_ = Mat::Zero(rows_, n_);
  }
  k_x_now_ = Vec::Zero(ri_);
  k_x_keep_ = Vec::Zero(ri_);
  const auto ri = static_cast<std::size_t>(ri_);
  tr_values_.assign(ri, 0.0);
  tr_outs_.assign(ri, 0.0);
  tr_gates_.assign(ri, 0.0);
  tr_levels_.assign(ri, 0.0);
  tr_grads_.assign(ri, TaskVec::Zero(p_.mp));
  tr_dgates_.assign(ri, TaskVec::Zero(p_.mp));
  reset();
}

void AFRBCCore::reset() {
  t_ = kNaN;
  theta_ = Mat::Zero(rows_, n_);
  coef_ = Vec::Constant(r_, kNaN);
  k_p_ = kNaN;
  k_x_ = Vec::Constant(ri_, kNaN);
  alpha1_ = VecJ::Constant(n_, kNaN);
  alpha1_dot_ = VecJ::Zero(n_);
  side_ = Mat::Zero(r_, n_);
  q_hat_ = VecJ::Constant(n_, kNaN);
  v_hat_ = VecJ::Zero(n_);
  a_hat_ = VecJ::Zero(n_);
  d_hat_ = VecJ::Zero(n_);
  u_rate_ = false;
}

void AFRBCCore::advance(double dt) {
  if (u_rate_) {  // Approximator.integrate
    theta_ += dt * u_theta_rate_;
    if (p_.theta_bounded)
      for (Eigen::Index j = 0; j < n_; ++j)
        theta_.col(j) = theta_.col(j).cwiseMax(-p_.theta_max[j]).cwiseMin(p_.theta_max[j]);
  }
  t_ = u_t_;
  coef_ = u_coef_;
  k_p_ = u_k_p_;
  k_x_ = u_k_x_;
  alpha1_ = u_alpha1_;
  alpha1_dot_ = u_alpha1_dot_;
  side_ = u_side_;
  q_hat_ = u_q_hat_;
  v_hat_ = u_v_hat_;
  a_hat_ = u_a_hat_;
  d_hat_ = u_d_hat_;
}

double AFRBCCore::region_rho(const RegionSpec& r, const VecIn& q, const MatJ* J) const {
  switch (r.shape) {
    case 1: {  // JointLimitRegion.rho
      const double gap = r.upper ? r.value - q[r.joint] : q[r.joint] - r.value;
      return std::max(gap, 0.0) / r.radius;
    }
    case 0: {  // JointRegion.rho
      const double d = q[r.joint] - r.value;
      return std::abs(r.revolute ? wrap(d) : d) / r.radius;
    }
    case 2: {  // ValueRegion.rho
      double ss = 0.0;
      for (std::size_t i = 0; i < r.joints.size(); ++i) {
        const double d0 = q[r.joints[i]] - r.values[i];
        const double d = r.revolutes[i] ? wrap(d0) : d0;
        ss += d * d;
      }
      return std::sqrt(ss) / r.radius;
    }
    default: {  // MeasureRegion.rho: s with the factors of the q_j = c sets divided out
      double s = J ? measure_of_inline(r.measure, *J)
                   : measure_of(r.measure, arm_->jacobian_at(q));
      for (std::size_t i = 0; i < r.joints.size(); ++i) {
        const double h = std::abs(2.0 * std::sin(0.5 * (q[r.joints[i]] - r.values[i])));
        if (h < 1e-6) {
          VecJ grad;
          return measure_distance(r, q, grad);
        }
        s /= h;
      }
      return s / r.s_b;
    }
  }
}

// MeasureRegion.distance (its _deflated): s_c and ∂s_c/∂q, a hair beside a q_j = c set.
// The only part of a step that allocates (an SVD and the kinematic Hessian), inside the region.
double AFRBCCore::measure_distance(const RegionSpec& r, const VecIn& q_in, VecJ& grad) const {
  Vec q = q_in;
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    const int j = r.joints[i];
    const double c = r.values[i];
    const double d = wrap(q_in[j] - c);
    if (std::abs(d) < 1e-6) q[j] = c + (d >= 0 ? 1e-6 : -1e-6);
  }
  Vec g;
  double s = arm_->measure_and_gradient(r.measure, q, g);
  grad = g;
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    const int j = r.joints[i];
    const double half = 0.5 * (q[j] - r.values[i]);
    const double sn = std::sin(half);
    const double h = std::abs(2.0 * sn);
    const double dh = (sn > 0 ? 1.0 : (sn < 0 ? -1.0 : 0.0)) * std::cos(half);
    const double s_new = s / h;
    grad = grad / h;
    grad[j] -= s_new * dh / h;
    s = s_new;
  }
  grad = grad / r.s_b;
  return s / r.s_b;
}

double AFRBCCore::region_distance(const RegionSpec& r, const VecJ& q, VecJ& grad) const {
  grad = VecJ::Zero(n_);
  switch (r.shape) {
    case 1:  // JointLimitRegion.distance
      grad[r.joint] = (r.upper ? -1.0 : 1.0) / r.radius;
      return region_rho(r, q, nullptr);
    case 0: {  // JointRegion.distance
      const double d0 = q[r.joint] - r.value;
      const double d = r.revolute ? wrap(d0) : d0;
      grad[r.joint] = (d >= 0 ? 1.0 : -1.0) / r.radius;
      return std::abs(d) / r.radius;
    }
    case 2: {  // ValueRegion.distance: along q_D − c_D (+q_D at the set itself)
      VecJ d(static_cast<Eigen::Index>(r.joints.size()));
      for (std::size_t i = 0; i < r.joints.size(); ++i) {
        const double d0 = q[r.joints[i]] - r.values[i];
        d[static_cast<Eigen::Index>(i)] = r.revolutes[i] ? wrap(d0) : d0;
      }
      double ss = 0.0;
      for (Eigen::Index i = 0; i < d.size(); ++i) ss += d[i] * d[i];
      const double norm = std::sqrt(ss);
      if (norm > 1e-15) {
        for (std::size_t i = 0; i < r.joints.size(); ++i)
          grad[r.joints[i]] = d[static_cast<Eigen::Index>(i)] / (norm * r.radius);
      } else {
        grad[r.joints[0]] = 1.0 / r.radius;
      }
      return norm / r.radius;
    }
    default:
      return measure_distance(r, q, grad);
  }
}

void AFRBCCore::pushes(const VecJ& q, const VecJ& dq, double h, const VecIn& q_d,
                       Pushes& out) const {
  out.push = VecJ::Zero(n_);
  out.full = VecJ::Zero(p_.full_external ? n_ : 0);
  out.coefficients.setOnes();
  out.filtered = coef_;
  out.side.setZero();
  out.weight.setOnes();
  out.potential = 0.0;
  const int N = p_.N;
  for (Eigen::Index i = 0; i < r_; ++i) {
    const RegionSpec& reg = p_.regions[i];
    // ρ alone first (cheap; a measure's gradient, a kinematic Hessian, only inside). J_ is the
    // arm's J at this q: the same calls as Robot.jacobian(q), so the same numbers.
    const double rho_i = region_rho(reg, q, &J_);
    out.rho[i] = rho_i;
    if (rho_i >= 1.0) continue;
    if (reg.passable) {  // pass_weight of the reference's own ρ
      const double x = (region_rho(reg, q_d, nullptr) - 1.0) / p_.pass_band;
      out.weight[i] = x <= 0.0 ? 0.0 : (x >= 1.0 ? 1.0 : x * x * (3.0 - 2.0 * x));
      if (out.weight[i] == 0.0) continue;
    }
    // Region.geometry: ρ, ∂ρ/∂q (the side kept near the set) and the approach rate.
    VecJ grad;
    const double rho_g = region_distance(reg, q, grad);
    if (rho_g < p_.side_band && dot(grad, side_.row(i).transpose()) < 0.0) grad = -grad;
    const double approach = -reg.radius * dot(grad, dq);
    double raw;
    if (reg.tuner == 0) {
      raw = reg.fixed;
    } else if (reg.tuner >= 3) {  // the paper's tables on the joint's own angle and rate
      const double a = reg.tuner == 3 ? q[reg.joint] - reg.value
                                      : q[reg.joint] - reg.value + M_PI;
      double w = py_mod(a + M_PI, 2 * M_PI) - M_PI;  // singularity.wrap_angle: (−π, π]
      if (w <= -M_PI + 1e-12) w = M_PI;
      raw = (reg.tuner == 3 ? p_.table_i : p_.table_ii)(w, dq[reg.joint]);
    } else {
      const double x = (rho_g * (1.0 + p_.push_margin) - p_.tuning_lo) / p_.tuning_span;
      const double xc = x > 0.0 ? x : 0.0;
      const RuleBase2& sys = reg.tuner == 1 ? p_.tuner_external : p_.tuner_internal;
      raw = xc >= 1.0 ? p_.tuner_out_min : sys(xc, approach);
    }
    const double coef = lowpass(coef_[i], raw, h, p_.tuning_filter);
    out.filtered[i] = out.coefficients[i] = coef;
    out.side.row(i) = grad.transpose();
    // region_push: factor · ∂ρ/∂q, capped, and the potential.
    const double c = out.weight[i] * coef;
    const double r = std::max(rho_g, 1e-12);
    const double f = reg.scale * (1.0 / (r * r) - 1.0);
    if (f <= 0.0) continue;
    const double fn1 = std::pow(f, N - 1);
    const double factor = p_.alpha_s * c * fn1 * reg.scale * (-2.0 / (r * r * r));
    const double potential = p_.alpha_s * c / N * fn1 * f;
    if (potential == 0.0) continue;
    VecJ g = factor * grad;
    const double norm = std::sqrt(dot(g, g));
    const double cap = out.weight[i] * p_.push_max;
    if (norm > cap) g = g * (cap / norm);
    if (p_.full_external && reg.external) out.full += g;
    else out.push += g;
    out.potential += potential;
  }
}

VecJ AFRBCCore::without_inward(VecJ motion, const Pushes& pushes, bool band) const {
  const double grow = 1.0 + p_.push_margin;
  for (Eigen::Index i = 0; i < r_; ++i) {
    const double rho = pushes.rho[i];
    const double depth = band ? (1.0 - rho * grow) / 0.1 : (1.0 - rho) / p_.push_band;
    if (depth <= 0.0) continue;
    const VecJ grad = pushes.side.row(i).transpose();
    const double norm = std::sqrt(dot(grad, grad));
    if (norm == 0.0) continue;
    const double inward = -dot(motion, grad) / norm;
    if (inward > 0.0) {
      const double w = depth >= 1.0 ? 1.0 : depth * depth * (3.0 - 2.0 * depth);
      motion = motion + (pushes.weight[i] * w * inward / norm) * grad;
    }
  }
  return motion;
}

VecJ AFRBCCore::resolved_rate(const Reference& ref, const TaskVec& dx,
                              const Pushes& pushes) const {
  const MatJ& J = J_;
  MatJ JJt = J * J.transpose();
  double sigma_min, a = 0.0, b = 0.0, c = 0.0;
  const bool planar = JJt.rows() == 2;
  if (planar) {
    a = JJt(0, 0), b = JJt(0, 1), c = JJt(1, 1);
    const double half = 0.5 * (a - c);
    sigma_min = std::sqrt(std::max(0.5 * (a + c) - std::sqrt(half * half + b * b), 0.0));
  } else {
    Eigen::SelfAdjointEigenSolver<MatJ> eig(JJt, Eigen::EigenvaluesOnly);
    sigma_min = std::sqrt(std::max(eig.eigenvalues()[0], 0.0));
  }
  double lam2 = 0.0;
  if (sigma_min < p_.ff_sigma_threshold) {
    const double r = sigma_min / p_.ff_sigma_threshold;
    lam2 = p_.ff_lambda_max * p_.ff_lambda_max * (1.0 - std::pow(r, 2.0));
  }
  JJt.diagonal().array() += lam2;
  const bool correct = p_.error_rate > 0;
  MatJ target(m_, correct ? 2 : 1);
  target.col(0) = ref.dx_d;
  if (correct) target.col(1) = -p_.error_rate * dx;
  MatJ w(m_, target.cols());
  if (planar) {
    a = a + lam2;
    c = c + lam2;
    const double det = a * c - b * b;
    for (Eigen::Index k = 0; k < target.cols(); ++k) {
      w(0, k) = (c * target(0, k) - b * target(1, k)) / det;
      w(1, k) = (a * target(1, k) - b * target(0, k)) / det;
    }
  } else {
    w = JJt.partialPivLu().solve(target);
  }
  const MatJ rates = J.transpose() * w;
  VecJ v0 = rates.col(0);
  if (correct) v0 = v0 + without_inward(rates.col(1), pushes, false);
  if (redundant_) {  // + the null-space part of q̇_d (JJᵀ as damped above)
    const MatJ JpJ = J.transpose() * JJt.partialPivLu().solve(J);
    v0 = (v0 + ref.dq_d) - JpJ * ref.dq_d;
  }
  return v0;
}

VecJ AFRBCCore::damping(const VecJ& z2) const {
  if (p_.K2_matrix) return p_.K2_bandwidth * (M_ * z2);
  return p_.K2.cwiseProduct(z2);
}

VecJ AFRBCCore::torque_image(const VecJ& u) const {
  if (p_.K2_matrix) return p_.w_A * u + p_.K2_bandwidth * (M_ * u);
  return p_.w_A * u + p_.K2.cwiseProduct(u);
}

VecJ AFRBCCore::feedforward(const Reference& ref, const VecJ& alpha1,
                            const VecJ& acc_filtered) const {
  if (!p_.use_nominal) return VecJ::Zero(n_);
  if (p_.alpha_dot_filtered) return (M_ * acc_filtered + C_ * alpha1) + G_;
  return (M_ * ref.ddq_d + C_ * alpha1) + G_;
}

void AFRBCCore::compute(double t, const Vec& q_meas, const Vec& dq_meas, const Reference& ref,
                        Vec& tau_out, double* log) {
  ArmCore& arm = *arm_;
  const double h = !std::isnan(t_) ? t - t_ : 0.0;
  // MeasurementFilter: the law works on the filtered measurement.
  VecJ q = q_meas, dq = dq_meas, d_hat = d_hat_;
  if (h > 0.0 && !std::isnan(q_hat_[0]) && p_.tau_v > 0) {
    const VecJ v_pred = v_hat_ + h * (a_hat_ + d_hat_);
    const double a_v = h / (p_.tau_v + h);
    const VecJ innovation = dq_meas - v_pred;
    const VecJ v_new = v_pred + a_v * innovation;
    d_hat = d_hat_ + (a_v * a_v / (4.0 * h)) * innovation;
    const VecJ q_pred = q_hat_ + (0.5 * h) * (v_hat_ + v_pred);
    if (!std::isinf(p_.omega_q)) {
      const double a_q = p_.omega_q * h / (1.0 + p_.omega_q * h);
      q = q_pred + a_q * (q_meas - q_pred);
    }
    dq = v_new;
  }
  arm.kinematics(q);
  if (dynamics_) arm.dynamics(q, dq);
  J_ = arm.J;  // the terms at the filtered state, inline (what follows allocates nothing)
  if (dynamics_) {
    M_ = arm.M;
    C_ = arm.C;
    G_ = arm.G;
  }
  const MatJ& J = J_;
  Pushes& pu = pu_;
  pushes(q, dq, h, ref.q_d, pu);

  // Task-space pull (28) with the tuned k_p, k_x.
  const TaskVec dx = arm.task_error(ref.p_d, ref.R_d);
  const TaskVec xdot = J * dq;
  const Eigen::Index mp = p_.mp;
  const TaskVec e_vec = dx.head(mp), de_vec = (xdot - ref.dx_d).head(mp);
  const double e = std::sqrt(dot(e_vec, e_vec));
  double k_p, k_p_state = k_p_;
  if (p_.tune_kp) {
    const double de = e > 1e-12 ? dot(e_vec, de_vec) / e : std::sqrt(dot(de_vec, de_vec));
    k_p = k_p_state = lowpass(k_p_, p_.kp_system(e, de), h, p_.tuning_filter);
  } else {
    k_p = p_.k_p;
  }
  const TaskVec x_pos = arm.coordinates().head(mp);
  const TaskVec v_pos = xdot.head(mp);
  Vec& k_x = k_x_now_;
  Vec& k_x_state = k_x_keep_;
  k_x_state = k_x_;
  for (Eigen::Index i = 0; i < ri_; ++i) {  // AFRBC._task_region_gains
    const TaskRegionSpec& reg = p_.task_regions[i];
    const TaskVec r_vec = x_pos - reg.center;
    const double dist = std::sqrt(dot(r_vec, r_vec));
    if (!p_.tune_kx) {
      k_x[i] = p_.k_x;
    } else if (dist >= reg.a_r) {
      k_x[i] = 1.0;
    } else {
      const double approach = dist > 1e-12 ? dot(r_vec, v_pos) / dist : 0.0;
      k_x_state[i] = lowpass(k_x_[i], p_.kx_system(dist - reg.a, approach), h, p_.tuning_filter);
      k_x[i] = k_x_state[i];
    }
  }
  // task_pull: tracking_potential, internal_task_potential, the combination (22).
  const int N = p_.N;
  TaskVec eps_x;
  double pull_potential;
  {
    const TaskVec u = dx / p_.radius;
    double f_e;
    TaskVec dfe;
    if (p_.Ne == 2) {
      f_e = dot(u, u) - 1.0;
      dfe = u * (2.0 / p_.radius);
    } else {
      f_e = u.array().pow(p_.Ne).sum() - 1.0;
      dfe = p_.Ne * u.array().pow(p_.Ne - 1).matrix() / p_.radius;
    }
    const double mn = std::min(0.0, f_e);
    const double pe = k_p / N * (1.0 - std::pow(mn, N));
    const TaskVec dpe = p_.printed
                            ? TaskVec(dfe * (k_p * std::pow(std::max(0.0, f_e), N - 1)))
                            : TaskVec(dfe * (-k_p * std::pow(mn, N - 1)));
    if (ri_ == 0) {
      eps_x = p_.alpha_x * dpe;
      pull_potential = p_.alpha_x * pe;
    } else {
      std::vector<double>&values = tr_values_, &outs = tr_outs_, &gates = tr_gates_,
                     &levels = tr_levels_;
      std::vector<TaskVec>&grads = tr_grads_, &dgates = tr_dgates_;
      for (Eigen::Index i = 0; i < ri_; ++i) {
        const TaskRegionSpec& reg = p_.task_regions[i];
        const TaskVec v = (x_pos - reg.center) / reg.a_r;
        const double f_ir = (reg.Ni == 2 ? dot(v, v) : v.array().pow(reg.Ni).sum()) - 1.0;
        const double outside = k_x[i] / (N * N) * std::pow(reg.c, N * N);
        outs[i] = outside;
        grads[i] = TaskVec::Zero(mp);
        if (f_ir >= 0.0) {
          values[i] = outside;
          continue;
        }
        const double hh = std::pow(f_ir, N) - std::pow(reg.c, N);
        if (hh >= 0.0) {
          values[i] = 0.0;
          continue;
        }
        values[i] = k_x[i] / (N * N) * std::pow(hh, N);
        const TaskVec dfir =
            reg.Ni == 2 ? TaskVec(v * (2.0 / reg.a_r))
                        : TaskVec(reg.Ni * v.array().pow(reg.Ni - 1).matrix() / reg.a_r);
        grads[i] = dfir * (k_x[i] * std::pow(hh, N - 1) * std::pow(f_ir, N - 1));
      }
      for (Eigen::Index i = 0; i < ri_; ++i) {
        if (p_.printed) {
          gates[i] = values[i];
          dgates[i] = grads[i];
          levels[i] = 1.0;
        } else {
          gates[i] = values[i] / outs[i];
          dgates[i] = grads[i] / outs[i];
          levels[i] = k_p / N * k_x[i];
        }
      }
      double prod = 1.0;
      for (double g : gates) prod *= g;
      TaskVec pull = dpe * prod;
      double potential = pe * prod;
      for (Eigen::Index i = 0; i < ri_; ++i) {
        TaskVec repel;
        if (p_.printed) {
          potential -= values[i];
          repel = grads[i];
        } else {
          potential += levels[i] * (1.0 - gates[i]);
          repel = dgates[i] * levels[i];
        }
        if (!(dgates[i].array() != 0.0).any()) continue;
        double others = 1.0;
        for (Eigen::Index j = 0; j < ri_; ++j)
          if (j != i) others *= gates[j];
        pull.head(mp) += pe * others * dgates[i] - repel;
      }
      if (p_.printed)
        for (Eigen::Index i = 0; i < ri_; ++i)
          potential += k_x[i] / N * std::pow(p_.task_regions[i].c, N);
      eps_x = p_.alpha_x * pull;
      pull_potential = p_.alpha_x * potential;
    }
  }
  VecJ task_term = J.transpose() * eps_x;
  const double size = std::sqrt(dot(task_term, task_term));
  if (size > p_.pull_max) {
    eps_x = eps_x * (p_.pull_max / size);
    task_term = task_term * (p_.pull_max / size);
  }

  // The fuzzy residual first: with Ĝ it is what holding the arm costs.
  VecJ residual = VecJ::Zero(n_);
  Mat& xi = xi_;
  if (p_.fuzzy && p_.basis_full) {  // FuzzyBasis.__call__ on (q[, q̇]), in every column
    Vec& fx = full_xi_;
    Eigen::Index len = 0;
    double grades[kFuzzyMaxSets], mu[kFuzzyMaxSets];
    for (std::size_t i = 0; i < p_.full_inputs.size(); ++i) {
      const FuzzyInput& in = p_.full_inputs[i];
      const auto idx = static_cast<Eigen::Index>(i);
      const double x = idx < n_ ? q[idx] : dq[idx - n_];
      int count = 0;
      const int first = window(in, x, grades, count);
      double total = 0.0;
      for (int c = 0; c < count; ++c) total += grades[c];
      const auto p = static_cast<Eigen::Index>(in.centres.size());
      for (Eigen::Index c = 0; c < p; ++c) mu[c] = 0.0;
      for (int c = 0; c < count; ++c) mu[first + c] = grades[c] / total;
      if (len == 0) {
        for (Eigen::Index b = 0; b < p; ++b) fx[b] = mu[b];
        len = p;
      } else {  // np.multiply.outer(ξ, μ).ravel(), in place from the end
        for (Eigen::Index a = len - 1; a >= 0; --a) {
          const double xa = fx[a];
          for (Eigen::Index b = p - 1; b >= 0; --b) fx[a * p + b] = xa * mu[b];
        }
        len *= p;
      }
    }
    for (Eigen::Index j = 0; j < n_; ++j) xi.col(j) = fx;
    for (Eigen::Index j = 0; j < n_; ++j) {
      double sum = 0.0;
      for (Eigen::Index k = 0; k < rows_; ++k) sum += theta_(k, j) * xi(k, j);
      residual[j] = sum;
    }
  } else if (p_.fuzzy) {  // JointGaussianBasis, then Approximator.estimate
    const Eigen::Index sets = p_.basis_centres.cols();
    Mat& mu = mu_;
    for (Eigen::Index j = 0; j < n_; ++j) {
      const double x = std::min(std::max(q[j], p_.basis_lo[j]), p_.basis_hi[j]);
      double sum = 0.0;
      for (Eigen::Index k = 0; k < sets; ++k) {
        const double z = (x - p_.basis_centres(j, k)) * p_.basis_inv_w[j];
        mu(j, k) = std::exp(-(z * z));
        sum += mu(j, k);
      }
      mu.row(j) /= sum;
    }
    if (!p_.basis_dq) {
      xi = mu.transpose();
    } else {
      Mat& nu = nu_;
      for (Eigen::Index j = 0; j < n_; ++j) {
        const double x = std::min(std::max(dq[j], p_.dq_lo), p_.dq_hi);
        double sum = 0.0;
        for (Eigen::Index k = 0; k < sets; ++k) {
          const double z = (x - p_.dq_centres[k]) * p_.dq_inv_w;
          nu(j, k) = std::exp(-(z * z));
          sum += nu(j, k);
        }
        nu.row(j) /= sum;
      }
      for (Eigen::Index j = 0; j < n_; ++j)
        for (Eigen::Index a = 0; a < sets; ++a)
          for (Eigen::Index b = 0; b < sets; ++b) xi(a * sets + b, j) = mu(j, a) * nu(j, b);
    }
    for (Eigen::Index j = 0; j < n_; ++j) {
      double sum = 0.0;
      for (Eigen::Index k = 0; k < rows_; ++k) sum += theta_(k, j) * xi(k, j);
      residual[j] = sum;
    }
  }

  VecJ push_part = pu.push;
  if (redundant_) {  // the push and the posture through the task's null space
    MatJ JJt = J * J.transpose();
    JJt.diagonal().array() += p_.null_damping * p_.null_damping;
    const MatJ N_proj = MatJ::Identity(n_, n_) - J.transpose() * JJt.partialPivLu().solve(J);
    push_part = N_proj * (pu.push + p_.posture_gain * (q - ref.q_d));
    if (p_.full_external) push_part = push_part + pu.full;
  }
  if (p_.yield) task_term = -without_inward(-task_term, pu, true);
  VecJ v0;
  const bool has_v0 = p_.alpha1 == 2 || p_.alpha1 == 3;
  if (p_.alpha1 == 2) v0 = ref.dq_d;
  else if (p_.alpha1 == 3) v0 = resolved_rate(ref, dx, pu);
  double budget_scale = 1.0;
  if (p_.has_budget) {  // AFRBC._fit_budget
    const VecJ v_ref = has_v0 ? v0 : VecJ(ref.dq_d);
    const VecJ c0 = (residual + feedforward(ref, v_ref, alpha1_dot_)) - damping(dq - v_ref);
    const VecJ lo = (c0 - p_.budget).cwiseMin(0.0);
    const VecJ hi = (c0 + p_.budget).cwiseMax(0.0);
    VecJ image = torque_image(push_part);
    double peak = n_ ? -kInf : 0.0;
    for (Eigen::Index j = 0; j < n_; ++j) {
      const double need = image[j] > 0 ? image[j] / hi[j] : (image[j] < 0 ? image[j] / lo[j] : 0.0);
      if (std::isnan(need) || std::isnan(peak)) peak = kNaN;
      else peak = std::max(peak, need);
    }
    if (peak > 1.0) {
      push_part = push_part / peak;
      image = image / peak;
    }
    const VecJ pull_image = torque_image(task_term);
    const VecJ kept = (image + pull_image).cwiseMax(lo).cwiseMin(hi) - image;
    if (!(kept.array() == pull_image.array()).all()) {
      const double sz = pull_image.norm();
      budget_scale = sz > 0 ? kept.norm() / sz : 1.0;
      if (p_.K2_matrix) {
        const MatJ A = p_.w_A * MatJ::Identity(n_, n_) + p_.K2_bandwidth * M_;
        task_term = A.partialPivLu().solve(kept);
      } else {
        task_term = kept.array() / (p_.w_A + p_.K2.array());
      }
    }
    eps_x = eps_x * budget_scale;
  }
  const VecJ A1 = push_part + task_term;

  // Virtual control α1 (33).
  const double s = dot(eps_x, ref.dx_d);
  const double a2 = dot(A1, A1);
  VecJ v;
  if (p_.alpha1 == 0) v = A1 * (s / (a2 + p_.alpha1_eps));
  else if (p_.alpha1 == 1) v = ref.dq_d;
  else v = v0 + A1 * ((s - dot(A1, v0)) / (a2 + p_.alpha1_eps));
  const VecJ alpha1 = v - A1;
  const VecJ z2 = dq - alpha1;

  // Feedforward f̂ ≈ Mα̇1 + Cα1 + G (41).
  VecJ alpha1_dot = alpha1_dot_;
  if (p_.use_nominal && p_.alpha_dot_filtered && h > 0.0 && !std::isnan(alpha1_[0])) {
    const double k = h / (p_.alpha_dot_filter + h);
    alpha1_dot = alpha1_dot_ + ((alpha1 - alpha1_) * (k / h) - alpha1_dot_ * k);
  }
  VecJ ff = feedforward(ref, alpha1, alpha1_dot);
  u_rate_ = false;
  if (p_.fuzzy) {
    ff += residual;
    // Approximator.rate (with the σ-modification), projected onto the box |Θ̂| ≤ θ_max.
    for (Eigen::Index j = 0; j < n_; ++j) {
      const double g = -(p_.gamma[j] * z2[j]);
      const double leak = p_.leakage * p_.gamma[j];
      for (Eigen::Index k = 0; k < rows_; ++k) {
        double r = xi(k, j) * g;
        if (p_.leakage > 0) r = r - leak * theta_(k, j);
        const double th = theta_(k, j);
        if (std::abs(th) >= p_.theta_max[j] && r * th > 0) r = 0.0;
        u_theta_rate_(k, j) = r;
      }
    }
    u_rate_ = true;
  }
  VecJ robust(n_);
  for (Eigen::Index j = 0; j < n_; ++j) {
    if (p_.boundary_layer > 0) {
      robust[j] = p_.Lambda[j] * std::min(std::max(z2[j] * (1.0 / p_.boundary_layer), -1.0), 1.0);
    } else {
      const double sg = z2[j] > 0 ? 1.0 : (z2[j] < 0 ? -1.0 : (std::isnan(z2[j]) ? kNaN : 0.0));
      robust[j] = p_.Lambda[j] * sg;
    }
  }
  VecJ tau_raw = (((-p_.w_A) * A1 - damping(z2)) + ff) - robust;
  double guard = 1.0;
  if (p_.guard) {  // AFRBC._within_limits
    bool over = false;
    for (Eigen::Index j = 0; j < n_; ++j) over = over || std::abs(tau_raw[j]) > p_.torque_limit[j];
    if (over) {
      const VecJ stat = dynamics_ ? VecJ(residual + G_) : residual;
      const VecJ corrective = tau_raw - stat;
      double room_min = kInf;
      bool nan = false;
      for (Eigen::Index j = 0; j < n_; ++j) {
        const double limit = corrective[j] >= 0 ? p_.torque_limit[j] : -p_.torque_limit[j];
        const double room = corrective[j] != 0 ? (limit - stat[j]) / corrective[j] : kInf;
        if (std::isnan(room)) nan = true;
        else room_min = std::min(room_min, room);
      }
      const double scale = nan ? kNaN : std::min(std::max(room_min, 0.0), 1.0);
      tau_raw = stat + scale * corrective;
      guard = scale;
    }
  }
  const VecJ tau = tau_raw.cwiseMin(p_.torque_limit).cwiseMax(-p_.torque_limit);
  VecJ a_hat = a_hat_;
  if (p_.predict) {  // M̂⁻¹(τ − Θ̂ᵀξ − Ĉq̇ − Ĝ) from the terms at hand, else ABA
    const VecJ applied = tau - residual;
    if (dynamics_) a_hat = M_.partialPivLu().solve(applied - (C_ * dq + G_));
    else a_hat = arm.forward_dynamics(q, dq, applied);
  }
  tau_out = tau_raw;

  // The channels, in the order of AFRBC.channels.
  double* out = log;
  for (Eigen::Index i = 0; i < r_; ++i) *out++ = pu.coefficients[i];
  *out++ = k_p;
  for (Eigen::Index i = 0; i < ri_; ++i) *out++ = k_x[i];
  double th2 = 0.0;
  for (Eigen::Index k = 0; k < rows_; ++k)
    for (Eigen::Index j = 0; j < n_; ++j) th2 += theta_(k, j) * theta_(k, j);
  *out++ = std::sqrt(th2);
  *out++ = std::sqrt(dot(pu.push, pu.push) + (p_.full_external ? dot(pu.full, pu.full) : 0.0));
  *out++ = pu.potential + pull_potential;
  for (Eigen::Index j = 0; j < n_; ++j) *out++ = z2[j];
  for (Eigen::Index j = 0; j < n_; ++j) *out++ = A1[j];
  for (Eigen::Index j = 0; j < n_; ++j) *out++ = alpha1[j];
  *out++ = s;
  *out++ = budget_scale;
  *out++ = guard;
  if (p_.log_theta)
    for (Eigen::Index k = 0; k < rows_; ++k)
      for (Eigen::Index j = 0; j < n_; ++j) *out++ = theta_(k, j);

  // AFRBCUpdate.
  u_t_ = t;
  u_coef_ = pu.filtered;
  u_k_p_ = k_p_state;
  u_k_x_ = k_x_state;
  u_alpha1_ = alpha1;
  u_alpha1_dot_ = alpha1_dot;
  u_side_ = pu.side;
  u_q_hat_ = q;
  u_v_hat_ = dq;
  u_a_hat_ = a_hat;
  u_d_hat_ = d_hat;
}

}  // namespace elcore
