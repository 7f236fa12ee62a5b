// The closed loop (loop.hpp), as elregion/sim.py describes it, sample by sample.
#include "elregion/loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace elregion {

namespace {

void check_constants(const LoopSpec& s, Eigen::Index n) {
  require(s.steps >= 0 && s.steps < 10000000, "steps: 0 to 9999999 (at most 10000000 control "
                                               "samples, as elregion.scenario.params.MAX_SAMPLES)");
  require(s.delay >= 0 && s.delay <= 1000, "delay: 0 to 1000 samples");
  require(s.q0.size() == n && s.dq0.size() == n && s.torque_limit.size() == n,
          "q0, dq0 and torque_limit need one value per joint");
  require(s.q0.allFinite() && s.dq0.allFinite(), "q0 and dq0 must be finite");
  check_plant_spec(s.plant, n);
  require(s.check_every >= 1, "check_every must be >= 1");
}

void check_chunk(const LoopSpec& s, Eigen::Index n, Eigen::Index m) {
  const Eigen::Index rows = s.q_d.rows();
  require(s.first >= 0 && rows >= 1 && s.first + rows - 1 <= s.steps,
          "the loop's arrays need 1 to steps + 1 - first rows (first = " +
              std::to_string(s.first) + ", steps = " + std::to_string(s.steps) + ")");
  auto shape = [&](const RowMat& a, Eigen::Index cols, const char* name, bool optional) {
    if (optional && a.size() == 0) return;
    require(a.rows() == rows && a.cols() == cols,
            std::string("the loop's array ") + name + " needs " + std::to_string(rows) +
                " rows of " + std::to_string(cols));
  };
  shape(s.q_d, n, "q_d", false);
  shape(s.dq_d, n, "dq_d", false);
  shape(s.ddq_d, n, "ddq_d", false);
  shape(s.p_d, 3, "p_d", false);
  shape(s.R_d, 9, "R_d", false);
  shape(s.x_d, m, "x_d", false);
  shape(s.dx_d, m, "dx_d", false);
  shape(s.ddx_d, m, "ddx_d", false);
  shape(s.noise_q, n, "noise_q", true);
  shape(s.noise_dq, n, "noise_dq", true);
}

}  // namespace

void check_loop_spec(const LoopSpec& s, Eigen::Index n, Eigen::Index m) {
  check_constants(s, n);
  check_chunk(s, n, m);
}

LoopRun::LoopRun(const LoopSpec& s, Law& controller, PlantEngine& plant, Arm& log_arm)
    : controller_(controller), plant_(plant), arm_(log_arm), steps_(s.steps), delay_(s.delay) {
  const Eigen::Index n = s.q0.size();
  require(plant.nv() == n && controller.n() == n && log_arm.n() == n,
          "the plant, the controller and the robot need the same joints");
  require(controller.m() == log_arm.m(), "the controller and the robot need the same task space");
  check_constants(s, n);
  const bool limited =
      s.plant.lower.array().isFinite().any() || s.plant.upper.array().isFinite().any();
  q_ = s.q0;
  v_ = s.dq0;
  excess_ = limited ? Vec((s.plant.lower - q_).cwiseMax(q_ - s.plant.upper).cwiseMax(0.0))
                    : Vec(Vec::Zero(n));
  seen_q_.resize(delay_ + 1, n);
  seen_v_.resize(delay_ + 1, n);
  controller_.reset();
  plant_.reset();
}

LoopLog run_loop(const LoopSpec& s, Law& controller, PlantEngine& plant, Arm& log_arm) {
  LoopRun run(s, controller, plant, log_arm);
  require(s.first == 0 && s.q_d.rows() == s.steps + 1,
          "the loop's arrays need steps + 1 rows (the whole run)");
  return run.run(s);
}

LoopLog LoopRun::run(const LoopSpec& s) {
  // A chunk refused here leaves the run as it was; one that fails part way ends it.
  const Eigen::Index n = q_.size(), m = arm_.m();
  require(!finished_, "the run has ended");
  check_constants(s, n);  // each chunk's own (check_every, the plant, the measure are read here)
  require(s.first == next_, "the chunk must start at sample " + std::to_string(next_) +
                                " (it starts at " + std::to_string(s.first) + ")");
  require(s.steps == steps_ && s.delay == delay_,
          "a chunk needs the run's steps and delay");
  check_chunk(s, n, m);
  try {
    return run_chunk(s);
  } catch (...) {
    finished_ = true;  // the state stopped part way through the chunk: no run goes on from it
    throw;
  }
}

LoopLog LoopRun::run_chunk(const LoopSpec& s) {
  const Eigen::Index n = q_.size(), m = arm_.m();
  const int rows = static_cast<int>(s.q_d.rows()), first = s.first;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int columns = channel_columns(controller_.channels());
  LoopLog log;
  log.q = RowMat::Constant(rows, n, nan);
  log.dq = RowMat::Constant(rows, n, nan);
  log.x = RowMat::Constant(rows, m, nan);
  log.p = RowMat::Constant(rows, 3, nan);
  log.tau = RowMat::Constant(rows, n, nan);
  log.tau_cmd = RowMat::Constant(rows, n, nan);
  log.gravity = RowMat::Constant(rows, n, nan);
  log.excess = RowMat::Constant(rows, n, nan);
  log.channels = RowMat::Constant(rows, columns, nan);
  log.s = Vec::Constant(rows, nan);
  log.rot = Vec::Constant(arm_.pose() ? rows : 0, nan);

  Vec& q = q_;
  Vec& v = v_;
  Vec tau(n), tau_ctrl(n), tau_raw(n), qm(n), vm(n), excess(n);
  Vec chan(std::max(columns, 1));
  const int ring = delay_ + 1;
  log.last = first + rows - 1;
  finished_ = log.last == steps_;
  for (int k = first; k < first + rows; ++k) {
    const int r = k - first;
    if (s.interrupted && k % s.check_every == 0 && k > 0 && s.interrupted(k)) {
      log.interrupted = true;
      log.last = k - 1;
      finished_ = true;
      break;
    }
    const double tk = k * s.plant.dt;
    log.q.row(r) = q.transpose();
    log.dq.row(r) = v.transpose();
    log.excess.row(r) = excess_.transpose();
    seen_q_.row(k % ring) = q.transpose();
    seen_v_.row(k % ring) = v.transpose();
    // The measurement of `delay` periods ago (the initial state before that), plus noise.
    const int seen = std::max(k - delay_, 0);
    qm = seen_q_.row(seen % ring).transpose();
    vm = seen_v_.row(seen % ring).transpose();
    if (s.noise_q.size()) qm += s.noise_q.row(r).transpose();
    if (s.noise_dq.size()) vm += s.noise_dq.row(r).transpose();
    const Reference ref{Eigen::Map<const Vec>(s.q_d.row(r).data(), n),
                        Eigen::Map<const Vec>(s.dq_d.row(r).data(), n),
                        Eigen::Map<const Vec>(s.ddq_d.row(r).data(), n),
                        Eigen::Map<const Vec3>(s.p_d.row(r).data()),
                        Eigen::Map<const RowMat3>(s.R_d.row(r).data()),
                        Eigen::Map<const Vec>(s.x_d.row(r).data(), m),
                        Eigen::Map<const Vec>(s.dx_d.row(r).data(), m),
                        Eigen::Map<const Vec>(s.ddx_d.row(r).data(), m)};
    controller_.compute(tk, qm, vm, ref, tau_ctrl, tau_raw, chan.data());
    // The controller's output, then the simulator's saturation.
    tau = tau_ctrl.cwiseMin(s.torque_limit).cwiseMax(-s.torque_limit);
    // Log the plant's own state with what the controller decided.
    arm_.kinematics(q);
    log.p.row(r) = arm_.p.transpose();
    log.x.row(r) = arm_.coordinates().transpose();
    log.tau.row(r) = tau.transpose();
    log.tau_cmd.row(r) = tau_raw.transpose();
    log.s[r] = n <= kMaxJoints ? measure_of_inline(s.measure, MatJ(arm_.J))
                               : measure_of(s.measure, arm_.J);
    if (arm_.pose()) {
      const Mat3 R_d = ref.R_d;
      log.rot[r] = Arm::orientation_error(arm_.R, R_d);
    }
    log.gravity.row(r) = arm_.gravity(q).transpose();
    for (int c = 0; c < columns; ++c) log.channels(r, c) = chan[c];
    if (!std::isfinite(tau_raw.sum() + q.sum() + v.sum())) {
      log.diverged = true;
      log.diverged_at = tk;
      log.last = k;
      finished_ = true;
      break;
    }
    if (k == steps_) break;
    plant_period(plant_, s.plant, tk, q, v, tau, excess);
    excess_ = excess;
    controller_.advance(s.plant.dt);
    double speed = 0.0;  // numpy's max: NaN if any is NaN (Eigen's maxCoeff may skip it)
    for (Eigen::Index j = 0; j < n; ++j)
      speed = std::isnan(v[j]) || std::isnan(speed) ? nan : std::max(speed, std::abs(v[j]));
    if (!(std::isfinite(speed) && std::isfinite(q.sum())) || speed > s.divergence_speed) {
      log.diverged = true;
      log.diverged_at = (k + 1) * s.plant.dt;
      log.last = k;
      finished_ = true;
      break;
    }
  }
  next_ = log.last + 1;
  return log;
}

}  // namespace elregion
