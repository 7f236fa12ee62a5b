// The closed loop of elregion/sim.py (simulate) and the plant's control period of
// elregion/plants/base.py (Plant.step with the joint stops), with the same logging.
#include "core.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace elcore {

namespace {

// λ ≥ 0 with w = Aλ + b ≥ 0 and λᵀw = 0 (A symmetric positive definite): the stops' impulse of
// _nonnegative_impulse. A P-matrix LCP has one solution; with at most a few joints at their
// stops the active sets are enumerated, smallest first.
Vec nonnegative_impulse(const Mat& A, const Vec& b) {
  const Eigen::Index r = b.size();
  if (r == 1) return Vec::Constant(1, std::max(-b[0] / A(0, 0), 0.0));
  if (r > 20) throw std::runtime_error("more than 20 joints at their stops at once");
  const unsigned long count = 1UL << r;
  for (unsigned long set = 0; set < count; ++set) {
    std::vector<Eigen::Index> act;
    for (Eigen::Index i = 0; i < r; ++i)
      if (set & (1UL << i)) act.push_back(i);
    Vec lam = Vec::Zero(r);
    if (!act.empty()) {
      const auto k = static_cast<Eigen::Index>(act.size());
      Mat As(k, k);
      Vec bs(k);
      for (Eigen::Index i = 0; i < k; ++i) {
        bs[i] = -b[act[i]];
        for (Eigen::Index j = 0; j < k; ++j) As(i, j) = A(act[i], act[j]);
      }
      const Vec x = As.llt().solve(bs);
      if ((x.array() < 0.0).any()) continue;
      for (Eigen::Index i = 0; i < k; ++i) lam[act[i]] = x[i];
    }
    const Vec w = A * lam + b;
    bool ok = true;
    for (Eigen::Index i = 0; i < r && ok; ++i)
      if (!(set & (1UL << i)) && w[i] < -1e-12 * (1.0 + std::abs(b[i]))) ok = false;
    if (ok) return lam;
  }
  throw std::runtime_error("no impulse found for the joint stops");
}

// Plant._stop: q clamped to the limits, the velocity into them removed by an impulse; a
// runaway state (a joint faster than runaway, or NaN) keeps its velocity.
void stop(PlantCore& plant, const Vec& lower, const Vec& upper, double runaway, Vec& q, Vec& v) {
  const Eigen::Index n = q.size();
  q = q.cwiseMax(lower).cwiseMin(upper);
  for (Eigen::Index j = 0; j < n; ++j)
    if (!(std::abs(v[j]) <= runaway)) return;
  std::vector<Eigen::Index> rows;
  std::vector<double> sign;
  bool into = false;
  for (Eigen::Index j = 0; j < n; ++j) {
    const bool at_lower = q[j] <= lower[j], at_upper = q[j] >= upper[j];
    if (!(at_lower || at_upper)) continue;
    rows.push_back(j);
    sign.push_back(at_lower ? 1.0 : -1.0);
    into = into || sign.back() * v[j] < 0.0;
  }
  if (!into) return;
  const auto r = static_cast<Eigen::Index>(rows.size());
  Mat S = Mat::Zero(r, n);
  for (Eigen::Index i = 0; i < r; ++i) S(i, rows[i]) = sign[i];
  const Mat MinvST = plant.mass_matrix(q).partialPivLu().solve(S.transpose());
  const Vec lam = nonnegative_impulse(S * MinvST, S * v);
  v += MinvST * lam;
}

}  // namespace

LoopLog run_loop(const LoopSpec& s, ControlCore& controller, PlantCore& plant, ArmCore& log_arm) {
  const Eigen::Index n = s.q0.size();
  const int steps = s.steps, rows = steps + 1;
  const Eigen::Index m = log_arm.m();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (plant.nv() != n || controller.arm().n() != n || log_arm.n() != n)
    throw std::invalid_argument("the plant, the controller and the robot need the same joints");
  auto check_rows = [&](const RowMat& a, Eigen::Index cols, const char* name) {
    if (a.rows() != rows || a.cols() != cols)
      throw std::invalid_argument(std::string("reference/noise array ") + name +
                                  " has the wrong shape");
  };
  check_rows(s.q_d, n, "q_d");
  check_rows(s.dq_d, n, "dq_d");
  check_rows(s.ddq_d, n, "ddq_d");
  check_rows(s.p_d, 3, "p_d");
  check_rows(s.R_d, 9, "R_d");
  check_rows(s.dx_d, controller.arm().m(), "dx_d");
  check_rows(s.ddx_d, controller.arm().m(), "ddx_d");
  if (s.noise_q.size()) check_rows(s.noise_q, n, "noise_q");
  if (s.noise_dq.size()) check_rows(s.noise_dq, n, "noise_dq");

  LoopLog log;
  log.q = RowMat::Constant(rows, n, nan);
  log.dq = RowMat::Constant(rows, n, nan);
  log.x = RowMat::Constant(rows, m, nan);
  log.p = RowMat::Constant(rows, 3, nan);
  log.tau = RowMat::Constant(rows, n, nan);
  log.tau_cmd = RowMat::Constant(rows, n, nan);
  log.gravity = RowMat::Constant(rows, n, nan);
  log.excess = RowMat::Constant(rows, n, nan);
  log.channels = RowMat::Constant(rows, controller.channels(), nan);
  log.s = Vec::Constant(rows, nan);
  log.rot = Vec::Constant(log_arm.pose() ? rows : 0, nan);

  const bool limited = (s.lower.array().isFinite()).any() || (s.upper.array().isFinite()).any();
  auto excess_of = [&](const Vec& q) -> Vec {
    if (!limited) return Vec::Zero(n);
    return (s.lower - q).cwiseMax(q - s.upper).cwiseMax(0.0);
  };
  const double h = s.dt / s.substeps;
  Vec q = s.q0, v = s.dq0, tau(n), tau_raw(n), qm(n), vm(n);
  Vec chan(std::max(controller.channels(), 1));
  Vec held(n), excess(n), over(n);
  log.excess.row(0) = excess_of(q).transpose();
  log.last = steps;
  controller.reset();
  for (int k = 0; k <= steps; ++k) {
    if (s.interrupted && k % s.check_every == 0 && k > 0 && s.interrupted(k)) {
      log.interrupted = true;
      log.last = k - 1;
      break;
    }
    const double tk = k * s.dt;
    log.q.row(k) = q.transpose();
    log.dq.row(k) = v.transpose();
    // The measurement of `delay` periods ago (the initial state before that), plus noise.
    const int seen = std::max(k - s.delay, 0);
    qm = log.q.row(seen).transpose();
    vm = log.dq.row(seen).transpose();
    if (s.noise_q.size()) qm += s.noise_q.row(k).transpose();
    if (s.noise_dq.size()) vm += s.noise_dq.row(k).transpose();
    const Reference ref{
        Eigen::Map<const Vec>(s.q_d.row(k).data(), n),
        Eigen::Map<const Vec>(s.dq_d.row(k).data(), n),
        Eigen::Map<const Vec>(s.ddq_d.row(k).data(), n),
        Eigen::Map<const Vec3>(s.p_d.row(k).data()),
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(s.R_d.row(k).data()),
        Eigen::Map<const Vec>(s.dx_d.row(k).data(), controller.arm().m()),
        Eigen::Map<const Vec>(s.ddx_d.row(k).data(), controller.arm().m())};
    controller.compute(tk, qm, vm, ref, tau_raw, chan.data());
    // The controller's saturation (Controller.saturate), then the simulator's.
    tau = tau_raw.cwiseMin(s.controller_limit).cwiseMax(-s.controller_limit);
    tau = tau.cwiseMin(s.torque_limit).cwiseMax(-s.torque_limit);
    // Log the plant's own state with what the controller decided.
    log_arm.kinematics(q);
    log.p.row(k) = log_arm.p.transpose();
    log.x.row(k) = log_arm.coordinates().transpose();
    log.tau.row(k) = tau.transpose();
    log.tau_cmd.row(k) = tau_raw.transpose();
    // On inline storage where the arm fits (no allocation at every sample).
    log.s[k] = n <= kMaxJoints ? measure_of_inline(s.measure, MatJ(log_arm.J))
                               : measure_of(s.measure, log_arm.J);
    if (log_arm.pose()) {
      const Mat3 R_d = ref.R_d;
      log.rot[k] = ArmCore::orientation_error(log_arm.R, R_d);
    }
    log.gravity.row(k) = log_arm.gravity(q).transpose();
    for (int c = 0; c < controller.channels(); ++c) log.channels(k, c) = chan[c];
    if (!std::isfinite(tau_raw.sum() + q.sum() + v.sum())) {
      log.diverged = true;
      log.diverged_at = tk;
      log.last = k;
      break;
    }
    if (k == steps) break;
    // Plant.step: τ (+ τ_e in its window) held over the substeps, the stops after each.
    held = tau;
    if (!s.has_window || (s.window_start <= tk && tk < s.window_end)) held = tau + s.tau_ext;
    excess.setZero();
    for (int i = 0; i < s.substeps; ++i) {
      plant.rk4(q, v, held, h);
      if (limited) {
        over = (s.lower - q).cwiseMax(q - s.upper);
        if (over.allFinite() && over.maxCoeff() > 0.0) {  // NaN: the sim's divergence
          excess = excess.cwiseMax(over);
          if (s.joint_limits) stop(plant, s.lower, s.upper, s.divergence_speed, q, v);
        }
      }
    }
    log.excess.row(k + 1) = excess.transpose();
    controller.advance(s.dt);
    double speed = 0.0;  // numpy's max: NaN if any is NaN (Eigen's maxCoeff may skip it)
    for (Eigen::Index j = 0; j < n; ++j)
      speed = std::isnan(v[j]) || std::isnan(speed) ? std::numeric_limits<double>::quiet_NaN()
                                                    : std::max(speed, std::abs(v[j]));
    if (!(std::isfinite(speed) && std::isfinite(q.sum())) || speed > s.divergence_speed) {
      log.diverged = true;
      log.diverged_at = (k + 1) * s.dt;
      log.last = k;
      break;
    }
  }
  return log;
}

}  // namespace elcore
