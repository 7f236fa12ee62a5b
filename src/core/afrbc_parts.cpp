// The pieces of AFRBC's law, each a function of its inputs (afrbc.hpp): the measurement filter,
// the approximator and its update law, the damping and the torque budget and guard, the
// resolved rate, the virtual control α1 and the switching term.
#include "elregion/afrbc.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

namespace elregion {

namespace {
const double kInf = std::numeric_limits<double>::infinity();
}  // namespace

void measurement_filter(double tau_v, double omega_q, const VecJ& q_hat, const VecJ& v_hat,
                        const VecJ& d_hat, const VecJ& a_hat, const VecIn& q, const VecIn& dq,
                        double h, VecJ& q_out, VecJ& dq_out, VecJ& d_hat_out) {
  q_out = q;
  dq_out = dq;
  d_hat_out = d_hat;
  if (!(h > 0.0) || std::isnan(q_hat[0]) || tau_v <= 0.0) return;
  const VecJ v_pred = v_hat + h * (a_hat + d_hat);
  const double a_v = h / (tau_v + h);
  const VecJ innovation = dq - v_pred;
  dq_out = v_pred + a_v * innovation;
  d_hat_out = d_hat + (a_v * a_v / (4.0 * h)) * innovation;
  const VecJ q_pred = q_hat + (0.5 * h) * (v_hat + v_pred);
  if (!std::isinf(omega_q)) {
    const double a_q = omega_q * h / (1.0 + omega_q * h);
    q_out = q_pred + a_q * (q - q_pred);
  }
}

void predict_present(const Mat& a_hat, const VecJ& d_hat, double h, VecJ& q, VecJ& v) {
  for (Eigen::Index i = 1; i < a_hat.rows(); ++i) {
    const VecJ v_next = v + h * (a_hat.row(i).transpose() + d_hat);
    q = q + (0.5 * h) * (v + v_next);
    v = v_next;
  }
}

void Approximator::basis(const VecIn& q, const VecIn& dq, Work& work, Mat& xi) const {
  if (full) all(q, dq, work.full_xi, xi);
  else joint(q, dq, xi, work.mu, work.nu);
}

void Approximator::estimate(const Mat& theta, const Mat& xi, VecJ& out) const {
  out = VecJ::Zero(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    double sum = 0.0;
    for (Eigen::Index k = 0; k < rows; ++k) sum += theta(k, j) * xi(k, j);
    out[j] = sum;
  }
}

void Approximator::rate(const Mat& theta, const Mat& xi, const VecJ& z2, Mat& out) const {
  out.resize(rows, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double g = -(gamma[j] * z2[j]);
    const double leak = leakage * gamma[j];
    for (Eigen::Index k = 0; k < rows; ++k) {
      double r = xi(k, j) * g;
      if (leakage > 0) r = r - leak * theta(k, j);
      const double th = theta(k, j);
      if (std::abs(th) >= theta_max[j] && r * th > 0) r = 0.0;  // the projection
      out(k, j) = r;
    }
  }
}

void Approximator::integrate(Mat& theta, const Mat& rate_, double dt) const {
  theta += dt * rate_;
  if (bounded)
    for (Eigen::Index j = 0; j < n; ++j)
      theta.col(j) = theta.col(j).cwiseMax(-theta_max[j]).cwiseMin(theta_max[j]);
}

VecJ Damping::damp(const MatJ& M, const VecJ& z2) const {
  if (matrix) return bandwidth * (M * z2);
  return K2.cwiseProduct(z2);
}

VecJ Damping::image(const MatJ& M, const VecJ& u) const {
  if (matrix) return w_A * u + bandwidth * (M * u);
  return w_A * u + K2.cwiseProduct(u);
}

VecJ Damping::from_image(const MatJ& M, const VecJ& img) const {
  if (matrix) {
    const MatJ A = w_A * MatJ::Identity(M.rows(), M.cols()) + bandwidth * M;
    return A.partialPivLu().solve(img);
  }
  return img.array() / (w_A + K2.array());
}

double fit_budget(const Damping& d, const MatJ& M, const VecJ& budget, const VecJ& c0,
                  VecJ& push, VecJ& pull) {
  const Eigen::Index n = c0.size();
  const VecJ lo = (c0 - budget).cwiseMin(0.0);  // (wI + K2)A1 must lie in [lo, hi]
  const VecJ hi = (c0 + budget).cwiseMax(0.0);
  VecJ image = d.image(M, push);
  double peak = n ? -kInf : 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double need = image[j] > 0 ? image[j] / hi[j] : (image[j] < 0 ? image[j] / lo[j] : 0.0);
    if (std::isnan(need) || std::isnan(peak)) peak = kNaN;
    else peak = std::max(peak, need);
  }
  if (peak > 1.0) {
    push = push / peak;
    image = image / peak;
  }
  const VecJ pull_image = d.image(M, pull);
  const VecJ kept = (image + pull_image).cwiseMax(lo).cwiseMin(hi) - image;
  if ((kept.array() == pull_image.array()).all()) return 1.0;
  const double size = pull_image.norm();
  const double share = size > 0 ? kept.norm() / size : 1.0;
  pull = d.from_image(M, kept);
  return share;
}

double within_limits(VecJ& tau, const VecJ& statics, const VecJ& fallback, const VecJ& limit) {
  const Eigen::Index n = tau.size();
  bool over = false;
  for (Eigen::Index j = 0; j < n; ++j) over = over || std::abs(tau[j]) > limit[j];
  if (!over) return 1.0;
  // A joint whose statics the limits cannot hold (a learned residual wound up in a transient)
  // holds the model's own (Ĝ) where that fits: its residual is then scaled with the rest.
  VecJ held = statics;
  for (Eigen::Index j = 0; j < n; ++j)
    if (!(std::abs(statics[j]) <= limit[j]) && std::abs(fallback[j]) <= limit[j])
      held[j] = fallback[j];
  const VecJ corrective = tau - held;
  double room_min = kInf;
  bool nan = false;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double lim = corrective[j] >= 0 ? limit[j] : -limit[j];
    const double room = corrective[j] != 0 ? (lim - held[j]) / corrective[j] : kInf;
    if (std::isnan(room)) nan = true;
    else room_min = std::min(room_min, room);
  }
  const double scale = nan ? kNaN : std::min(std::max(room_min, 0.0), 1.0);
  tau = held + scale * corrective;
  return scale;
}

VecJ resolved_rate(const MatJ& J, const VecIn& dx_d, const VecIn& dq_d, const TaskVec& dx,
                   const PushResult& pushes, double sigma_threshold, double lambda_max,
                   double error_rate, bool redundant, double push_margin, double push_band) {
  const Eigen::Index m = J.rows();
  MatJ JJt = J * J.transpose();
  double sigma_min, a = 0.0, b = 0.0, c = 0.0;
  const bool planar = JJt.rows() == 2;
  if (planar) {  // closed forms
    a = JJt(0, 0), b = JJt(0, 1), c = JJt(1, 1);
    const double half = 0.5 * (a - c);
    sigma_min = std::sqrt(std::max(0.5 * (a + c) - std::sqrt(half * half + b * b), 0.0));
  } else {
    Eigen::SelfAdjointEigenSolver<MatJ> eig(JJt, Eigen::EigenvaluesOnly);
    sigma_min = eig.info() == Eigen::Success ? std::sqrt(std::max(eig.eigenvalues()[0], 0.0))
                                             : kNaN;
  }
  double lam2 = 0.0;  // Nakamura and Chiaverini's variable damping
  if (sigma_min < sigma_threshold) {
    const double r = sigma_min / sigma_threshold;
    lam2 = lambda_max * lambda_max * (1.0 - std::pow(r, 2.0));
  }
  JJt.diagonal().array() += lam2;
  const bool correct = error_rate > 0;
  MatJ target(m, correct ? 2 : 1);
  target.col(0) = dx_d;
  if (correct) target.col(1) = -error_rate * dx;
  MatJ w(m, target.cols());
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
  if (correct) v0 = v0 + without_inward(rates.col(1), pushes, false, push_margin, push_band);
  if (redundant) {  // + the null-space part of q̇_d (JJᵀ as damped above)
    const MatJ JpJ = J.transpose() * JJt.partialPivLu().solve(J);
    v0 = (v0 + dq_d) - JpJ * dq_d;
  }
  return v0;
}

VecJ virtual_control(Alpha1 mode, const VecJ& A1, const TaskVec& eps_x, const VecIn& dx_d,
                     const VecIn& dq_d, const VecJ& v0, double eps, double& s) {
  s = eps_x.dot(dx_d);
  const double a2 = A1.dot(A1);
  VecJ v;
  if (mode == Alpha1::min_norm) v = A1 * (s / (a2 + eps));
  else if (mode == Alpha1::simple) v = dq_d;
  else v = v0 + A1 * ((s - A1.dot(v0)) / (a2 + eps));
  return v - A1;
}

VecJ switching(const VecJ& z2, const VecJ& Lambda, double boundary_layer) {
  const Eigen::Index n = z2.size();
  VecJ robust(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    if (boundary_layer > 0) {
      robust[j] = Lambda[j] * std::min(std::max(z2[j] * (1.0 / boundary_layer), -1.0), 1.0);
    } else {
      const double sg = z2[j] > 0 ? 1.0 : (z2[j] < 0 ? -1.0 : (std::isnan(z2[j]) ? kNaN : 0.0));
      robust[j] = Lambda[j] * sg;
    }
  }
  return robust;
}

namespace {

// λ_max(D^½ W D^½) for a symmetric W and d ≥ 0: the largest eigenvalue of W·diag(d).
double largest_eigenvalue(const MatJ& W, const VecJ& d) {
  const Eigen::Index n = W.rows();
  const VecJ root = d.cwiseMax(0.0).cwiseSqrt();
  MatJ S(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) S(i, j) = root[i] * W(i, j) * root[j];
  if (n == 1) return S(0, 0);
  if (n == 2) {  // closed form: this runs at 1 kHz
    const double half = 0.5 * (S(0, 0) - S(1, 1));
    return 0.5 * (S(0, 0) + S(1, 1)) + std::sqrt(half * half + S(0, 1) * S(1, 0));
  }
  Eigen::SelfAdjointEigenSolver<MatJ> eig(S, Eigen::EigenvaluesOnly);
  return eig.eigenvalues()[n - 1];
}

constexpr double kNoiseWidths = 3.0;  // the layer is at least this many noise deviations wide

}  // namespace

double pull_scale(const MatJ& J, bool K2_matrix, double bandwidth, const VecJ& K2, const MatJ& M,
                  double gain, double limit) {
  if (std::isinf(limit) || !(gain > 0.0)) return 1.0;
  const MatJ JJt = J * J.transpose();
  const Eigen::Index m = JJt.rows();
  double sigma2;
  VecJ w(m);  // the top eigenvector of JJᵀ (only for a diagonal K2)
  if (m == 1) {
    sigma2 = JJt(0, 0);
    w[0] = 1.0;
  } else if (m == 2) {  // closed forms: this runs at 1 kHz
    const double a = JJt(0, 0), b = JJt(0, 1), c = JJt(1, 1);
    const double half = 0.5 * (a - c);
    const double root = std::sqrt(half * half + b * b);
    sigma2 = 0.5 * (a + c) + root;
    if (half >= 0.0) w << half + root, b;
    else w << b, root - half;
    if (w[0] == 0.0 && w[1] == 0.0) w << 1.0, 0.0;  // JJᵀ = aI: every direction is as stiff
  } else {
    Eigen::SelfAdjointEigenSolver<MatJ> eig(JJt, K2_matrix ? Eigen::EigenvaluesOnly
                                                           : Eigen::ComputeEigenvectors);
    sigma2 = eig.eigenvalues()[m - 1];
    if (!K2_matrix) w = eig.eigenvectors().col(m - 1);
  }
  double kappa = bandwidth;
  if (!K2_matrix) {
    const VecJ v = J.transpose() * w;
    const double mass = v.dot(M * v);
    kappa = mass > 0.0 ? v.dot(K2.cwiseProduct(v)) / mass : kInf;
  }
  const double stiffness = gain * sigma2;
  return stiffness > limit * kappa ? limit * kappa / stiffness : 1.0;
}

double boundary_layer(const MatJ& M, bool K2_matrix, double bandwidth, const VecJ& K2,
                      const VecJ& Lambda, double h, double loop_gain, double velocity_noise,
                      double tau_v) {
  if (!(h > 0.0) || !(Lambda.array() > 0.0).any()) return kInf;
  const MatJ W = M.inverse();
  const double rho_K = K2_matrix ? bandwidth : largest_eigenvalue(W, K2);
  const double rho_L = largest_eigenvalue(W, Lambda);
  const double room = loop_gain / h - rho_K;  // [1/s] what K2 leaves of the loop's rate
  const double phi = room > 0.0 ? rho_L / room : kInf;
  const double a_v = tau_v > 0.0 ? h / (tau_v + h) : 1.0;
  const double noise = kNoiseWidths * velocity_noise * std::sqrt(a_v / (2.0 - a_v));
  return std::max(phi, noise);
}

}  // namespace elregion
