// Joint-space regions and the push Δε_q (27) of the law.
//
// A region has a normalised distance ρ(q) (< 1 inside) and its gradient; its shape is one of
// (elregion.regions): a set q_j = c (JointRegion), a joint limit's band (JointLimitRegion), a set
// q_D = c_D (ValueRegion), or coupled sets on the singularity measure (MeasureRegion, with the
// factors of the sets q_j = c divided out of |det J|). Regions come from Python as public specs.
//
// The push of one region with coefficient c (β external, η internal), f = s(1/ρ² − 1):
//   push = α_s c max(f, 0)^(N−1) ∂f/∂ρ ∂ρ/∂q, capped at push_max (direction kept),
//   P = α_s c max(f, 0)^N / N.
#pragma once

#include "elregion/arm.hpp"
#include "elregion/fuzzy.hpp"

#include <limits>
#include <string>
#include <vector>

namespace elregion {

enum class RegionShape { joint, limit, value, measure };
enum class RegionKind { external, internal, limit };

struct RegionSpec {
  RegionShape shape = RegionShape::joint;
  RegionKind kind = RegionKind::external;
  double radius = 1.0;  // b [rad or m]
  double scale = 1.0;   // s of f = s(1/ρ² − 1): 1, or 1/b² for the paper's unnormalised f
  // joint, limit: the joint and its value (the set's c, or the limit); revolute: wrapped angle;
  // upper: an upper limit.
  int joint = 0;
  double value = 0.0;
  bool revolute = true, upper = false;
  // value: the set's joints D, c_D and which are revolute; measure: the sets q_j = c divided out.
  std::vector<int> joints;
  std::vector<double> values;
  std::vector<bool> revolutes;
  Measure measure = Measure::abs_det;
  double s_b = 1.0;  // measure: ρ = s_c / s_b
  bool interior = false;  // every set it surrounds bounds no workspace (it may be passed through)
  bool inside = false;    // every set it surrounds bounds none, or bounds it from inside
  std::string label;
  void check(int n) const;
};

// ρ(q). J: the task Jacobian at q if at hand (a measure region reads it), else computed.
double region_rho(const RegionSpec& r, Arm& arm, const VecIn& q, const MatJ* J);
// ρ(q) and ∂ρ/∂q (a measure region: from the kinematic Hessian).
double region_distance(const RegionSpec& r, Arm& arm, const VecIn& q, VecJ& grad);

// One region's push factor · ∂ρ/∂q, capped at push_max, and its potential (potentials.region_push).
// Returns false when the region does not push (f ≤ 0).
bool region_push(double rho, const VecJ& grad, double scale, double coefficient, double alpha_s,
                 int N, double push_max, VecJ& push, double& potential);

// How a region's coefficient β/η is tuned (controllers/afrbc/push.py's make_tuner).
enum class Tuner { fixed, external, internal, table_i, table_ii };

struct PushRegion {
  RegionSpec region;
  Tuner tuner = Tuner::fixed;
  double fixed = 1.0;     // the coefficient of a fixed tuner
  // The largest coefficient (any tuner's): the push's stiffness where it starts within what
  // the velocity loop holds (afrbc.cpp's coefficient_cap; inf: none).
  double coefficient_max = std::numeric_limits<double>::infinity();
  bool passable = false;  // its push yields while q_d is inside it (regions.pass_through)
};

struct PushSpec {
  std::vector<PushRegion> regions;
  RuleBase2 tuner_external, tuner_internal, table_i, table_ii;
  double tuner_out_min = 1.0;
  double alpha_s = 2.0, push_max = 6.0, push_margin = 0.05, side_band = 0.01, pass_band = 0.5;
  int N = 2;
  double tuning_lo = 1.0, tuning_span = 0.05, tuning_filter = 0.0;
  bool full_external = false;  // external regions push in the full joint space (apart)
};

// The push of every region at one sample (PushResult).
struct PushResult {
  VecJ push, full;  // full: the external pushes of a redundant arm with external_push = full
  double potential = 0.0;
  Vec rho, coefficients, filtered, weight;  // one per region
  Mat side;  // (r, n) each region's push direction (zero row: none)
  void resize(Eigen::Index r, Eigen::Index n, bool full_external);
};

// Δε_q (27) at (q, q̇) (RegionPushes.__call__): h the time since the last sample [s], filtered
// the coefficients' low-passed values so far (NaN: none), side each region's direction at the
// last sample, q_d the desired posture (passable regions yield while it is inside), J the task
// Jacobian at q.
void region_pushes(const PushSpec& spec, Arm& arm, const VecJ& q, const VecJ& dq, double h,
                   const Vec& filtered, const Mat& side, const VecIn& q_d, const MatJ& J,
                   PushResult& out);

// `motion` without its part that would take the arm further into a region (AFRBC._without_inward).
VecJ without_inward(VecJ motion, const PushResult& pushes, bool band, double push_margin,
                    double push_band);

// A first-order low-pass step last + h/(τ + h)(value − last) (afrbc/state.py's lowpass).
double lowpass(double last, double value, double h, double time_constant);

}  // namespace elregion
