// The adaptive fuzzy-region-based controller in the core: elregion/controllers/afrbc/ (the
// reference), for the configurations elregion/controllers/afrbc/compiled.py accepts.
#pragma once

#include "core.hpp"

#include <string>
#include <vector>

namespace elcore {

// The core's fuzzy systems and bases take at most this many sets per input, and a full basis
// at most this many rules (the Python path has no such limit: compiled.py sends larger ones there).
constexpr int kFuzzyMaxSets = 64;
constexpr Eigen::Index kFuzzyMaxRules = 1000000;

// elregion.fuzzy.rules.RuleBase called with two scalars (RuleBase._scalar2): Sugeno, crisp
// consequents, centre-average defuzzification, over the firing sets only.
struct FuzzyInput {
  bool gaussian = false;
  double lo = 0.0, hi = 1.0;
  std::vector<double> centres, sigmas;  // sigmas: Gaussian sets only
};

struct RuleBase2 {
  FuzzyInput x1, x2;
  Mat rows;  // consequent values, row: set of x1, column: set of x2
  bool product = true;
  double operator()(double a, double b) const;
};

// One joint-space region of the push (elregion.regions): its shape is
//  0  a set q_j = c (JointRegion): joint, value, revolute;
//  1  a joint limit's band (JointLimitRegion): joint, value (the limit), upper;
//  2  a set q_D = c_D (ValueRegion): joints, values, revolutes;
//  3  coupled sets on the singularity measure (MeasureRegion): measure, s_b, and in joints and
//     values the sets q_j = c whose factors are divided out of |det J|.
struct RegionSpec {
  int shape = 0;
  int joint = 0;
  double value = 0.0;
  bool upper = false;
  bool revolute = true;
  std::vector<int> joints;
  std::vector<double> values;
  std::vector<bool> revolutes;
  std::string measure;
  double s_b = 1.0;
  bool external = false;  // an external set's region (it may push in the full joint space)
  double radius = 1.0, scale = 1.0;
  // 0: the fixed coefficient, 1: the external, 2: the internal region tuner, 3: Table I on
  // (q_j − c, q̇_j), 4: Table II on (q_j − c + π, q̇_j) (a set q_j = c)
  int tuner = 0;
  double fixed = 1.0;
  bool passable = false;
};

struct TaskRegionSpec {  // elregion.regions.task.TaskSpaceRegion
  Vec center;
  double a = 0.0, a_r = 1.0, c = 0.0;
  int Ni = 2;
};

struct AFRBCSpec {
  // The law's gains (AFRBC.__init__).
  double w_A = 1.0;
  bool K2_matrix = true;
  double K2_bandwidth = 40.0;
  Vec K2, Lambda, torque_limit, budget;
  double boundary_layer = 0.05;
  bool has_budget = false, guard = false, yield = true;
  double push_band = 0.05, push_margin = 0.05;
  // The regions' push (RegionPushes).
  std::vector<RegionSpec> regions;
  // A redundant arm (n > m): the push and the posture act through the task's null space.
  double null_damping = 0.01, posture_gain = 0.0;
  bool full_external = false;  // external regions push in the full joint space
  double side_band = 0.0, alpha_s = 2.0, push_max = 1e300, pass_band = 0.5;
  int N = 2;
  double tuning_lo = 1.0, tuning_span = 0.05, tuning_filter = 0.0;
  RuleBase2 tuner_external, tuner_internal, table_i, table_ii;
  double tuner_out_min = 1.0;
  // The task pull.
  int mp = 0;  // translation rows (first in the task)
  bool tune_kp = true, tune_kx = true, printed = false;
  double k_p = 10.0, k_x = 10.0, alpha_x = 20.0, radius = 1.0, pull_max = 3.0;
  int Ne = 2;
  RuleBase2 kp_system, kx_system;
  std::vector<TaskRegionSpec> task_regions;
  // α1 (33) and the feedforward (41).
  int alpha1 = 3;  // 0 min_norm, 1 simple, 2 projected, 3 resolved
  double alpha1_eps = 0.1, ff_sigma_threshold = 0.05, ff_lambda_max = 0.05, error_rate = 5.0;
  bool use_nominal = true, alpha_dot_filtered = false;
  double alpha_dot_filter = 0.01;
  // The fuzzy approximator: per joint (JointGaussianBasis), or one basis over every input
  // (FuzzyBasis over q, or q and q̇: `full`, its inputs in `full_inputs`, the first slowest).
  bool fuzzy = true, basis_dq = false, theta_bounded = true, basis_full = false;
  std::vector<FuzzyInput> full_inputs;
  Vec basis_lo, basis_hi, basis_inv_w, dq_centres, gamma, theta_max;
  double leakage = 0.0;  // σ of the σ-modification (0: none)
  Mat basis_centres;  // (n, p)
  double dq_lo = -1.0, dq_hi = 1.0, dq_inv_w = 1.0;
  // The measurement filter (MeasurementFilter) and the prediction it uses.
  double tau_v = 0.0, omega_q = 1e300;
  bool predict = false;
  bool log_theta = true;
};

class AFRBCCore : public ControlCore {
 public:
  AFRBCCore(std::shared_ptr<ArmCore> arm, AFRBCSpec spec);
  int channels() const override { return channels_; }
  void compute(double t, const Vec& q, const Vec& dq, const Reference& ref, Vec& tau_raw,
               double* log) override;
  void advance(double dt) override;
  void reset() override;

 private:
  // The push of every region at one sample (PushResult). A member reused from step to step:
  // with the inline types below a step allocates nothing outside a measure region's gradient.
  struct Pushes {
    VecJ push, full;
    Vec rho, coefficients, filtered, weight;  // one per region
    Mat side;
    double potential = 0.0;
  };
  void pushes(const VecJ& q, const VecJ& dq, double h, const VecIn& q_d, Pushes& out) const;
  // Region.rho at q; J: the task Jacobian at q if known (else computed when needed).
  double region_rho(const RegionSpec& r, const VecIn& q, const MatJ* J) const;
  // Region.distance: ρ and ∂ρ/∂q.
  double region_distance(const RegionSpec& r, const VecJ& q, VecJ& grad) const;
  double measure_distance(const RegionSpec& r, const VecIn& q, VecJ& grad) const;
  VecJ without_inward(VecJ motion, const Pushes& pushes, bool band) const;
  VecJ resolved_rate(const Reference& ref, const TaskVec& dx, const Pushes& pushes) const;
  VecJ damping(const VecJ& z2) const;
  VecJ torque_image(const VecJ& u) const;
  VecJ feedforward(const Reference& ref, const VecJ& alpha1, const VecJ& acc_filtered) const;

  AFRBCSpec p_;
  Eigen::Index n_, m_, r_, ri_, rows_ = 0;
  int channels_ = 0;
  bool dynamics_ = true, redundant_ = false;
  // The state (AFRBCState).
  double t_;
  Mat theta_, side_;
  Vec coef_, k_x_;
  VecJ alpha1_, alpha1_dot_, q_hat_, v_hat_, a_hat_, d_hat_;
  double k_p_;
  // What the last compute decided (AFRBCUpdate).
  double u_t_ = 0.0, u_k_p_ = 0.0;
  bool u_rate_ = false;
  Mat u_theta_rate_, u_side_;
  Vec u_coef_, u_k_x_;
  VecJ u_alpha1_, u_alpha1_dot_, u_q_hat_, u_v_hat_, u_a_hat_, u_d_hat_;
  // Workspaces of a step (sized once): the arm's terms at the filtered state, the pushes, the
  // fuzzy basis, the task regions' gains and gates.
  MatJ J_, M_, C_;
  VecJ G_;
  Pushes pu_;
  Mat mu_, nu_, xi_;
  Vec full_xi_;
  Vec k_x_now_, k_x_keep_;
  std::vector<double> tr_values_, tr_outs_, tr_gates_, tr_levels_;
  std::vector<TaskVec> tr_grads_, tr_dgates_;
};

}  // namespace elcore
