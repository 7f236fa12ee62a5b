// AFRBC: the law built from its parameters (the derived gains, in one place), its compute as a
// composition of the pieces of afrbc_parts.cpp, regions.cpp and pull.cpp, and its advance.
#include "elregion/afrbc.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace elregion {

namespace {

constexpr double kPotentialTime = 0.005;  // [s] the shortest time constant M_jj/w of −wA1
constexpr double kTrackingRadius = 1.6;   // default tracking radius / the robot's reach
constexpr int kThetaLogLimit = 512;       // Θ̂ is logged whole up to this many weights
constexpr double kNominalLayer = 0.05;    // [rad/s] φ in the default Λ when φ is derived

void check_choice(const std::string& field, const std::string& value) {
  const auto& choices = parameter_choices().at(field);
  if (std::find(choices.begin(), choices.end(), value) != choices.end()) return;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  throw InvalidArgument(field + "=" + value + ": expected one of " + list);
}

// One value, or one per joint (params.per_joint).
VecJ per_joint(const std::vector<double>& v, int n, const char* name) {
  if (v.size() == 1) return VecJ::Constant(n, v[0]);
  require(static_cast<int>(v.size()) == n,
          std::string(name) + ": one value or one per joint (" + std::to_string(n) + ")");
  VecJ out(n);
  for (int j = 0; j < n; ++j) out[j] = v[static_cast<std::size_t>(j)];
  return out;
}

Alpha1 alpha1_of(const std::string& name) {
  if (name == "min_norm") return Alpha1::min_norm;
  if (name == "simple") return Alpha1::simple;
  if (name == "projected") return Alpha1::projected;
  return Alpha1::resolved;
}

}  // namespace

const std::map<std::string, std::vector<std::string>>& parameter_choices() {
  static const std::map<std::string, std::vector<std::string>> choices{
      {"alpha1", {"min_norm", "simple", "projected", "resolved"}},
      {"feedforward", {"fuzzy", "nominal_fuzzy", "nominal"}},
      {"approximator", {"full", "per_joint"}},
      {"inputs", {"q", "q_dq"}},
      {"alpha_dot", {"filtered", "reference"}},
      {"external_push", {"null_space", "full"}},
      {"pass_through", {"inside", "interior", "none"}},
      {"tuning", {"off", "tables", "region"}},
  };
  return choices;
}

namespace {

void check_setup(const AFRBCSetup& s, int n) {
  const AFRBCParams& p = s.afrbc;
  require(n <= kMaxJoints, "the core's AFRBC takes arms of at most " +
                               std::to_string(kMaxJoints) + " joints");
  const std::pair<const char*, const std::string*> named[] = {
      {"alpha1", &p.alpha1},       {"feedforward", &p.feedforward},
      {"approximator", &p.approximator}, {"inputs", &p.inputs},
      {"alpha_dot", &p.alpha_dot}, {"external_push", &p.external_push},
      {"pass_through", &s.regions.pass_through}, {"tuning", &s.regions.tuning}};
  for (const auto& [field, value] : named) check_choice(field, *value);
  require(s.regions.N >= 2 && s.regions.N % 2 == 0 && s.task.Ne >= 2 && s.task.Ne % 2 == 0,
          "the potentials' orders N and Ne must be even integers >= 2");
  require(s.torque_limit.size() == n && (s.torque_limit.array() > 0).all(),
          "torque_limit: one limit > 0 per joint [N·m]");
  require(p.loop_gain > 0.0 && p.loop_gain <= 2.0, "afrbc.loop_gain must be in (0, 2]");
  require(p.measurement_delay >= 0, "afrbc.measurement_delay must be >= 0 [samples]");
  require(p.measurement_delay == 0 || p.velocity_filter > 0.0,
          "afrbc.measurement_delay > 0 needs afrbc.velocity_filter > 0: the prediction across "
          "the delay is the measurement filter's");
  for (const RuleBase2* rb : {&s.tuner_external, &s.tuner_internal, &s.table_i, &s.table_ii,
                              &s.kp_system, &s.kx_system})
    rb->check();
}

// The gains the law derives from its parameters and the model (AFRBC.__init__ of the paper's
// reading): w, K2, Γ, Λ, the budget, the bands, Θ̂'s box, the tracking radius.
AFRBCGains derive_gains(const AFRBCSetup& s, const ArmModel& arm,
                        const std::shared_ptr<const ArmModel>& shared) {
  const AFRBCParams& p = s.afrbc;
  const RegionParams& rp = s.regions;
  const int n = arm.n();
  const Vec& limit = s.torque_limit;
  const bool finite = limit.allFinite();
  const ArmInfo& info = arm.info();
  AFRBCGains g;
  // The tracking region scales with the robot (1.6 × its reach; a frame that only turns, reach
  // 0, takes the task's length L), so the pull's rate is the same on any arm.
  g.tracking_radius = s.task.radius
                          ? *s.task.radius
                          : kTrackingRadius * (info.reach > 1e-6 ? info.reach : info.length);
  Arm scratch(shared);
  const VecJ M_home = scratch.mass_matrix(info.q_home).diagonal();
  g.inertia_home = M_home;
  // −wA1 acts on joint j with the time constant M_jj/w: no faster than the sampling allows.
  g.w_A = p.potential_weight ? *p.potential_weight
                             : std::min(1.0, M_home.minCoeff() / kPotentialTime);
  g.K2_matrix = !p.K2.has_value();  // K2(q) = κ M̂(q): one bandwidth in every direction
  g.K2_bandwidth = p.K2_bandwidth;
  g.K2 = g.K2_matrix ? VecJ(p.K2_bandwidth * M_home) : per_joint(*p.K2, n, "afrbc.K2");
  g.gamma = p.gamma ? per_joint(*p.gamma, n, "afrbc.gamma") : VecJ(p.gamma_inertia * M_home);
  if (p.Lambda) g.Lambda = per_joint(*p.Lambda, n, "afrbc.Lambda");
  else if (g.K2_matrix) g.Lambda = VecJ::Zero(n);
  else g.Lambda = 0.5 * g.K2 * std::max(p.boundary_layer.value_or(kNominalLayer), 1e-3);
  g.switching = (g.Lambda.array() != 0.0).any();
  g.derived_layer = !p.boundary_layer.has_value();
  g.delay = p.measurement_delay;
  g.redundant = n > arm.m();
  g.predict = p.velocity_filter > 0;  // without a velocity filter, nothing to predict for
  g.has_budget = p.torque_budget && finite;
  g.budget = g.has_budget ? VecJ((1.0 - p.torque_reserve) * limit) : VecJ::Zero(n);
  g.yield = rp.pull_yields && !g.redundant;  // on a redundant arm the task keeps priority
  g.push_band = std::max(1.0 - 1.0 / (1.0 + rp.push_margin), 1e-6);
  g.guard = p.torque_guard && finite;
  g.full_external = g.redundant && p.external_push == "full";
  g.use_nominal = p.feedforward == "nominal" || p.feedforward == "nominal_fuzzy";
  g.fuzzy = p.feedforward == "fuzzy" || p.feedforward == "nominal_fuzzy";
  g.alpha_dot_filtered = p.alpha_dot == "filtered";
  g.mp = info.position_rows;
  g.alpha1 = alpha1_of(p.alpha1);
  g.theta_max = VecJ(n);  // half of each limit by default (50 N·m where there is none)
  for (int j = 0; j < n; ++j)
    g.theta_max[j] = p.theta_max ? *p.theta_max
                                 : (std::isfinite(limit[j]) ? 0.5 * limit[j] : 50.0);
  return g;
}

// The largest coefficient c of a region whose push the velocity loop holds where it starts
// (push.py's coefficient_cap). There (N = 2, |∂ρ/∂q| = 1/r at the edge) |Δε_q| grows with the
// distance δ into the region as k0 δ, k0 = 4 α_s c s²/r²; the velocity loop follows it with
// bandwidth κ, so the cascade is q̈ = κ(−k0 δ − q̇), damping ratio ½√(κ/k0). c is capped so
// that k0 ≤ push_stiffness · κ (κ along the region's joints for a diagonal K2).
double coefficient_cap(const RegionSpec& r, const RegionParams& rp, const AFRBCGains& g, int n) {
  if (std::isinf(rp.push_stiffness) || rp.N != 2) return std::numeric_limits<double>::infinity();
  double kappa = g.K2_bandwidth;
  if (!g.K2_matrix) {
    std::vector<int> joints;
    if (r.shape == RegionShape::joint || r.shape == RegionShape::limit) joints = {r.joint};
    else if (r.shape == RegionShape::value) joints = r.joints;
    else for (int j = 0; j < n; ++j) joints.push_back(j);
    kappa = std::numeric_limits<double>::infinity();
    for (int j : joints) kappa = std::min(kappa, g.K2[j] / g.inertia_home[j]);
  }
  return rp.push_stiffness * kappa * r.radius * r.radius / (4.0 * rp.alpha_s * r.scale * r.scale);
}

// The push of every region with its tuner (RegionPushes, push.py's make_tuner).
PushSpec make_push_spec(const AFRBCSetup& s, const AFRBCGains& g, int n) {
  const RegionParams& rp = s.regions;
  PushSpec ps;
  ps.tuner_external = s.tuner_external;
  ps.tuner_internal = s.tuner_internal;
  ps.table_i = s.table_i;
  ps.table_ii = s.table_ii;
  ps.tuner_out_min = s.tuner_out_min;
  ps.alpha_s = rp.alpha_s;
  ps.N = rp.N;
  ps.push_max = rp.push_max;
  ps.push_margin = rp.push_margin;
  ps.side_band = rp.side_band;
  ps.pass_band = rp.pass_band;
  ps.tuning_lo = rp.tuning_band[0];
  ps.tuning_span = rp.tuning_band[1] - rp.tuning_band[0];
  ps.tuning_filter = s.afrbc.tuning_filter;
  ps.full_external = g.full_external;
  for (const RegionSpec& r : s.push_regions) {
    r.check(n);
    PushRegion pr;
    pr.region = r;
    pr.passable = (rp.pass_through == "interior" && r.interior) ||
                  (rp.pass_through == "inside" && r.inside);
    pr.coefficient_max = coefficient_cap(r, rp, g, n);
    if (r.kind == RegionKind::limit) {  // a joint limit: a plain barrier, no fuzzy tuning
      pr.tuner = Tuner::fixed;
      pr.fixed = rp.limit_coefficient;
    } else if (rp.tuning == "off") {
      pr.tuner = Tuner::fixed;
      pr.fixed = r.kind == RegionKind::external ? rp.beta : rp.eta;
    } else if (rp.tuning == "tables" && r.shape == RegionShape::joint) {
      pr.tuner = r.kind == RegionKind::external ? Tuner::table_i : Tuner::table_ii;
    } else {
      pr.tuner = r.kind == RegionKind::external ? Tuner::external : Tuner::internal;
    }
    ps.regions.push_back(std::move(pr));
  }
  return ps;
}

// The fuzzy approximator (afrbc/approximator.py): its basis over q (or q, q̇), Γ and Θ̂'s box.
Approximator make_approximator(const AFRBCSetup& s, const AFRBCGains& g, const ArmInfo& info,
                               int n) {
  const AFRBCParams& p = s.afrbc;
  Approximator a;
  a.n = n;
  a.full = p.approximator == "full";
  const bool with_dq = p.inputs == "q_dq";
  Mat qr(n, 2);  // afrbc.q_range, else the builder's (the trajectory's span), else sampling's
  if (p.q_range) {
    for (int j = 0; j < n; ++j) qr.row(j) << (*p.q_range)[0], (*p.q_range)[1];
  } else if (s.q_range) {
    qr = *s.q_range;
  } else {
    qr.col(0) = info.sample_lower;
    qr.col(1) = info.sample_upper;
  }
  require(qr.rows() == n && qr.cols() == 2, "the approximator's q_range must be (n, 2)");
  const double sigma = p.basis_sigma ? *p.basis_sigma : 0.0;
  if (a.full) a.all = FullBasis::make(qr, p.sets, sigma, with_dq, p.dq_range.data());
  else a.joint = JointBasis::make(qr, p.sets, sigma, with_dq, p.dq_range.data(), sigma);
  a.rows = a.full ? a.all.rows() : a.joint.rows();
  a.gamma = g.gamma;
  a.theta_max = g.theta_max;
  a.leakage = p.leakage;
  a.bounded = g.theta_max.allFinite();
  return a;
}

}  // namespace

AFRBCLaw::AFRBCLaw(std::shared_ptr<const ArmModel> model, AFRBCSetup setup)
    : model_(std::move(model)), s_(std::move(setup)) {
  require(model_ != nullptr, "AFRBC needs a model");
  n_ = model_->n();
  const int n = n_;
  check_setup(s_, n);
  g_ = derive_gains(s_, *model_, model_);
  push_ = make_push_spec(s_, g_, n);
  pull_.alpha_x = s_.task.alpha_x;
  pull_.radius = g_.tracking_radius;
  pull_.N = s_.regions.N;
  pull_.Ne = s_.task.Ne;
  pull_.printed = s_.task.printed;
  pull_.regions = s_.task_regions;
  for (const auto& r : pull_.regions)
    require(r.center.size() == g_.mp && r.a_r > 0.0 && r.Ni >= 2 && r.Ni % 2 == 0,
            "a task region needs a centre on the task's translation rows, a_r > 0, even Ni");
  if (g_.fuzzy) approx_ = make_approximator(s_, g_, model_->info(), n);
  damping_.matrix = g_.K2_matrix;
  damping_.bandwidth = g_.K2_bandwidth;
  damping_.w_A = g_.w_A;
  damping_.K2 = g_.K2;
  // The channels, in the order of the Python AFRBC.channels.
  const int r = static_cast<int>(push_.regions.size());
  const int ri = static_cast<int>(pull_.regions.size());
  channels_ = {{"coefficients", {r}}, {"k_p", {}}, {"k_x", {ri}}, {"theta_norm", {}},
               {"push_norm", {}}, {"potential", {}}, {"z2", {n}}, {"A1", {n}},
               {"alpha1", {n}}, {"s", {}}, {"budget_scale", {}}, {"torque_guard", {}},
               {"boundary_layer", {}}, {"pull_stiffness_scale", {}}};
  log_theta_ = g_.fuzzy && approx_.rows * n <= kThetaLogLimit;
  if (log_theta_) channels_.push_back({"theta", {static_cast<int>(approx_.rows), n}});
}

AFRBCState AFRBCLaw::initial_state() const {
  const int n = n_;
  const auto r = static_cast<Eigen::Index>(push_.regions.size());
  const auto ri = static_cast<Eigen::Index>(pull_.regions.size());
  AFRBCState s;
  s.t = kNaN;
  s.theta = Mat::Zero(g_.fuzzy ? approx_.rows : 0, n);
  s.coefficients = Vec::Constant(r, kNaN);
  s.k_p = kNaN;
  s.k_x = Vec::Constant(ri, kNaN);
  s.alpha1 = VecJ::Constant(n, kNaN);
  s.alpha1_dot = VecJ::Zero(n);
  s.side = Mat::Zero(r, n);
  s.q_hat = VecJ::Constant(n, kNaN);
  s.v_hat = VecJ::Zero(n);
  s.a_hat = Mat::Zero(g_.delay + 1, n);
  s.d_hat = VecJ::Zero(n);
  return s;
}

std::unique_ptr<AFRBCWork> AFRBCLaw::work() const {
  auto w = std::make_unique<AFRBCWork>(Arm(model_));
  w->pushes.resize(static_cast<Eigen::Index>(push_.regions.size()), n_, g_.full_external);
  w->pull.resize(pull_.regions.size(), g_.mp);
  w->xi = Mat::Zero(g_.fuzzy ? approx_.rows : 0, n_);
  // Every scratch at its size now, so that a control step allocates nothing: the basis's once
  // evaluated (its workspace sizes itself), the task regions' gains.
  if (g_.fuzzy) approx_.basis(model_->info().q_home, Vec::Zero(n_), w->basis, w->xi);
  const auto ri = static_cast<Eigen::Index>(pull_.regions.size());
  w->k_x = Vec::Zero(ri);
  w->k_x_keep = Vec::Zero(ri);
  return w;
}

void AFRBCLaw::resize(AFRBCOutput& out) const {
  out.tau = Vec::Zero(n_);
  out.tau_raw = Vec::Zero(n_);
  out.log = Vec::Zero(channel_columns(channels_));
  out.update.next = initial_state();
  out.update.theta_rate = Mat::Zero(g_.fuzzy ? approx_.rows : 0, n_);
}

void AFRBCLaw::advance(const AFRBCState& state, const AFRBCUpdate& u, double dt,
                       AFRBCState& next) const {
  if (&next != &state) next.theta = state.theta;
  if (u.has_rate) approx_.integrate(next.theta, u.theta_rate, dt);  // Approximator.integrate
  next.t = u.next.t;
  next.coefficients = u.next.coefficients;
  next.k_p = u.next.k_p;
  next.k_x = u.next.k_x;
  next.alpha1 = u.next.alpha1;
  next.alpha1_dot = u.next.alpha1_dot;
  next.side = u.next.side;
  next.q_hat = u.next.q_hat;
  next.v_hat = u.next.v_hat;
  next.a_hat = u.next.a_hat;
  next.d_hat = u.next.d_hat;
}

// The task pull (28) with the tuned k_p, k_x, capped in the joint space: Δx, Δε_x and JᵀΔε_x.
void AFRBCLaw::task_terms(AFRBCWork& w, const VecJ& q, const VecJ& dq, const Reference& ref,
                         double h, const AFRBCState& state, TaskVec& dx, TaskVec& eps_x,
                         VecJ& task_term, double& k_p, double& k_p_state,
                         double& pull_potential, double& stiffness_scale) const {
  Arm& arm = w.arm;
  const TaskSpaceParams& tp = s_.task;
  dx = arm.task_error(ref.p_d, ref.R_d);
  const TaskVec xdot = w.J * dq;
  const Eigen::Index mp = g_.mp;
  const TaskVec e_vec = dx.head(mp), de_vec = (xdot - ref.dx_d).head(mp);
  const double e = std::sqrt(e_vec.dot(e_vec));
  k_p_state = state.k_p;
  if (tp.tune_kp) {
    const double de = e > 1e-12 ? e_vec.dot(de_vec) / e : std::sqrt(de_vec.dot(de_vec));
    k_p = k_p_state = lowpass(state.k_p, s_.kp_system(e, de), h, s_.afrbc.tuning_filter);
  } else {
    k_p = tp.k_p;
  }
  const TaskVec x_pos = arm.coordinates().head(mp);
  task_region_gains(pull_.regions, tp.tune_kx, tp.k_x, s_.kx_system, x_pos, xdot.head(mp), h,
                    state.k_x, s_.afrbc.tuning_filter, w.k_x, w.k_x_keep);
  task_pull(pull_, dx, x_pos, k_p, w.k_x, w.pull, eps_x, pull_potential);
  task_term = w.J.transpose() * eps_x;
  const double size = std::sqrt(task_term.dot(task_term));
  if (size > tp.pull_max) {  // a bounded pull: Δε_x scaled, its direction kept
    eps_x = eps_x * (tp.pull_max / size);
    task_term = task_term * (tp.pull_max / size);
  }
  // A pull no stiffer in the joints than the velocity loop that follows it holds.
  stiffness_scale = 1.0;
  if (std::isfinite(tp.pull_stiffness) && tp.Ne == 2) {
    const double gain = 2.0 * s_.task.alpha_x * k_p / (g_.tracking_radius * g_.tracking_radius);
    const bool need_M = !g_.K2_matrix && !(g_.use_nominal || g_.K2_matrix);
    const MatJ M = need_M ? MatJ(arm.mass_matrix(q)) : w.M;
    stiffness_scale = pull_scale(w.J, g_.K2_matrix, g_.K2_bandwidth, g_.K2, M, gain,
                                 tp.pull_stiffness);
    if (stiffness_scale < 1.0) {
      eps_x = eps_x * stiffness_scale;
      task_term = task_term * stiffness_scale;
    }
  }
}

// The push's part of A1; on a redundant arm the push and the posture act in the task's null
// space, N = I − Jᵀ(JJᵀ + λ²I)⁻¹J (the external push in the full space if asked).
VecJ AFRBCLaw::push_part(const AFRBCWork& w, const VecJ& q, const Reference& ref) const {
  if (!g_.redundant) return w.pushes.push;
  const MatJ& J = w.J;
  MatJ JJt = J * J.transpose();
  JJt.diagonal().array() += s_.afrbc.null_damping * s_.afrbc.null_damping;
  const MatJ N_proj = MatJ::Identity(n_, n_) - J.transpose() * JJt.partialPivLu().solve(J);
  VecJ out = N_proj * (w.pushes.push + s_.afrbc.posture_gain * (q - ref.q_d));
  if (g_.full_external) out = out + w.pushes.full;
  return out;
}

// The nominal part of f̂ ≈ M̂α̇1 + Ĉα1 + Ĝ (41) (zero without a nominal model).
VecJ AFRBCLaw::feedforward(const AFRBCWork& w, const Reference& ref, const VecJ& alpha1,
                           const VecJ& alpha1_dot) const {
  if (!g_.use_nominal) return VecJ::Zero(n_);
  if (g_.alpha_dot_filtered) return (w.M * alpha1_dot + w.C * alpha1) + w.G;
  return (w.M * ref.ddq_d + w.C * alpha1) + w.G;
}

void AFRBCLaw::compute(AFRBCWork& w, double t, const VecIn& q_meas, const VecIn& dq_meas,
                       const Reference& ref, const AFRBCState& st, AFRBCOutput& out) const {
  const AFRBCParams& p = s_.afrbc;
  const AFRBCGains& g = g_;
  const double h = !std::isnan(st.t) ? t - st.t : 0.0;
  AFRBCState& next = out.update.next;
  // The law works on the filtered measurement, predicted across its delay to the present; the
  // raw one only feeds the filter.
  VecJ q, dq;
  const VecJ a_meas = st.a_hat.row(0).transpose();
  measurement_filter(p.velocity_filter, p.position_bandwidth, st.q_hat, st.v_hat, st.d_hat,
                     a_meas, q_meas, dq_meas, h, q, dq, next.d_hat);
  next.q_hat = q;
  next.v_hat = dq;
  predict_present(st.a_hat, next.d_hat, h, q, dq);
  Arm& arm = w.arm;
  arm.kinematics(q);
  const bool dynamics = g.use_nominal || g.K2_matrix;
  if (dynamics) arm.dynamics(q, dq);
  w.J = arm.J;  // the terms at the filtered state, inline (what follows allocates nothing)
  if (dynamics) {
    w.M = arm.M;
    w.C = arm.C;
    w.G = arm.G;
  }
  region_pushes(push_, arm, q, dq, h, st.coefficients, st.side, ref.q_d, w.J, w.pushes);
  TaskVec dx, eps_x;
  VecJ task_term;
  double k_p, pull_potential, pull_kept;
  task_terms(w, q, dq, ref, h, st, dx, eps_x, task_term, k_p, next.k_p, pull_potential,
             pull_kept);
  // The fuzzy residual first: with Ĝ it is what holding the arm costs (the budget below).
  VecJ residual = VecJ::Zero(n_);
  if (g.fuzzy) {
    approx_.basis(q, dq, w.basis, w.xi);
    approx_.estimate(st.theta, w.xi, residual);
  }
  VecJ push = push_part(w, q, ref);
  if (g.yield)  // inside a region the pull loses its part that would drive the arm further in
    task_term = -without_inward(-task_term, w.pushes, true, s_.regions.push_margin, g.push_band);
  VecJ v0;  // the nominal velocity of (33): it does not depend on A1
  if (g.alpha1 == Alpha1::projected) v0 = ref.dq_d;
  else if (g.alpha1 == Alpha1::resolved)
    v0 = resolved_rate(w.J, ref.dx_d, ref.dq_d, dx, w.pushes, p.ff_sigma_threshold,
                       p.ff_lambda_max, p.error_rate, g.redundant, s_.regions.push_margin,
                       g.push_band);
  double budget_scale = 1.0;
  if (g.has_budget) {  // τ = c0 − (wI + K2)A1: fit A1 so that τ stays within the budget
    const bool has_v0 = g.alpha1 == Alpha1::projected || g.alpha1 == Alpha1::resolved;
    const VecJ v_ref = has_v0 ? v0 : VecJ(ref.dq_d);
    const VecJ c0 = (residual + feedforward(w, ref, v_ref, st.alpha1_dot)) -
                    damping_.damp(w.M, dq - v_ref);
    budget_scale = fit_budget(damping_, w.M, g.budget, c0, push, task_term);
    eps_x = eps_x * budget_scale;  // for s of (33): the pull's size, roughly
  }
  const VecJ A1 = push + task_term;
  double s;
  const VecJ alpha1 = virtual_control(g.alpha1, A1, eps_x, ref.dx_d, ref.dq_d, v0,
                                      p.alpha1_eps, s);
  const VecJ z2 = dq - alpha1;
  VecJ alpha1_dot = st.alpha1_dot;  // α̇1 by a low-passed difference of α1, if asked
  if (g.use_nominal && g.alpha_dot_filtered && h > 0.0 && !std::isnan(st.alpha1[0])) {
    const double k = h / (p.alpha_dot_filter + h);
    alpha1_dot = st.alpha1_dot + ((alpha1 - st.alpha1) * (k / h) - st.alpha1_dot * k);
  }
  VecJ ff = feedforward(w, ref, alpha1, alpha1_dot);  // f̂ ≈ Mα̇1 + Cα1 + G (41)
  out.update.has_rate = g.fuzzy;
  if (g.fuzzy) {
    ff += residual;
    approx_.rate(st.theta, w.xi, z2, out.update.theta_rate);  // (43), projected
  }
  const double phi = layer(w, q, h);
  VecJ tau_raw = ((-g.w_A) * A1 - damping_.damp(w.M, z2)) + ff - switching(z2, g.Lambda, phi);
  double guard = 1.0;
  if (g.guard && dynamics)  // the statics, and Ĝ where the limits cannot hold them
    guard = within_limits(tau_raw, VecJ(residual + w.G), w.G, VecJ(s_.torque_limit));
  else if (g.guard)
    guard = within_limits(tau_raw, residual, VecJ::Zero(n_), VecJ(s_.torque_limit));
  const VecJ tau = tau_raw.cwiseMin(s_.torque_limit).cwiseMax(-s_.torque_limit);
  // The acceleration the model expects from the torque sent, for the next sample's filter:
  // M̂⁻¹(τ − Θ̂ᵀξ − Ĉq̇ − Ĝ) from the terms at hand, or ABA where they were not needed.
  next.a_hat = st.a_hat;
  if (g.predict) {  // the oldest row is used up; the newest is this torque's
    const VecJ applied = tau - residual;
    VecJ a_new;
    if (dynamics) a_new = w.M.partialPivLu().solve(applied - (w.C * dq + w.G));
    else a_new = arm.forward_dynamics(q, dq, applied);
    const Eigen::Index d = g.delay;
    for (Eigen::Index i = 0; i < d; ++i) next.a_hat.row(i) = st.a_hat.row(i + 1);
    next.a_hat.row(d) = a_new.transpose();
  }
  out.tau = tau;
  out.tau_raw = tau_raw;
  write_log(w, st, k_p, w.pushes.potential + pull_potential, z2, A1, alpha1, s, budget_scale,
            guard, phi, pull_kept, out.log.data());
  next.t = t;
  next.coefficients = w.pushes.filtered;
  next.k_x = w.k_x_keep;
  next.alpha1 = alpha1;
  next.alpha1_dot = alpha1_dot;
  next.side = w.pushes.side;
}

// φ of the switching term: the user's, or what the loop holds at this sample's M̂(q).
double AFRBCLaw::layer(AFRBCWork& w, const VecJ& q, double h) const {
  const AFRBCParams& p = s_.afrbc;
  if (!g_.derived_layer) return *p.boundary_layer;
  if (!g_.switching) return std::numeric_limits<double>::infinity();
  const bool dynamics = g_.use_nominal || g_.K2_matrix;
  const MatJ M = dynamics ? w.M : MatJ(w.arm.mass_matrix(q));
  return boundary_layer(M, g_.K2_matrix, g_.K2_bandwidth, g_.K2, g_.Lambda, h, p.loop_gain,
                        p.velocity_noise, p.velocity_filter);
}

// The channels, in the order of channels().
void AFRBCLaw::write_log(const AFRBCWork& w, const AFRBCState& st, double k_p, double potential,
                         const VecJ& z2, const VecJ& A1, const VecJ& alpha1, double s,
                         double budget_scale, double guard, double phi, double pull_kept,
                         double* out) const {
  const PushResult& pu = w.pushes;
  for (Eigen::Index i = 0; i < pu.coefficients.size(); ++i) *out++ = pu.coefficients[i];
  *out++ = k_p;
  for (Eigen::Index i = 0; i < w.k_x.size(); ++i) *out++ = w.k_x[i];
  double th2 = 0.0;
  for (Eigen::Index k = 0; k < st.theta.rows(); ++k)
    for (Eigen::Index j = 0; j < st.theta.cols(); ++j) th2 += st.theta(k, j) * st.theta(k, j);
  *out++ = std::sqrt(th2);
  *out++ = std::sqrt(pu.push.dot(pu.push) + (g_.full_external ? pu.full.dot(pu.full) : 0.0));
  *out++ = potential;
  for (Eigen::Index j = 0; j < n_; ++j) *out++ = z2[j];
  for (Eigen::Index j = 0; j < n_; ++j) *out++ = A1[j];
  for (Eigen::Index j = 0; j < n_; ++j) *out++ = alpha1[j];
  *out++ = s;
  *out++ = budget_scale;
  *out++ = guard;
  *out++ = phi;
  *out++ = pull_kept;
  if (log_theta_)
    for (Eigen::Index k = 0; k < st.theta.rows(); ++k)
      for (Eigen::Index j = 0; j < n_; ++j) *out++ = st.theta(k, j);
}

AFRBCRunner::AFRBCRunner(std::shared_ptr<const AFRBCLaw> law)
    : law_(std::move(law)), work_(law_->work()) {
  law_->resize(out_);
  law_->resize(spare_out_);
  initial_ = law_->initial_state();
  spare_ = initial_;
  reset();
}

std::unique_ptr<Law> AFRBCRunner::fresh() const {
  return std::make_unique<AFRBCRunner>(law_);
}

void AFRBCRunner::reset() {
  state_ = initial_;  // a copy into storage of the same shapes: no allocation
  pending_ = false;
}

void AFRBCRunner::compute(double t, const VecIn& q, const VecIn& dq, const Reference& ref,
                              Vec& tau, Vec& tau_raw, double* log) {
  law_->compute(*work_, t, q, dq, ref, state_, out_);
  tau = out_.tau;
  tau_raw = out_.tau_raw;
  std::copy(out_.log.data(), out_.log.data() + out_.log.size(), log);
  pending_ = true;
}

void AFRBCRunner::advance(double dt) {
  if (!pending_) return;
  law_->advance(state_, out_.update, dt, state_);
  pending_ = false;
}

bool AFRBCRunner::try_step(bool first, double dt, double t, const VecIn& q,
                               const VecIn& dq, const Reference& ref, Vec& tau, Vec& tau_raw,
                               double* log) {
  // The candidate state and output go to the spares; they replace the kept ones (a swap, no
  // copy) only when the torque is finite.
  if (first || !pending_) spare_ = initial_;
  else law_->advance(state_, out_.update, dt, spare_);
  law_->compute(*work_, t, q, dq, ref, spare_, spare_out_);
  if (!spare_out_.tau_raw.allFinite() || !spare_out_.tau.allFinite()) return false;
  std::swap(state_, spare_);
  std::swap(out_, spare_out_);
  pending_ = true;
  tau = out_.tau;
  tau_raw = out_.tau_raw;
  std::copy(out_.log.data(), out_.log.data() + out_.log.size(), log);
  return true;
}

}  // namespace elregion
