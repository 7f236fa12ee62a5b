// The adaptive fuzzy-region-based controller (AFRBC), generalised to n joints: the one law that
// runs (the readable Python reference of the same law lives in the tests, as its oracle).
//
// With the region push Δε_q (27) (regions.hpp) and the task pull Δε_x (28) (pull.hpp):
//   A1 = Δε_q + JᵀΔε_x (34),  α1 = v − A1 (33),  z2 = q̇ − α1,
//   τ = −w A1 − K2 z2 + f̂ − Λ sat(z2/φ) (42),  dΘ̂_{:,j}/dt = −Γ_j ξ_j z2_j (43).
// (33) is read as the minimum-norm correction of a nominal velocity v0 that makes A1ᵀv = s =
// Δε_xᵀẋ_d (up to ε); f̂ is Pinocchio's nominal model plus a fuzzy residual Θ̂ᵀξ (or either
// alone). The law works on a model-predicted filter of the measurement (predicted across a
// known measurement delay to the present), fits the push and pull into a torque budget and
// guards the limits. It keeps its gains within what the sampled velocity loop holds: the
// switching term's layer φ is derived from M̂(q), K2, Λ and h at every sample, and the push's
// stiffness where it starts and the pull's joint-space stiffness are capped by multiples of the
// velocity loop's bandwidth (tests/reference/loop_rate.py). Every piece is a function of its
// inputs below; AFRBCLaw::compute composes them and AFRBCLaw::advance alone moves the state on.
//
// Parameters are declared once, in Python (elregion/params.py: AFRBCParams, RegionParams,
// TaskSpaceParams — their docs, units and bounds); the X-macro lists below name the same fields,
// which reach this struct by name (a test fails when a field exists on one side only).
#pragma once

#include "elregion/arm.hpp"
#include "elregion/law.hpp"
#include "elregion/fuzzy.hpp"
#include "elregion/pull.hpp"
#include "elregion/regions.hpp"

#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace elregion {

namespace param {
using F = double;
using I = int;
using B = bool;
using S = std::string;
using OF = std::optional<double>;
using V = std::vector<double>;  // one value, or one per joint
using OV = std::optional<std::vector<double>>;
using P = std::array<double, 2>;
using OP = std::optional<std::array<double, 2>>;
}  // namespace param

#define ELREGION_AFRBC_PARAMS(X)                                                             \
  X(OV, K2) X(F, K2_bandwidth) X(OF, potential_weight) X(OV, Lambda) X(OF, boundary_layer)   \
  X(F, loop_gain) X(F, velocity_noise) X(OV, gamma) X(F, gamma_inertia) X(F, leakage)        \
  X(OF, theta_max) X(S, alpha1) X(F, ff_sigma_threshold) X(F, ff_lambda_max)                 \
  X(F, error_rate) X(F, alpha1_eps) X(S, feedforward) X(S, approximator) X(S, inputs)        \
  X(I, sets) X(OP, q_range) X(P, dq_range) X(OF, basis_sigma) X(S, alpha_dot)                \
  X(F, alpha_dot_filter) X(F, velocity_filter) X(F, position_bandwidth)                      \
  X(I, measurement_delay) X(B, torque_budget) X(F, torque_reserve) X(B, torque_guard)        \
  X(F, tuning_filter) X(S, external_push) X(F, posture_gain) X(F, null_damping)

#define ELREGION_REGION_PARAMS(X)                                                             \
  X(F, b_external) X(F, b_internal) X(I, N) X(F, alpha_s) X(B, normalized) X(F, push_max)     \
  X(F, push_stiffness) X(F, push_margin) X(F, side_band) X(B, pull_yields)                    \
  X(S, pass_through) X(F, pass_band)                                                          \
  X(S, tuning) X(B, joint_limits) X(F, limit_band) X(F, limit_coefficient) X(P, tuning_band)  \
  X(F, beta) X(F, eta) X(F, beta_max) X(F, rate_scale)

#define ELREGION_TASK_PARAMS(X)                                                              \
  X(F, alpha_x) X(OF, radius) X(I, Ne) X(F, pull_max) X(F, pull_stiffness) X(F, k_p)         \
  X(F, k_x) X(B, tune_kp)                                                                     \
  X(B, tune_kx) X(F, internal_margin) X(F, transition) X(I, Ni) X(B, internal_regions)       \
  X(B, printed)

#define ELREGION_FIELD(T, name) param::T name{};
struct AFRBCParams {
  ELREGION_AFRBC_PARAMS(ELREGION_FIELD)
};
struct RegionParams {
  ELREGION_REGION_PARAMS(ELREGION_FIELD)
};
struct TaskSpaceParams {
  ELREGION_TASK_PARAMS(ELREGION_FIELD)
};
#undef ELREGION_FIELD

// The allowed values of each parameter that is a name: field → choices.
const std::map<std::string, std::vector<std::string>>& parameter_choices();

// Everything the law is built from: the parameters, the regions it pushes from (radius
// (1 + push_margin)·b, joint limits included), the internal task regions, the torque limits, the
// approximator's q range from the builder (the trajectory's span ± 0.3 rad; none: the arm's
// sampling range) and the fuzzy systems (elregion.fuzzy, as specs).
struct AFRBCSetup {
  AFRBCParams afrbc;
  RegionParams regions;
  TaskSpaceParams task;
  std::vector<RegionSpec> push_regions;
  std::vector<TaskRegionSpec> task_regions;
  Vec torque_limit;
  std::optional<Mat> q_range;
  RuleBase2 kp_system, kx_system, table_i, table_ii, tuner_external, tuner_internal;
  double tuner_out_min = 1.0;
};

enum class Alpha1 { min_norm, simple, projected, resolved };

// The quantities the law derives from its parameters and the model, in one place.
struct AFRBCGains {
  double tracking_radius = 1.0;  // r of the tracking region [m]
  double w_A = 1.0;              // weight of −wA1 [N·m·s/rad]
  bool K2_matrix = true;         // K2(q) = κ M̂(q) (else the diagonal K2)
  double K2_bandwidth = 40.0;    // κ [1/s]
  VecJ K2;                       // the diagonal K2, or κ diag M̂(q_home) [N·m·s/rad]
  VecJ inertia_home;             // diag M̂(q_home) [kg·m²]
  VecJ gamma, Lambda, theta_max;  // Γ [-], Λ [N·m], Θ̂'s box [N·m]
  bool derived_layer = true;     // φ of Λ sat(z2/φ) from the loop (boundary_layer), per sample
  bool switching = false;        // Λ ≠ 0: there is a switching term at all
  int delay = 0;                 // the measurement's delay the filter predicts across [samples]
  bool has_budget = false;
  VecJ budget;                   // (1 − reserve)·limit [N·m]
  bool guard = false, yield = true, redundant = false, predict = false;
  bool use_nominal = true, fuzzy = true, full_external = false, alpha_dot_filtered = false;
  double push_band = 0.05;
  int mp = 0;                    // translation rows of the task
  Alpha1 alpha1 = Alpha1::resolved;
};

// What carries over from one sample to the next (the Python AFRBCState).
struct AFRBCState {
  double t = 0.0;   // the time of the sample the filters last saw (NaN before the first)
  Mat theta;        // Θ̂, (rows, n)
  Vec coefficients;  // low-passed β/η per region (NaN: not yet seen inside)
  double k_p = 0.0;
  Vec k_x;          // per internal task region
  VecJ alpha1, alpha1_dot;
  Mat side;         // (r, n) each region's push direction at the last sample
  VecJ q_hat, v_hat, d_hat;  // the measurement filter, at the time of its last measurement
  // The accelerations the model expected from the last delay + 1 torques sent, oldest first:
  // (delay + 1, n). Row 0 moves the filter to its measurement; the others predict from there
  // to the present.
  Mat a_hat;
};

// What one sample decided about the next state (AFRBCUpdate): the state's other members, and
// the adaptation rate dΘ̂/dt.
struct AFRBCUpdate {
  AFRBCState next;  // its theta is unused
  bool has_rate = false;
  Mat theta_rate;   // (rows, n)
};

struct AFRBCOutput {
  Vec tau, tau_raw;  // [N·m]: saturated at the limits, and before
  Vec log;           // the channels, in the order of AFRBCLaw::channels()
  AFRBCUpdate update;
};

// ---------------------------------------------------------------- the pieces of the law
// The measurement filter (elregion/controllers/observer.py): q̂, v̂, d̂ after (q, q̇) measured h [s]
// after the last sample, with the model's acceleration â since then.
void measurement_filter(double tau_v, double omega_q, const VecJ& q_hat, const VecJ& v_hat,
                        const VecJ& d_hat, const VecJ& a_hat, const VecIn& q, const VecIn& dq,
                        double h, VecJ& q_out, VecJ& dq_out, VecJ& d_hat_out);

// The present state from the filter's estimate (q, v) at a measurement rows − 1 samples of h [s]
// old: v ← v + h(â_i + d̂), q ← q + h/2 (v_before + v_after) for each row i ≥ 1 of `a_hat`
// (observer.py's predict_present). Row 0 is not used (the filter's own step).
void predict_present(const Mat& a_hat, const VecJ& d_hat, double h, VecJ& q, VecJ& v);

// The fuzzy approximator Θ̂ᵀξ and its update law (43) (afrbc/approximator.py).
struct Approximator {
  bool full = false;      // one basis over every input (else one per joint)
  JointBasis joint;
  FullBasis all;
  VecJ gamma, theta_max;  // Γ_j, |Θ̂| ≤ θ_max per joint
  double leakage = 0.0;   // σ of the σ-modification
  bool bounded = true;
  Eigen::Index rows = 0;
  int n = 0;
  struct Work {
    Mat mu, nu;
    Vec full_xi;
  };
  void basis(const VecIn& q, const VecIn& dq, Work& work, Mat& xi) const;  // ξ (rows, n)
  void estimate(const Mat& theta, const Mat& xi, VecJ& out) const;         // Θ̂ᵀξ per joint
  void rate(const Mat& theta, const Mat& xi, const VecJ& z2, Mat& out) const;  // projected
  void integrate(Mat& theta, const Mat& rate, double dt) const;  // Euler, clipped to the box
};

// K2 and the torque image of a part u of A1, (wI + K2)u (AFRBC._damping, _torque_image).
struct Damping {
  bool matrix = true;
  double bandwidth = 40.0, w_A = 1.0;
  VecJ K2;
  VecJ damp(const MatJ& M, const VecJ& z2) const;
  VecJ image(const MatJ& M, const VecJ& u) const;
  VecJ from_image(const MatJ& M, const VecJ& image) const;
};

// The push, then the pull, fitted so that τ = c0 − (wI + K2)A1 stays within the budget
// (AFRBC._fit_budget). Returns the share of the pull's torque image kept (1: untouched).
double fit_budget(const Damping& d, const MatJ& M, const VecJ& budget, const VecJ& c0,
                  VecJ& push, VecJ& pull);

// τ with its part beyond `statics` scaled (direction kept) into the limits; beyond `fallback`
// (the model's gravity) where the limits cannot hold `statics` but hold `fallback`
// (AFRBC._within_limits). Returns the factor (1: untouched).
double within_limits(VecJ& tau, const VecJ& statics, const VecJ& fallback, const VecJ& limit);

// v0 = J#(ẋ_d − λ_e Δx) (+ the null-space part of q̇_d), J# damped near a singularity
// (AFRBC._resolved_rate).
VecJ resolved_rate(const MatJ& J, const VecIn& dx_d, const VecIn& dq_d, const TaskVec& dx,
                   const PushResult& pushes, double sigma_threshold, double lambda_max,
                   double error_rate, bool redundant, double push_margin, double push_band);

// α1 = v − A1 of (33) for the chosen reading, and s = Δε_xᵀẋ_d.
VecJ virtual_control(Alpha1 mode, const VecJ& A1, const TaskVec& eps_x, const VecIn& dx_d,
                     const VecIn& dq_d, const VecJ& v0, double eps, double& s);

// The share of the task pull kept (afrbc.py's pull_scale) so that its joint-space stiffness,
// gain σ_max(J)² (gain: the pull's task-space gain at Δx = 0, 2 α_x k_p / r² for Ne = 2), is at
// most `limit` × the velocity loop's bandwidth along the pull's stiffest direction v (the top
// right singular vector of J): κ_v = vᵀK2v / vᵀM̂v, κ itself for K2 = κM̂. 1 within it.
double pull_scale(const MatJ& J, bool K2_matrix, double bandwidth, const VecJ& K2, const MatJ& M,
                  double gain, double limit);

// Λ sat(z2/φ) (φ = 0: Λ sgn(z2); φ = inf: 0).
VecJ switching(const VecJ& z2, const VecJ& Lambda, double boundary_layer);

// The boundary layer φ [rad/s] that a loop sampled every h [s] holds (afrbc.py's
// boundary_layer): inside it the switching term is the velocity gain Λ/φ on top of K2, and the
// sampled velocity loop v⁺ = (I − h M̂⁻¹(K2 + Λ/φ))v moves no faster than loop_gain per sample,
//   h (λ_max(M̂⁻¹K2) + λ_max(M̂⁻¹Λ)/φ) = loop_gain  (Weyl: an upper bound of the whole),
// and φ is at least 3 × the velocity noise the filter leaves, velocity_noise √(a_v/(2 − a_v)).
// inf (the term off) where K2 alone fills the loop, at the first sample (h = 0) and for Λ = 0.
double boundary_layer(const MatJ& M, bool K2_matrix, double bandwidth, const VecJ& K2,
                      const VecJ& Lambda, double h, double loop_gain, double velocity_noise,
                      double tau_v);

// ---------------------------------------------------------------- the law
struct AFRBCWork {
  explicit AFRBCWork(const Arm& arm_) : arm(arm_) {}
  Arm arm;
  MatJ J, M, C;
  VecJ G;
  PushResult pushes;
  PullWork pull;
  Approximator::Work basis;
  Mat xi;
  Vec k_x, k_x_keep;
};

class AFRBCLaw {
 public:
  AFRBCLaw(std::shared_ptr<const ArmModel> model, AFRBCSetup setup);

  const AFRBCSetup& setup() const { return s_; }
  const AFRBCGains& gains() const { return g_; }
  const Approximator& approximator() const { return approx_; }
  const PushSpec& push_spec() const { return push_; }
  const std::vector<ChannelSpec>& channels() const { return channels_; }
  int n() const { return n_; }
  const std::shared_ptr<const ArmModel>& model() const { return model_; }

  AFRBCState initial_state() const;
  std::unique_ptr<AFRBCWork> work() const;
  void resize(AFRBCOutput& out) const;
  // Torque (42) and the adaptation rate (43) at a measured state; pure (the state is read only,
  // `work` holds scratch values).
  void compute(AFRBCWork& work, double t, const VecIn& q, const VecIn& dq, const Reference& ref,
               const AFRBCState& state, AFRBCOutput& out) const;
  // The state after the sample `update` came from, dt [s] later (next may be state itself).
  void advance(const AFRBCState& state, const AFRBCUpdate& update, double dt,
               AFRBCState& next) const;

 private:
  void task_terms(AFRBCWork& w, const VecJ& q, const VecJ& dq, const Reference& ref, double h,
                  const AFRBCState& state, TaskVec& dx, TaskVec& eps_x, VecJ& task_term,
                  double& k_p, double& k_p_state, double& pull_potential,
                  double& stiffness_scale) const;
  VecJ push_part(const AFRBCWork& w, const VecJ& q, const Reference& ref) const;
  VecJ feedforward(const AFRBCWork& w, const Reference& ref, const VecJ& alpha1,
                   const VecJ& alpha1_dot) const;
  void write_log(const AFRBCWork& w, const AFRBCState& state, double k_p, double potential,
                 const VecJ& z2, const VecJ& A1, const VecJ& alpha1, double s,
                 double budget_scale, double guard, double phi, double pull_kept,
                 double* out) const;
  double layer(AFRBCWork& w, const VecJ& q, double h) const;

  std::shared_ptr<const ArmModel> model_;
  AFRBCSetup s_;
  AFRBCGains g_;
  PushSpec push_;
  PullSpec pull_;
  Approximator approx_;
  Damping damping_;
  std::vector<ChannelSpec> channels_;
  int n_ = 0;
  bool log_theta_ = false;
};

// The law as the loop runs it: its state kept inside.
class AFRBCRunner : public Law {
 public:
  explicit AFRBCRunner(std::shared_ptr<const AFRBCLaw> law);
  const std::vector<ChannelSpec>& channels() const override { return law_->channels(); }
  std::unique_ptr<Law> fresh() const override;
  void reset() override;
  void compute(double t, const VecIn& q, const VecIn& dq, const Reference& ref, Vec& tau,
               Vec& tau_raw, double* log) override;
  void advance(double dt) override;
  int n() const override { return law_->n(); }
  int m() const override { return law_->model()->m(); }
  bool try_step(bool first, double dt, double t, const VecIn& q, const VecIn& dq,
                const Reference& ref, Vec& tau, Vec& tau_raw, double* log) override;
  const AFRBCState& state() const { return state_; }
  const AFRBCLaw& law() const { return *law_; }

 private:
  std::shared_ptr<const AFRBCLaw> law_;
  std::unique_ptr<AFRBCWork> work_;
  AFRBCState initial_, state_, spare_;  // spare: the candidate state of try_step
  AFRBCOutput out_, spare_out_;
  bool pending_ = false;
};

}  // namespace elregion
