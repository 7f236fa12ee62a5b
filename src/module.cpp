// The Python bindings of elregion._core (see elregion/core.py for what runs where).
#include "afrbc.hpp"
#include "core.hpp"

#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <optional>
#include <utility>

namespace nb = nanobind;
using namespace nb::literals;
using namespace elcore;

namespace {

ModelSpec make_spec(std::vector<std::string> kinds, std::vector<int> parents,
                    std::vector<Mat3> rotations, std::vector<Vec3> translations,
                    std::vector<Vec3> axes, std::vector<double> masses, std::vector<Vec3> levers,
                    std::vector<Mat3> inertias, Vec armature, Vec3 gravity) {
  return ModelSpec{std::move(kinds),   std::move(parents), std::move(rotations),
                   std::move(translations), std::move(axes), std::move(masses),
                   std::move(levers),  std::move(inertias), std::move(armature), gravity};
}

struct RefArrays {  // one sample of the reference, owned (for calls from Python)
  Vec q_d, dq_d, ddq_d;
  Vec3 p_d;
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R_d;
  Vec dx_d, ddx_d;
  Reference view() const {
    return Reference{Eigen::Map<const Vec>(q_d.data(), q_d.size()),
                     Eigen::Map<const Vec>(dq_d.data(), dq_d.size()),
                     Eigen::Map<const Vec>(ddq_d.data(), ddq_d.size()),
                     Eigen::Map<const Vec3>(p_d.data()),
                     Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R_d.data()),
                     Eigen::Map<const Vec>(dx_d.data(), dx_d.size()),
                     Eigen::Map<const Vec>(ddx_d.data(), ddx_d.size())};
  }
};

RefArrays ref_of(const Vec& q_d, const Vec& dq_d, const Vec& ddq_d, const Vec3& p_d,
                 const Mat3& R_d, const Vec& dx_d, const Vec& ddx_d, const ControlCore& c,
                 Eigen::Index n) {
  const Eigen::Index m = const_cast<ControlCore&>(c).arm().m();
  if (q_d.size() != n || dq_d.size() != n || ddq_d.size() != n || dx_d.size() != m ||
      ddx_d.size() != m)
    throw std::invalid_argument("the reference needs n joint and m task values");
  return RefArrays{q_d, dq_d, ddq_d, p_d, R_d, dx_d, ddx_d};
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "elregion's compiled core: plant step, baseline controllers, closed loop "
            "(see elregion/core.py)";

  nb::class_<ModelSpec>(m, "ModelSpec")
      .def(nb::new_(&make_spec), "kinds"_a, "parents"_a, "rotations"_a, "translations"_a,
           "axes"_a, "masses"_a, "levers"_a, "inertias"_a, "armature"_a, "gravity"_a);

  nb::class_<PlantCore>(m, "PlantCore")
      .def(nb::init<const ModelSpec&, const Vec&, const Vec&, double>(), "spec"_a, "viscous"_a,
           "coulomb"_a, "coulomb_speed"_a)
      .def_prop_ro("nv", &PlantCore::nv)
      .def("acceleration",
           [](PlantCore& p, const Vec& q, const Vec& v, const Vec& tau) {
             if (q.size() != p.nv() || v.size() != p.nv() || tau.size() != p.nv())
               throw std::invalid_argument("q, v and tau need one value per joint");
             return p.acceleration(q, v, tau);
           },
           "q"_a, "v"_a, "tau"_a)
      .def("rk4",
           [](PlantCore& p, Vec q, Vec v, const Vec& tau, double h) {
             if (q.size() != p.nv() || v.size() != p.nv() || tau.size() != p.nv())
               throw std::invalid_argument("q, v and tau need one value per joint");
             p.rk4(q, v, tau, h);
             return std::make_pair(std::move(q), std::move(v));
           },
           "q"_a, "v"_a, "tau"_a, "h"_a)
      .def("mass_matrix", &PlantCore::mass_matrix, "q"_a);

  nb::class_<ArmCore>(m, "ArmCore")
      .def(nb::init<const ModelSpec&, int, const Mat3&, const Vec3&, const Mat&, bool>(),
           "spec"_a, "frame_parent"_a, "frame_rotation"_a, "frame_translation"_a,
           "selection"_a, "pose"_a)
      .def_prop_ro("n", &ArmCore::n)
      .def_prop_ro("m", &ArmCore::m)
      .def("terms",
           [](ArmCore& a, const Vec& q, const Vec& dq) {
             if (q.size() != a.n() || dq.size() != a.n())
               throw std::invalid_argument("q and dq need one value per joint");
             a.kinematics_dot(q, dq);
             a.dynamics(q, dq);
             nb::dict d;
             d["p"] = Vec(a.p);
             d["R"] = Mat(a.R);
             d["x"] = Vec(a.coordinates());
             d["J"] = a.J;
             d["dJ"] = a.dJ;
             d["M"] = a.M;
             d["C"] = a.C;
             d["G"] = a.G;
             return d;
           },
           "q"_a, "dq"_a, "p, R, x, J, J̇, M, C, G at (q, dq), as Robot.update")
      .def("time_pinocchio",
           [](ArmCore& a, const Vec& q, const Vec& dq, int repeats) {
             if (q.size() != a.n() || dq.size() != a.n() || repeats < 1)
               throw std::invalid_argument("q, dq: one value per joint; repeats ≥ 1");
             nb::gil_scoped_release release;
             return a.time_pinocchio(q, dq, repeats);
           },
           "q"_a, "dq"_a, "repeats"_a,
           "seconds per pass of a control step's Pinocchio calls, timed in C++")
      .def("reference",
           [](ArmCore& a, const RowMat& q_d, const RowMat& dq_d, const RowMat& ddq_d) {
             const Eigen::Index k = q_d.rows(), n = a.n(), m = a.m();
             if (q_d.cols() != n || dq_d.rows() != k || dq_d.cols() != n ||
                 ddq_d.rows() != k || ddq_d.cols() != n)
               throw std::invalid_argument("q_d, dq_d, ddq_d: (k, n) each");
             RowMat p_d(k, 3), R_d(k, 9), x_d(k, m), dx_d(k, m), ddx_d(k, m);
             {
               nb::gil_scoped_release release;
               for (Eigen::Index i = 0; i < k; ++i) {  // trajectories.sample_reference
                 const Vec q = q_d.row(i).transpose(), dq = dq_d.row(i).transpose();
                 const Vec ddq = ddq_d.row(i).transpose();
                 a.kinematics_dot(q, dq);
                 p_d.row(i) = a.p.transpose();
                 for (int r = 0; r < 3; ++r)
                   for (int c = 0; c < 3; ++c) R_d(i, 3 * r + c) = a.R(r, c);
                 x_d.row(i) = a.coordinates().transpose();
                 dx_d.row(i) = (a.J * dq).transpose();
                 ddx_d.row(i) = (a.J * ddq + a.dJ * dq).transpose();
               }
             }
             nb::dict d;
             d["p_d"] = std::move(p_d);
             d["R_d"] = std::move(R_d);
             d["x_d"] = std::move(x_d);
             d["dx_d"] = std::move(dx_d);
             d["ddx_d"] = std::move(ddx_d);
             return d;
           },
           "q_d"_a, "dq_d"_a, "ddq_d"_a,
           "the task-space reference of sampled joint references, as sample_reference")
      .def("jacobian_and_hessian",
           [](ArmCore& a, const Vec& q) {
             if (q.size() != a.n()) throw std::invalid_argument("q needs one value per joint");
             Mat J;
             std::vector<Mat> H;
             a.jacobian_and_hessian(q, J, H);
             RowMat flat(a.m(), a.n() * a.n());  // (m, n, n) row-major: [r, j, k]
             for (Eigen::Index r = 0; r < a.m(); ++r)
               for (Eigen::Index j = 0; j < a.n(); ++j)
                 for (Eigen::Index k = 0; k < a.n(); ++k)
                   flat(r, j * a.n() + k) = H[static_cast<std::size_t>(k)](r, j);
             return nb::make_tuple(J, flat);
           },
           "q"_a, "J (m, n) and H flattened to (m, n·n), H[r, j, k] = ∂J[r, j]/∂q_k")
      .def("measure_and_gradient",
           [](ArmCore& a, const std::string& kind, const Vec& q) {
             if (q.size() != a.n()) throw std::invalid_argument("q needs one value per joint");
             Vec grad;
             const double s = a.measure_and_gradient(kind, q, grad);
             return nb::make_tuple(s, grad);
           },
           "kind"_a, "q"_a, "s(q) and ∂s/∂q, as SingularityMeasure.value_and_gradient")
      .def("task_error",
           [](ArmCore& a, const Vec& q, const Vec3& p_d, const Mat3& R_d) {
             a.kinematics(q);
             return Vec(a.task_error(p_d, R_d));
           },
           "q"_a, "p_d"_a, "R_d"_a);

  nb::class_<ControlCore>(m, "ControlCore")
      .def_prop_ro("channels", &ControlCore::channels)
      .def("compute",
           [](ControlCore& c, double t, const Vec& q, const Vec& dq, const Vec& q_d,
              const Vec& dq_d, const Vec& ddq_d, const Vec3& p_d, const Mat3& R_d,
              const Vec& dx_d, const Vec& ddx_d) {
             const Eigen::Index n = c.arm().n();
             if (q.size() != n || dq.size() != n)
               throw std::invalid_argument("q and dq need one value per joint");
             const RefArrays r = ref_of(q_d, dq_d, ddq_d, p_d, R_d, dx_d, ddx_d, c, n);
             Vec tau(n), log(std::max(c.channels(), 1));
             c.compute(t, q, dq, r.view(), tau, log.data());
             return std::make_pair(std::move(tau), Vec(log.head(c.channels())));
           },
           "t"_a, "q"_a, "dq"_a, "q_d"_a, "dq_d"_a, "ddq_d"_a, "p_d"_a, "R_d"_a, "dx_d"_a,
           "ddx_d"_a,
           "(tau_raw, channel values) at a measured state and one reference sample; the "
           "controller remembers what the sample decided for advance()")
      .def("advance", &ControlCore::advance, "dt"_a,
           "the state after the last compute(), dt [s] later")
      .def("reset", &ControlCore::reset, "back to the initial state")
      .def("time_compute",
           [](ControlCore& c, double t, const Vec& q, const Vec& dq, const Vec& q_d,
              const Vec& dq_d, const Vec& ddq_d, const Vec3& p_d, const Mat3& R_d,
              const Vec& dx_d, const Vec& ddx_d, int repeats) {
             const Eigen::Index n = c.arm().n();
             if (q.size() != n || dq.size() != n || repeats < 1)
               throw std::invalid_argument("q, dq: one value per joint; repeats ≥ 1");
             const RefArrays r = ref_of(q_d, dq_d, ddq_d, p_d, R_d, dx_d, ddx_d, c, n);
             Vec tau(n), log(std::max(c.channels(), 1));
             nb::gil_scoped_release release;
             const auto start = std::chrono::steady_clock::now();
             for (int i = 0; i < repeats; ++i) c.compute(t, q, dq, r.view(), tau, log.data());
             const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
             return took.count() / repeats;
           },
           "t"_a, "q"_a, "dq"_a, "q_d"_a, "dq_d"_a, "ddq_d"_a, "p_d"_a, "R_d"_a, "dx_d"_a,
           "ddx_d"_a, "repeats"_a,
           "seconds per compute call, inside C++ (no Python call in the timing)");

  nb::class_<InverseJacobianCore, ControlCore>(m, "InverseJacobianCore")
      .def(nb::init<std::shared_ptr<ArmCore>, double, double, double, double, double, double,
                    bool>(),
           "arm"_a, "kp"_a, "kd"_a, "sigma_threshold"_a, "lambda_max"_a, "posture_gain"_a,
           "joint_damping"_a, "damped"_a);
  nb::class_<ServoGains>(m, "ServoGains")
      .def(nb::init<>())
      .def_rw("kx", &ServoGains::kx)
      .def_rw("kv", &ServoGains::kv)
      .def_rw("lower", &ServoGains::lower)
      .def_rw("hard_stop", &ServoGains::hard_stop)
      .def_rw("leaving_multiplier", &ServoGains::leaving_multiplier)
      .def_rw("step_scale", &ServoGains::step_scale)
      .def_rw("posture_gain", &ServoGains::posture_gain)
      .def_rw("velocity_limits", &ServoGains::velocity_limits)
      .def_rw("velocity_limit", &ServoGains::velocity_limit);
  nb::class_<ServoCore, ControlCore>(m, "ServoCore")
      .def(nb::init<std::shared_ptr<ArmCore>, ServoGains>(), "arm"_a, "gains"_a);
  nb::class_<TransposeCore, ControlCore>(m, "TransposeCore")
      .def(nb::init<std::shared_ptr<ArmCore>, double, double, double>(), "arm"_a, "kp"_a,
           "kd"_a, "joint_damping"_a);

  nb::class_<FuzzyInput>(m, "FuzzyInput")
      .def(nb::init<>())
      .def_rw("gaussian", &FuzzyInput::gaussian)
      .def_rw("lo", &FuzzyInput::lo)
      .def_rw("hi", &FuzzyInput::hi)
      .def_rw("centres", &FuzzyInput::centres)
      .def_rw("sigmas", &FuzzyInput::sigmas);
  nb::class_<RuleBase2>(m, "RuleBase2")
      .def(nb::init<>())
      .def_rw("x1", &RuleBase2::x1)
      .def_rw("x2", &RuleBase2::x2)
      .def_rw("rows", &RuleBase2::rows)
      .def_rw("product", &RuleBase2::product)
      .def("__call__", &RuleBase2::operator(), "a"_a, "b"_a);
  nb::class_<RegionSpec>(m, "RegionSpec")
      .def(nb::init<>())
      .def_rw("shape", &RegionSpec::shape)
      .def_rw("joint", &RegionSpec::joint)
      .def_rw("value", &RegionSpec::value)
      .def_rw("upper", &RegionSpec::upper)
      .def_rw("revolute", &RegionSpec::revolute)
      .def_rw("joints", &RegionSpec::joints)
      .def_rw("values", &RegionSpec::values)
      .def_rw("revolutes", &RegionSpec::revolutes)
      .def_rw("measure", &RegionSpec::measure)
      .def_rw("s_b", &RegionSpec::s_b)
      .def_rw("external", &RegionSpec::external)
      .def_rw("radius", &RegionSpec::radius)
      .def_rw("scale", &RegionSpec::scale)
      .def_rw("tuner", &RegionSpec::tuner)
      .def_rw("fixed", &RegionSpec::fixed)
      .def_rw("passable", &RegionSpec::passable);
  nb::class_<TaskRegionSpec>(m, "TaskRegionSpec")
      .def(nb::init<>())
      .def_rw("center", &TaskRegionSpec::center)
      .def_rw("a", &TaskRegionSpec::a)
      .def_rw("a_r", &TaskRegionSpec::a_r)
      .def_rw("c", &TaskRegionSpec::c)
      .def_rw("Ni", &TaskRegionSpec::Ni);
#define RW(name) .def_rw(#name, &AFRBCSpec::name)
  nb::class_<AFRBCSpec>(m, "AFRBCSpec")
      .def(nb::init<>())
      RW(w_A) RW(K2_matrix) RW(K2_bandwidth) RW(K2) RW(Lambda) RW(torque_limit) RW(budget)
      RW(boundary_layer) RW(has_budget) RW(guard) RW(yield) RW(push_band) RW(push_margin)
      RW(regions) RW(null_damping) RW(posture_gain) RW(full_external) RW(side_band) RW(alpha_s) RW(push_max) RW(pass_band) RW(N) RW(tuning_lo)
      RW(tuning_span) RW(tuning_filter) RW(tuner_external) RW(tuner_internal) RW(table_i) RW(table_ii)
      RW(tuner_out_min) RW(mp) RW(tune_kp) RW(tune_kx) RW(printed) RW(k_p) RW(k_x)
      RW(alpha_x) RW(radius) RW(pull_max) RW(Ne) RW(kp_system) RW(kx_system)
      RW(task_regions) RW(alpha1) RW(alpha1_eps) RW(ff_sigma_threshold) RW(ff_lambda_max)
      RW(error_rate) RW(use_nominal) RW(alpha_dot_filtered) RW(alpha_dot_filter) RW(fuzzy)
      RW(basis_dq) RW(theta_bounded) RW(basis_lo) RW(basis_hi) RW(basis_inv_w)
      RW(dq_centres) RW(gamma) RW(theta_max) RW(leakage) RW(basis_full) RW(full_inputs) RW(basis_centres) RW(dq_lo) RW(dq_hi)
      RW(dq_inv_w) RW(tau_v) RW(omega_q) RW(predict) RW(log_theta);
#undef RW
  nb::class_<AFRBCCore, ControlCore>(m, "AFRBCCore")
      .def(nb::init<std::shared_ptr<ArmCore>, AFRBCSpec>(), "arm"_a, "spec"_a);

  m.def("run",
        [](ControlCore& controller, PlantCore& plant, ArmCore& arm, double dt, int steps,
           int substeps, int delay, Vec q0, Vec dq0, Vec torque_limit, Vec controller_limit,
           Vec lower, Vec upper, bool joint_limits, Vec tau_ext,
           std::optional<std::pair<double, double>> window, RowMat noise_q, RowMat noise_dq,
           RowMat q_d, RowMat dq_d, RowMat ddq_d, RowMat p_d, RowMat R_d, RowMat dx_d,
           RowMat ddx_d, std::string measure, double divergence_speed, nb::object progress) {
          if (steps < 0 || substeps < 1 || delay < 0 || !(dt > 0))
            throw std::invalid_argument("steps ≥ 0, substeps ≥ 1, delay ≥ 0, dt > 0");
          const Eigen::Index n = q0.size();
          if (dq0.size() != n || torque_limit.size() != n || controller_limit.size() != n ||
              lower.size() != n || upper.size() != n || tau_ext.size() != n)
            throw std::invalid_argument("every per-joint vector needs n values");
          LoopSpec s;
          s.dt = dt;
          s.steps = steps;
          s.substeps = substeps;
          s.delay = delay;
          s.q0 = std::move(q0);
          s.dq0 = std::move(dq0);
          s.torque_limit = std::move(torque_limit);
          s.controller_limit = std::move(controller_limit);
          s.lower = std::move(lower);
          s.upper = std::move(upper);
          s.joint_limits = joint_limits;
          s.tau_ext = std::move(tau_ext);
          s.has_window = window.has_value();
          if (window) {
            s.window_start = window->first;
            s.window_end = window->second;
          }
          s.noise_q = std::move(noise_q);
          s.noise_dq = std::move(noise_dq);
          s.q_d = std::move(q_d);
          s.dq_d = std::move(dq_d);
          s.ddq_d = std::move(ddq_d);
          s.p_d = std::move(p_d);
          s.R_d = std::move(R_d);
          s.dx_d = std::move(dx_d);
          s.ddx_d = std::move(ddx_d);
          s.measure = std::move(measure);
          s.divergence_speed = divergence_speed;
          LoopLog log;
          {
            // A Ctrl-C reaches Python's handler only with the GIL: take it to look, now and then,
            // and show the progress (progress(k, steps), as the Python loop calls it). An
            // exception either raises is kept and raised once the loop has stopped.
            s.interrupted = [&progress, steps](int k) {
              nb::gil_scoped_acquire acquire;
              if (PyErr_CheckSignals() != 0) return true;
              if (!progress.is_none()) {
                try {
                  progress(k, steps);
                } catch (nb::python_error& e) {
                  e.restore();
                  return true;
                }
              }
              return false;
            };
            nb::gil_scoped_release release;
            log = run_loop(s, controller, plant, arm);
          }
          if (log.interrupted) throw nb::python_error();  // what the check raised
          nb::dict d;
          d["q"] = std::move(log.q);
          d["dq"] = std::move(log.dq);
          d["x"] = std::move(log.x);
          d["p"] = std::move(log.p);
          d["tau"] = std::move(log.tau);
          d["tau_cmd"] = std::move(log.tau_cmd);
          d["gravity"] = std::move(log.gravity);
          d["excess"] = std::move(log.excess);
          d["channels"] = std::move(log.channels);
          d["s"] = std::move(log.s);
          d["rot"] = std::move(log.rot);
          d["diverged"] = log.diverged;
          d["diverged_at"] = log.diverged_at;
          d["last"] = log.last;
          return d;
        },
        "controller"_a, "plant"_a, "arm"_a, "dt"_a, "steps"_a, "substeps"_a, "delay"_a, "q0"_a,
        "dq0"_a, "torque_limit"_a, "controller_limit"_a, "lower"_a, "upper"_a,
        "joint_limits"_a, "tau_ext"_a, "window"_a, "noise_q"_a, "noise_dq"_a, "q_d"_a,
        "dq_d"_a, "ddq_d"_a, "p_d"_a, "R_d"_a, "dx_d"_a, "ddx_d"_a, "measure"_a,
        "divergence_speed"_a, "progress"_a = nb::none(),
        "The closed loop of elregion.sim.simulate, the GIL released; returns the logs");
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("AFRBC_MAX_JOINTS") = kMaxJoints;
  m.attr("FUZZY_MAX_SETS") = kFuzzyMaxSets;
  m.attr("FUZZY_MAX_RULES") = kFuzzyMaxRules;
}
