// The spec reader (specs.hpp).
#include "specs.hpp"

#include <boost/json.hpp>

#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

namespace elregion::specs {

namespace {

[[noreturn]] void wrong(const char* what, const char* expected) {
  throw InvalidArgument(std::string(what) + ": " + expected);
}

}  // namespace

const json::object& object(const json::value& v, const char* what) {
  if (!v.is_object()) wrong(what, "a mapping of names to values");
  return v.get_object();
}

const json::array& array(const json::value& v, const char* what) {
  if (!v.is_array()) wrong(what, "a list");
  return v.get_array();
}

const json::value& item(const json::value& d, const char* key, const char* what) {
  const json::object& o = object(d, what);
  const auto it = o.find(key);
  if (it == o.end()) throw InvalidArgument(std::string(what) + ": the spec has no '" + key + "'");
  return it->value();
}

double number(const json::value& v, const char* what) {
  if (v.is_double()) return v.get_double();
  if (v.is_int64()) return static_cast<double>(v.get_int64());
  if (v.is_uint64()) return static_cast<double>(v.get_uint64());
  wrong(what, "a number");
}

int integer(const json::value& v, const char* what) {
  if (v.is_int64() && v.get_int64() >= std::numeric_limits<int>::min() &&
      v.get_int64() <= std::numeric_limits<int>::max())
    return static_cast<int>(v.get_int64());
  wrong(what, "an integer (32-bit)");
}

bool boolean(const json::value& v, const char* what) {
  if (!v.is_bool()) wrong(what, "true or false");
  return v.get_bool();
}

std::string text(const json::value& v, const char* what) {
  if (!v.is_string()) wrong(what, "a name");
  return std::string(v.get_string());
}

Vec vector(const json::value& v, const char* what) {
  const json::array& a = array(v, what);
  Vec out(static_cast<Eigen::Index>(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) out[static_cast<Eigen::Index>(i)] = number(a[i], what);
  return out;
}

Mat matrix(const json::value& v, const char* what) {
  const json::array& rows = array(v, what);
  const std::size_t cols = rows.empty() ? 0 : array(rows[0], what).size();
  Mat out(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cols));
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const json::array& row = array(rows[r], what);
    if (row.size() != cols) wrong(what, "rows of one length");
    for (std::size_t c = 0; c < cols; ++c)
      out(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = number(row[c], what);
  }
  return out;
}

void no_other_keys(const json::value& d, const std::set<std::string>& known, const char* what) {
  for (const auto& kv : object(d, what)) {
    const std::string name(kv.key());
    if (!known.count(name))
      throw InvalidArgument(std::string(what) + ": the core has no parameter '" + name + "'");
  }
}

namespace {

// One overload per type a parameter of the X-macro lists has.
void read(const json::value& v, double& out, const char* what) { out = number(v, what); }
void read(const json::value& v, int& out, const char* what) { out = integer(v, what); }
void read(const json::value& v, bool& out, const char* what) { out = boolean(v, what); }
void read(const json::value& v, std::string& out, const char* what) { out = text(v, what); }
void read(const json::value& v, std::optional<double>& out, const char* what) {
  if (v.is_null()) out.reset();
  else out = number(v, what);
}
void read(const json::value& v, std::vector<double>& out, const char* what) {
  if (!v.is_array()) {  // a scalar stands for a one-element list
    out = {number(v, what)};
    return;
  }
  out.clear();
  for (const auto& x : v.get_array()) out.push_back(number(x, what));
}
void read(const json::value& v, std::optional<std::vector<double>>& out, const char* what) {
  if (v.is_null()) {
    out.reset();
    return;
  }
  std::vector<double> x;
  read(v, x, what);
  out = std::move(x);
}
void read(const json::value& v, std::array<double, 2>& out, const char* what) {
  std::vector<double> x;
  read(v, x, what);
  if (x.size() != 2) wrong(what, "a pair [lo, hi]");
  out = {x[0], x[1]};
}
void read(const json::value& v, std::optional<std::array<double, 2>>& out, const char* what) {
  if (v.is_null()) {
    out.reset();
    return;
  }
  std::array<double, 2> a{};
  read(v, a, what);
  out = a;
}
void read(const json::value& v, std::vector<int>& out, const char* what) {
  out.clear();
  for (const auto& x : array(v, what)) out.push_back(integer(x, what));
}
void read(const json::value& v, std::vector<bool>& out, const char* what) {
  out.clear();
  for (const auto& x : array(v, what)) out.push_back(boolean(x, what));
}

template <typename T>
void field(const json::value& d, const char* key, T& out, const char* what) {
  const std::string where = std::string(what) + "." + key;
  read(item(d, key, what), out, where.c_str());
}

}  // namespace

#define ELREGION_READ(T, name) field(d, #name, p.name, what);
#define ELREGION_NAME(T, name) #name,
AFRBCParams afrbc_params(const json::value& d) {
  const char* what = "afrbc";
  AFRBCParams p;
  ELREGION_AFRBC_PARAMS(ELREGION_READ)
  no_other_keys(d, {ELREGION_AFRBC_PARAMS(ELREGION_NAME)}, what);
  return p;
}
RegionParams region_params(const json::value& d) {
  const char* what = "regions";
  RegionParams p;
  ELREGION_REGION_PARAMS(ELREGION_READ)
  no_other_keys(d, {ELREGION_REGION_PARAMS(ELREGION_NAME)}, what);
  return p;
}
TaskSpaceParams task_params(const json::value& d) {
  const char* what = "task_space";
  TaskSpaceParams p;
  ELREGION_TASK_PARAMS(ELREGION_READ)
  no_other_keys(d, {ELREGION_TASK_PARAMS(ELREGION_NAME)}, what);
  return p;
}
ServoParams servo_params(const json::value& d) {
  const char* what = "servo";
  ServoParams p;
  ELREGION_SERVO_PARAMS(ELREGION_READ)
  no_other_keys(d, {ELREGION_SERVO_PARAMS(ELREGION_NAME)}, what);
  return p;
}
#undef ELREGION_READ
#undef ELREGION_NAME

#define ELREGION_READ_D(name) field(d, #name, p.name, what);
#define ELREGION_NAME_D(name) #name,
DLSParams dls_params(const json::value& d) {
  const char* what = "dls";
  DLSParams p;
  ELREGION_DLS_PARAMS(ELREGION_READ_D)
  no_other_keys(d, {ELREGION_DLS_PARAMS(ELREGION_NAME_D)}, what);
  return p;
}
TransposeParams transpose_params(const json::value& d) {
  const char* what = "transpose";
  TransposeParams p;
  ELREGION_TRANSPOSE_PARAMS(ELREGION_READ_D)
  no_other_keys(d, {ELREGION_TRANSPOSE_PARAMS(ELREGION_NAME_D)}, what);
  return p;
}
#undef ELREGION_READ_D
#undef ELREGION_NAME_D

FuzzyInput fuzzy_input(const json::value& d) {
  const char* what = "fuzzy variable";
  FuzzyInput in;
  const std::string kind = text(item(d, "kind", what), "fuzzy variable.kind");
  require(kind == "triangular" || kind == "gaussian",
          "a fuzzy variable's kind: triangular or gaussian");
  in.gaussian = kind == "gaussian";
  std::array<double, 2> universe{};
  read(item(d, "universe", what), universe, "fuzzy variable.universe");
  in.lo = universe[0];
  in.hi = universe[1];
  read(item(d, "centres", what), in.centres, "fuzzy variable.centres");
  if (in.gaussian) read(item(d, "sigmas", what), in.sigmas, "fuzzy variable.sigmas");
  in.check();
  return in;
}

RuleBase2 rule_base(const json::value& d) {
  const char* what = "rule base";
  RuleBase2 rb;
  const json::array& inputs = array(item(d, "inputs", what), "rule base.inputs");
  require(inputs.size() == 2, "the core's rule bases take two inputs");
  rb.x1 = fuzzy_input(inputs[0]);
  rb.x2 = fuzzy_input(inputs[1]);
  rb.rows = matrix(item(d, "values", what), "rule base.values");
  const std::string inference = text(item(d, "inference", what), "rule base.inference");
  require(inference == "product" || inference == "min", "inference: product or min");
  rb.product = inference == "product";
  rb.check();
  return rb;
}

RegionSpec region_spec(const json::value& d) {
  RegionSpec r;
  const char* what = "region";
  const std::string shape = text(item(d, "shape", what), "region.shape");
  if (shape == "joint") r.shape = RegionShape::joint;
  else if (shape == "limit") r.shape = RegionShape::limit;
  else if (shape == "value") r.shape = RegionShape::value;
  else if (shape == "measure") r.shape = RegionShape::measure;
  else throw InvalidArgument("region shape '" + shape + "': joint, limit, value or measure");
  const std::string kind = text(item(d, "kind", what), "region.kind");
  if (kind == "external") r.kind = RegionKind::external;
  else if (kind == "internal") r.kind = RegionKind::internal;
  else if (kind == "limit") r.kind = RegionKind::limit;
  else throw InvalidArgument("region kind '" + kind + "': external, internal or limit");
  field(d, "radius", r.radius, what);
  field(d, "scale", r.scale, what);
  field(d, "interior", r.interior, what);
  r.inside = r.interior;  // a spec written before "inside" was (its pass_through is "interior")
  if (object(d, what).contains("inside")) field(d, "inside", r.inside, what);
  field(d, "label", r.label, what);
  if (r.shape == RegionShape::joint || r.shape == RegionShape::limit) {
    field(d, "joint", r.joint, what);
    field(d, "value", r.value, what);
    if (r.shape == RegionShape::joint) field(d, "revolute", r.revolute, what);
    else field(d, "upper", r.upper, what);
  } else if (r.shape == RegionShape::value) {
    field(d, "joints", r.joints, what);
    field(d, "values", r.values, what);
    field(d, "revolutes", r.revolutes, what);
  } else {
    r.measure = measure_from_name(text(item(d, "measure", what), "region.measure"));
    field(d, "s_b", r.s_b, what);
    field(d, "joints", r.joints, what);
    field(d, "values", r.values, what);
  }
  return r;
}

TaskRegionSpec task_region_spec(const json::value& d) {
  TaskRegionSpec r;
  const char* what = "task region";
  r.center = vector(item(d, "center", what), "task region.center");
  field(d, "a", r.a, what);
  field(d, "a_r", r.a_r, what);
  field(d, "c", r.c, what);
  field(d, "Ni", r.Ni, what);
  return r;
}

AFRBCSetup afrbc_setup(const json::value& d, int n) {
  const char* what = "AFRBC setup";
  AFRBCSetup s;
  s.afrbc = afrbc_params(item(d, "afrbc", what));
  s.regions = region_params(item(d, "regions", what));
  s.task = task_params(item(d, "task_space", what));
  for (const auto& r : array(item(d, "push_regions", what), "AFRBC setup.push_regions"))
    s.push_regions.push_back(region_spec(r));
  for (const auto& r : array(item(d, "task_regions", what), "AFRBC setup.task_regions"))
    s.task_regions.push_back(task_region_spec(r));
  s.torque_limit = vector(item(d, "torque_limit", what), "AFRBC setup.torque_limit");
  const json::value& qr = item(d, "q_range", what);
  if (!qr.is_null()) {
    s.q_range = matrix(qr, "AFRBC setup.q_range");
    require(s.q_range->rows() == n && s.q_range->cols() == 2, "q_range must be (n, 2)");
  }
  s.kp_system = rule_base(item(d, "kp_system", what));
  s.kx_system = rule_base(item(d, "kx_system", what));
  s.table_i = rule_base(item(d, "table_i", what));
  s.table_ii = rule_base(item(d, "table_ii", what));
  s.tuner_external = rule_base(item(d, "tuner_external", what));
  s.tuner_internal = rule_base(item(d, "tuner_internal", what));
  s.tuner_out_min = number(item(d, "tuner_out_min", what), "AFRBC setup.tuner_out_min");
  no_other_keys(d, {"afrbc", "regions", "task_space", "push_regions", "task_regions",
                    "torque_limit", "q_range", "kp_system", "kx_system", "table_i", "table_ii",
                    "tuner_external", "tuner_internal", "tuner_out_min"},
                what);
  return s;
}

std::shared_ptr<const ArmModel> arm_model(const json::value& d) {
  const char* what = "arm";
  ArmInfo info;
  info.selection = matrix(item(d, "selection", what), "arm.selection");
  field(d, "pose", info.pose, what);
  field(d, "position_rows", info.position_rows, what);
  field(d, "reach", info.reach, what);
  field(d, "length", info.length, what);
  info.q_home = vector(item(d, "q_home", what), "arm.q_home");
  info.sample_lower = vector(item(d, "sample_lower", what), "arm.sample_lower");
  info.sample_upper = vector(item(d, "sample_upper", what), "arm.sample_upper");
  const int frame = integer(item(d, "frame", what), "arm.frame");
  no_other_keys(d, {"model", "frame", "selection", "pose", "position_rows", "reach", "length",
                    "q_home", "sample_lower", "sample_upper"},
                what);
  return std::make_shared<const ArmModel>(text(item(d, "model", what), "arm.model"), frame,
                                          std::move(info));
}

std::unique_ptr<Law> make_law(std::shared_ptr<const ArmModel> model,
                                            const json::value& d) {
  require(model != nullptr, "a controller needs a model");
  const char* what = "controller";
  const std::string kind = text(item(d, "kind", what), "controller.kind");
  const int n = model->n();
  auto limit = [&] { return vector(item(d, "torque_limit", what), "controller.torque_limit"); };
  if (kind == "afrbc" || kind == "region") {
    no_other_keys(d, {"kind", "setup"}, what);
    auto law = std::make_shared<const AFRBCLaw>(model, afrbc_setup(item(d, "setup", what), n));
    return std::make_unique<AFRBCRunner>(std::move(law));
  }
  if (kind == "dls" || kind == "pinv") {
    no_other_keys(d, {"kind", "params", "torque_limit"}, what);
    return std::make_unique<InverseJacobianLaw>(
        model, dls_params(item(d, "params", what)), kind == "dls", limit());
  }
  if (kind == "transpose") {
    no_other_keys(d, {"kind", "params", "torque_limit"}, what);
    return std::make_unique<TransposeLaw>(model, transpose_params(item(d, "params", what)),
                                                 limit());
  }
  if (kind == "servo") {
    no_other_keys(d, {"kind", "params", "velocity_limit", "torque_limit"}, what);
    return std::make_unique<ServoLaw>(
        model, servo_params(item(d, "params", what)),
        vector(item(d, "velocity_limit", what), "controller.velocity_limit"), limit());
  }
  throw InvalidArgument("controller kind '" + kind +
                        "': afrbc, region, dls, pinv, transpose or servo (a controller written "
                        "in Python has no compiled law)");
}

SafetySpec safety_spec(const json::value& d, int n) {
  const char* what = "safety";
  SafetySpec s;
  s.torque_limit = vector(item(d, "torque_limit", what), "safety.torque_limit");
  s.torque_rate = vector(item(d, "torque_rate", what), "safety.torque_rate");
  s.velocity_guard = vector(item(d, "velocity_guard", what), "safety.velocity_guard");
  s.brake_damping = vector(item(d, "brake_damping", what), "safety.brake_damping");
  field(d, "hold_periods", s.hold_periods, what);
  field(d, "period", s.period, what);
  field(d, "stuck_samples", s.stuck_samples, what);
  field(d, "stuck_speed", s.stuck_speed, what);
  field(d, "refuse_invalid", s.refuse_invalid, what);
  no_other_keys(d, {"torque_limit", "torque_rate", "velocity_guard", "brake_damping",
                    "hold_periods", "period", "stuck_samples", "stuck_speed", "refuse_invalid"},
                what);
  s.check(n);
  return s;
}

IKParams ik_params(const json::value& d) {
  const char* what = "IK settings";
  IKParams p;
  field(d, "tolerance", p.tolerance, what);
  field(d, "iterations", p.iterations, what);
  field(d, "first_iterations", p.first_iterations, what);
  field(d, "max_step", p.max_step, what);
  field(d, "damping", p.damping, what);
  field(d, "band", p.band, what);
  field(d, "feedback", p.feedback, what);
  field(d, "feedback_speed", p.feedback_speed, what);
  field(d, "posture_gain", p.posture_gain, what);
  field(d, "posture_speed", p.posture_speed, what);
  no_other_keys(d, {"tolerance", "iterations", "first_iterations", "max_step", "damping", "band",
                    "feedback", "feedback_speed", "posture_gain", "posture_speed"},
                what);
  return p;
}

std::shared_ptr<const Trajectory> trajectory(const json::value& d) {
  if (d.is_null()) return nullptr;
  const char* what = "trajectory";
  const std::string kind = text(item(d, "kind", what), "trajectory.kind");
  if (kind == "sinusoid") {
    no_other_keys(d, {"kind", "center", "amplitude", "omega", "phase"}, what);
    return std::make_shared<const SinusoidTrajectory>(
        vector(item(d, "center", what), "trajectory.center"),
        vector(item(d, "amplitude", what), "trajectory.amplitude"),
        vector(item(d, "omega", what), "trajectory.omega"),
        vector(item(d, "phase", what), "trajectory.phase"));
  }
  if (kind == "hermite") {
    no_other_keys(d, {"kind", "t", "q", "dq", "ddq"}, what);
    auto rows = [&](const char* key) { return RowMat(matrix(item(d, key, what), key)); };
    return std::make_shared<const HermiteTrajectory>(vector(item(d, "t", what), "trajectory.t"),
                                                     rows("q"), rows("dq"), rows("ddq"));
  }
  throw InvalidArgument("trajectory kind '" + kind + "': sinusoid or hermite");
}

}  // namespace elregion::specs
