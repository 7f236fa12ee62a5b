// elregion._core: the bindings of the compiled core (see elregion/core.py for how Python uses it).
#include "common.hpp"
#include "elregion/controller_file.hpp"
#include "elregion/loop.hpp"
#include "elregion/controller.hpp"

#include <nanobind/stl/pair.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/unique_ptr.h>

#include <chrono>
#include <mutex>
#include <utility>

namespace nb = nanobind;
using namespace nb::literals;
using namespace elregion;
using elregion::py::PythonRaised;
using elregion::py::log_dict;
using elregion::py::reference_tuple;
using elregion::py::to_spec;
namespace specs = elregion::specs;

namespace {

// Runs f (which calls into Python) with the GIL held: a Python exception is restored in Python's
// error indicator and unwinds the C++ loop as PythonRaised; a failed conversion is a TypeError
// (`wrong_type`) unless an exception raised inside it (a Ctrl-C while numpy copied an array)
// is pending, which is then the error; and an exception left pending by a conversion that
// succeeded (the signal handler ran inside it) is raised now, not as a SystemError at the next
// call into Python.
template <typename F>
void call_python(F&& f, const char* wrong_type) {
  nb::gil_scoped_acquire gil;
  try {
    f();
  } catch (nb::python_error& e) {
    e.restore();
    throw PythonRaised{};
  } catch (const nb::cast_error&) {
    if (PyErr_Occurred() == nullptr) PyErr_SetString(PyExc_TypeError, wrong_type);
    throw PythonRaised{};
  }
  if (PyErr_Occurred() != nullptr) throw PythonRaised{};
}

// A controller written in Python joins the loop through this trampoline: `adapter` is
// elregion.controllers.adapter.LoopAdapter (the Python contract: initial_state, compute, advance,
// the log flattened by its channels). Every call takes the GIL.
class PythonLaw : public Law {
 public:
  PythonLaw(nb::object adapter, std::vector<ChannelSpec> channels, int n, int m)
      : adapter_(std::move(adapter)), channels_(std::move(channels)), n_(n), m_(m),
        columns_(channel_columns(channels_)) {
    require(n >= 1 && n <= kMaxJoints && m >= 1 && m <= 6,
            "a Python controller needs 1 to " + std::to_string(kMaxJoints) +
                " joints and 1 to 6 task coordinates");
  }
  const std::vector<ChannelSpec>& channels() const override { return channels_; }
  int n() const override { return n_; }
  int m() const override { return m_; }
  std::unique_ptr<Law> fresh() const override {
    nb::gil_scoped_acquire gil;
    return std::make_unique<PythonLaw>(adapter_.attr("fresh")(), channels_, n_, m_);
  }
  void reset() override { call([&] { adapter_.attr("reset")(); }); }
  void compute(double t, const VecIn& q, const VecIn& dq, const Reference& r, Vec& tau,
               Vec& tau_raw, double* log) override {
    call([&] {
      nb::object out = adapter_.attr("compute")(
          t, Vec(q), Vec(dq), Vec(r.q_d), Vec(r.dq_d), Vec(r.ddq_d), Vec3(r.p_d), Mat3(r.R_d),
          Vec(r.x_d), Vec(r.dx_d), Vec(r.ddx_d));
      unpack(out, "a Python controller's compute must return (tau, tau_raw, log)", tau, tau_raw,
             log);
    });
  }
  void advance(double dt) override { call([&] { adapter_.attr("advance")(dt); }); }
  // The hardware call's step, undone by the adapter when the torque is not finite.
  bool try_step(bool first, double dt, double t, const VecIn& q, const VecIn& dq,
                const Reference& r, Vec& tau, Vec& tau_raw, double* log) override {
    bool kept = false;
    call([&] {
      nb::object out = adapter_.attr("try_step")(
          first, dt, t, Vec(q), Vec(dq), Vec(r.q_d), Vec(r.dq_d), Vec(r.ddq_d), Vec3(r.p_d),
          Mat3(r.R_d), Vec(r.x_d), Vec(r.dx_d), Vec(r.ddx_d));
      if (out.is_none()) return;
      unpack(out, "a Python controller's step must return (tau, tau_raw, log)", tau, tau_raw,
             log);
      kept = true;
    });
    return kept;
  }
  ~PythonLaw() override {
    nb::gil_scoped_acquire gil;
    adapter_.reset();
  }

 private:
  template <typename F>
  void call(F&& f) {
    call_python(std::forward<F>(f), "a Python controller returned values of the wrong type");
  }
  // (tau, tau_raw, log) from the adapter's result, checked for n joints and the log's columns.
  void unpack(const nb::object& out, const char* shape, Vec& tau, Vec& tau_raw, double* log) {
    nb::tuple res = nb::cast<nb::tuple>(out);
    require(res.size() == 3, shape);
    tau = nb::cast<Vec>(res[0]);
    tau_raw = nb::cast<Vec>(res[1]);
    const Vec flat = nb::cast<Vec>(res[2]);
    require(tau.size() == n_ && tau_raw.size() == n_ && flat.size() == columns_,
            "a Python controller's output has the wrong size");
    std::copy(flat.data(), flat.data() + flat.size(), log);
  }
  nb::object adapter_;
  std::vector<ChannelSpec> channels_;
  int n_, m_, columns_;
};

// A plant engine written in Python (the MuJoCo plant) joins the loop through this trampoline:
// `plant` has reset(), hold(tau, ext), substep(q, v, held) -> (q, v) and mass_matrix(q).
class PythonEngine : public PlantEngine {
 public:
  PythonEngine(nb::object plant, int nv) : plant_(std::move(plant)), nv_(nv) {
    require(nv >= 1 && nv <= kMaxJoints, "a Python plant needs 1 to " +
                                             std::to_string(kMaxJoints) + " joints");
  }
  int nv() const override { return nv_; }
  std::unique_ptr<PlantEngine> fresh() const override {
    nb::gil_scoped_acquire gil;
    return std::make_unique<PythonEngine>(plant_, nv_);
  }
  void reset() override { call([&] { plant_.attr("reset")(); }); }
  void hold(const Vec& tau, const Vec& ext, Vec& held) override {
    call([&] { held = nb::cast<Vec>(plant_.attr("hold")(tau, ext)); });
    require(held.size() == nv_, "a Python plant's hold returned the wrong size");
  }
  void substep(Vec& q, Vec& v, const Vec& held, double) override {
    call([&] {
      nb::tuple out = nb::cast<nb::tuple>(plant_.attr("substep")(q, v, held));
      require(out.size() == 2, "a Python plant's substep must return (q, v)");
      q = nb::cast<Vec>(out[0]);
      v = nb::cast<Vec>(out[1]);
    });
    require(q.size() == nv_ && v.size() == nv_, "a Python plant's substep returned the wrong "
                                                "size");
  }
  Mat mass_matrix(const Vec& q) override {
    Mat M;
    call([&] { M = nb::cast<Mat>(plant_.attr("mass_matrix")(q)); });
    require(M.rows() == nv_ && M.cols() == nv_, "a Python plant's mass matrix has the wrong "
                                                "shape");
    return M;
  }
  ~PythonEngine() override {
    nb::gil_scoped_acquire gil;
    plant_.reset();
  }

 private:
  template <typename F>
  void call(F&& f) {
    call_python(std::forward<F>(f), "a Python plant returned values of the wrong type");
  }
  nb::object plant_;
  int nv_;
};


Vec checked(const Vec& v, Eigen::Index n, const char* name) {
  require(v.size() == n, std::string(name) + " needs one value per joint");
  return v;
}


using DArray = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
// A rotation (3, 3) in either memory order (pinocchio.SE3.rotation is column-major).
using RArray = nb::ndarray<const double, nb::shape<3, 3>, nb::device::cpu>;
Eigen::Map<const Vec> map(const DArray& a) {
  return Eigen::Map<const Vec>(a.data(), static_cast<Eigen::Index>(a.shape(0)));
}

}  // namespace

namespace {

void bind_arm(nb::module_& m) {
  nb::enum_<Measure>(m, "Measure")
      .value("abs_det", Measure::abs_det)
      .value("sigma_min", Measure::sigma_min)
      .value("manipulability", Measure::manipulability);

  nb::class_<ArmModel>(m, "ArmModel", "a robot's Pinocchio model with its task frame and space")
      .def_static("from_spec", [](const nb::dict& spec) {
        return std::const_pointer_cast<ArmModel>(specs::arm_model(to_spec(spec)));
      }, "spec"_a, "from elregion.core.arm_model_spec(robot)")
      .def_prop_ro("n", &ArmModel::n)
      .def_prop_ro("m", &ArmModel::m)
      .def_prop_ro("joint_names", &ArmModel::joint_names);

  nb::class_<Arm>(m, "Arm", "an ArmModel with its own workspace")
      .def(nb::init<std::shared_ptr<const ArmModel>>(), "model"_a)
      .def_prop_ro("n", &Arm::n)
      .def_prop_ro("m", &Arm::m)
      .def("terms", [](Arm& a, const Vec& q, const Vec& dq) {
        checked(q, a.n(), "q");
        checked(dq, a.n(), "dq");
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
      }, "q"_a, "dq"_a, "p, R, x, J, J̇, M, C, G at (q, dq), as Robot.update")
      .def("jacobian", [](Arm& a, const Vec& q) { return a.jacobian_at(checked(q, a.n(), "q")); },
           "q"_a)
      .def("mass_matrix", [](Arm& a, const Vec& q) {
        return a.mass_matrix(checked(q, a.n(), "q"));
      }, "q"_a)
      .def("gravity", [](Arm& a, const Vec& q) { return Vec(a.gravity(checked(q, a.n(), "q"))); },
           "q"_a)
      .def("forward_dynamics", [](Arm& a, const Vec& q, const Vec& dq, const Vec& tau) {
        return Vec(a.forward_dynamics(checked(q, a.n(), "q"), checked(dq, a.n(), "dq"),
                                      checked(tau, a.n(), "tau")));
      }, "q"_a, "dq"_a, "tau"_a)
      .def("task_error", [](Arm& a, const Vec& q, const Vec3& p_d, const Mat3& R_d) {
        a.kinematics(checked(q, a.n(), "q"));
        return Vec(a.task_error(p_d, R_d));
      }, "q"_a, "p_d"_a, "R_d"_a)
      .def("jacobian_and_hessian", [](Arm& a, const Vec& q) {
        Mat J;
        std::vector<Mat> H;
        a.jacobian_and_hessian(checked(q, a.n(), "q"), J, H);
        RowMat flat(a.m(), a.n() * a.n());  // (m, n, n) row-major: [r, j, k]
        for (Eigen::Index r = 0; r < a.m(); ++r)
          for (Eigen::Index j = 0; j < a.n(); ++j)
            for (Eigen::Index k = 0; k < a.n(); ++k)
              flat(r, j * a.n() + k) = H[static_cast<std::size_t>(k)](r, j);
        return nb::make_tuple(J, flat);
      }, "q"_a, "J (m, n) and H flattened to (m, n·n), H[r, j, k] = ∂J[r, j]/∂q_k")
      .def("measure_and_gradient", [](Arm& a, const std::string& kind, const Vec& q) {
        Vec grad;
        const double s = a.measure_and_gradient(measure_from_name(kind), checked(q, a.n(), "q"),
                                                grad);
        return nb::make_tuple(s, grad);
      }, "kind"_a, "q"_a)
      .def("measure", [](Arm& a, const std::string& kind, const Vec& q) {
        return measure_of(measure_from_name(kind), a.jacobian_at(checked(q, a.n(), "q")));
      }, "kind"_a, "q"_a, "s(q) of the measure `kind`")
      .def("time_pinocchio", [](Arm& a, const Vec& q, const Vec& dq, int repeats) {
        require(repeats >= 1 && repeats <= 100000000, "repeats: 1 to 1e8");
        checked(q, a.n(), "q");
        checked(dq, a.n(), "dq");
        nb::gil_scoped_release release;
        return a.time_pinocchio(q, dq, repeats);
      }, "q"_a, "dq"_a, "repeats"_a)
      .def("reference", [](Arm& a, const RowMat& q_d, const RowMat& dq_d, const RowMat& ddq_d) {
        const Eigen::Index k = q_d.rows(), n = a.n(), mm = a.m();
        require(q_d.cols() == n && dq_d.rows() == k && dq_d.cols() == n && ddq_d.rows() == k &&
                    ddq_d.cols() == n, "q_d, dq_d, ddq_d: (k, n) each");
        RowMat p_d(k, 3), R_d(k, 9), x_d(k, mm), dx_d(k, mm), ddx_d(k, mm);
        {
          nb::gil_scoped_release release;
          ReferenceSample s;
          for (Eigen::Index i = 0; i < k; ++i) {  // trajectories.sample_reference
            reference_of(a, q_d.row(i).transpose(), dq_d.row(i).transpose(),
                         ddq_d.row(i).transpose(), s);
            p_d.row(i) = s.p_d.transpose();
            for (int r = 0; r < 3; ++r)
              for (int c = 0; c < 3; ++c) R_d(i, 3 * r + c) = s.R_d(r, c);
            x_d.row(i) = s.x_d.transpose();
            dx_d.row(i) = s.dx_d.transpose();
            ddx_d.row(i) = s.ddx_d.transpose();
          }
        }
        nb::dict d;
        d["p_d"] = std::move(p_d);
        d["R_d"] = std::move(R_d);
        d["x_d"] = std::move(x_d);
        d["dx_d"] = std::move(dx_d);
        d["ddx_d"] = std::move(ddx_d);
        return d;
      }, "q_d"_a, "dq_d"_a, "ddq_d"_a, "the task-space reference of sampled joint references");

}

void bind_plant(nb::module_& m) {
  nb::class_<PlantEngine>(m, "PlantEngine", "a plant's integrator (the loop's interface)")
      .def_prop_ro("nv", &PlantEngine::nv);
  nb::class_<PinocchioEngine, PlantEngine>(m, "PinocchioEngine")
      .def(nb::init<std::shared_ptr<const ArmModel>, Vec, Vec, double>(), "model"_a,
           "viscous"_a, "coulomb"_a, "coulomb_speed"_a)
      .def("acceleration", [](PinocchioEngine& e, const Vec& q, const Vec& v, const Vec& tau) {
        return Vec(e.acceleration(checked(q, e.nv(), "q"), checked(v, e.nv(), "v"),
                                  checked(tau, e.nv(), "tau")));
      }, "q"_a, "v"_a, "tau"_a)
      .def("substep", [](PinocchioEngine& e, Vec q, Vec v, const Vec& held, double h) {
        checked(q, e.nv(), "q");
        checked(v, e.nv(), "v");
        checked(held, e.nv(), "held");
        e.substep(q, v, held, h);
        return nb::make_tuple(q, v);
      }, "q"_a, "v"_a, "held"_a, "h"_a, "one classic RK4 step of h [s]")
      .def("mass_matrix", [](PinocchioEngine& e, const Vec& q) {
        return e.mass_matrix(checked(q, e.nv(), "q"));
      }, "q"_a);
  nb::class_<PythonEngine, PlantEngine>(m, "PythonEngine",
                                        "the trampoline of a plant written in Python")
      .def(nb::init<nb::object, int>(), "plant"_a, "nv"_a);

  nb::class_<PlantSpec>(m, "PlantSpec", "what every engine's control period shares")
      .def(nb::init<>())
      .def_rw("dt", &PlantSpec::dt)
      .def_rw("substeps", &PlantSpec::substeps)
      .def_rw("lower", &PlantSpec::lower)
      .def_rw("upper", &PlantSpec::upper)
      .def_rw("joint_limits", &PlantSpec::joint_limits)
      .def_rw("tau_ext", &PlantSpec::tau_ext)
      .def_rw("has_window", &PlantSpec::has_window)
      .def_rw("window_start", &PlantSpec::window_start)
      .def_rw("window_end", &PlantSpec::window_end)
      .def_rw("runaway", &PlantSpec::runaway);
  m.def("joint_stop", [](PlantEngine& engine, const PlantSpec& spec, Vec q, Vec v) {
    check_plant_spec(spec, engine.nv());
    checked(q, engine.nv(), "q");
    checked(v, engine.nv(), "v");
    try {
      joint_stop(engine, spec, q, v);
    } catch (const PythonRaised&) {
      throw nb::python_error();
    }
    return nb::make_tuple(q, v);
  }, "engine"_a, "spec"_a, "q"_a, "v"_a, "the inelastic stop at the plant's limits: (q, v)");
  m.def("plant_period", [](PlantEngine& engine, const PlantSpec& spec, double t, Vec q, Vec v,
                           const Vec& tau) {
    const Eigen::Index n = engine.nv();
    check_plant_spec(spec, n);
    checked(q, n, "q");
    checked(v, n, "v");
    checked(tau, n, "tau");
    Vec excess(n);
    try {
      plant_period(engine, spec, t, q, v, tau, excess);
    } catch (const PythonRaised&) {
      throw nb::python_error();
    }
    return nb::make_tuple(q, v, excess);
  }, "engine"_a, "spec"_a, "t"_a, "q"_a, "v"_a, "tau"_a,
     "one control period: (q, v, how far each joint went past a limit)");

}

void bind_controller(nb::module_& m) {
  nb::class_<Law>(m, "Law", "a controller of the loop (the core's or Python's)")
      .def_prop_ro("channels", [](const Law& c) {
        return py::channel_list(c.channels());
      })
      .def_prop_ro("n", &Law::n)
      .def_prop_ro("m", &Law::m)
      .def("fresh", [](const Law& c) { return std::shared_ptr<Law>(c.fresh()); },
           "an independent copy in its initial state")
      .def("evaluate", [](Law& c, double t, const Vec& q, const Vec& dq,
                          const nb::tuple& ref) {
        const Eigen::Index n = c.n();
        checked(q, n, "q");
        checked(dq, n, "dq");
        const ReferenceSample r = reference_tuple(ref, n, c.m());
        Vec tau(n), tau_raw(n), log(std::max(channel_columns(c.channels()), 1));
        try {
          c.compute(t, q, dq, r.view(), tau, tau_raw, log.data());
        } catch (const PythonRaised&) {
          throw nb::python_error();
        }
        return nb::make_tuple(tau, tau_raw, Vec(log.head(channel_columns(c.channels()))));
      }, "t"_a, "q"_a, "dq"_a, "ref"_a,
         "(tau, tau_raw, channels) of one sample (a stateless controller's pure compute)")
      .def("time_compute", [](Law& c, double t, const Vec& q, const Vec& dq,
                              const nb::tuple& ref, int repeats) {
        require(repeats >= 1 && repeats <= 100000000, "repeats: 1 to 1e8");
        const Eigen::Index n = c.n();
        checked(q, n, "q");
        checked(dq, n, "dq");
        const ReferenceSample r = reference_tuple(ref, n, c.m());
        Vec tau(n), tau_raw(n), log(std::max(channel_columns(c.channels()), 1));
        nb::gil_scoped_release release;
        const auto start = std::chrono::steady_clock::now();
        for (int i = 0; i < repeats; ++i) c.compute(t, q, dq, r.view(), tau, tau_raw, log.data());
        const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
        return took.count() / repeats;
      }, "t"_a, "q"_a, "dq"_a, "ref"_a, "repeats"_a, "seconds per compute call, in C++");
  nb::class_<AFRBCRunner, Law>(m, "AFRBCRunner");
  nb::class_<PythonLaw, Law>(m, "PythonLaw",
                                           "the trampoline of a controller written in Python")
      .def("__init__", [](PythonLaw* self, nb::object adapter, const nb::list& channels,
                          int n, int m) {
        std::vector<ChannelSpec> specs;
        long long columns = 0;
        for (nb::handle ch : channels) {
          nb::tuple t = nb::cast<nb::tuple>(ch);
          require(t.size() == 2, "a channel is (name, shape)");
          ChannelSpec s{nb::cast<std::string>(t[0]), {}};
          long long size = 1;
          for (nb::handle d : t[1]) {
            const int dim = nb::cast<int>(d);
            require(dim >= 0 && dim <= 100000, "a channel's dimensions are 0 to 100000");
            size *= dim;
            require(size <= 100000, "a channel has at most 100000 values");
            s.shape.push_back(dim);
          }
          columns += size;
          require(columns <= 100000, "a controller logs at most 100000 values a sample");
          specs.push_back(std::move(s));
        }
        new (self) PythonLaw(std::move(adapter), std::move(specs), n, m);
      }, "adapter"_a, "channels"_a, "n"_a, "m"_a);

}

void bind_stepper(nb::module_& m) {
  nb::class_<Trajectory>(m, "Trajectory", "a joint trajectory of the core");
  nb::class_<SinusoidTrajectory, Trajectory>(m, "SinusoidTrajectory")
      .def(nb::init<Vec, Vec, Vec, Vec>(), "center"_a, "amplitude"_a, "omega"_a, "phase"_a)
      .def("__call__", [](const SinusoidTrajectory& tr, double t) {
        Vec q, dq, ddq;
        tr.joint(t, q, dq, ddq);
        return nb::make_tuple(q, dq, ddq);
      }, "t"_a);

  nb::class_<Controller>(m, "Controller", "the hardware call: one control step, the state inside")
      .def("__init__", [](Controller* self, const Law& law, std::shared_ptr<const ArmModel> model,
                          const nb::dict& safety) {
        require(model != nullptr, "a controller needs a model");
        new (self) Controller(law, model, specs::safety_spec(to_spec(safety), model->n()));
      }, "law"_a, "model"_a, "safety"_a)
      .def_static("from_file", &Controller::from_file, "path"_a,
                  "the controller of an exported file (elregion export-controller)")
      .def("missed", [](Controller& s, double t) { return Vec(s.missed(t)); }, "t"_a,
           "the torque [N·m] of a period without a measurement (the watchdog's)")
      .def_prop_ro("mode", [](const Controller& s) { return std::string(mode_name(s.mode())); })
      .def_prop_ro("fault", [](const Controller& s) -> nb::object {
        if (s.fault() == Fault::none) return nb::none();
        return nb::str(fault_name(s.fault()));
      })
      .def("resume", &Controller::resume)
      .def_prop_ro("channels", [](const Controller& s) { return py::channel_list(s.channels()); })
      .def_prop_ro("n", &Controller::n)
      .def_prop_ro("joint_names", &Controller::joint_names)
      .def("set_trajectory", &Controller::set_trajectory, "trajectory"_a.none())
      .def_prop_ro("has_trajectory", &Controller::has_trajectory)
      .def("reset", &Controller::reset)
      .def("step", [](Controller& s, double t, const DArray& q, const DArray& dq) {
        return Vec(s.step(t, map(q), map(dq)));
      }, "t"_a, "q"_a.noconvert(), "dq"_a.noconvert(),
         "the torque [N·m] on the trajectory's reference (float64 arrays only)")
      .def("step_with", [](Controller& s, double t, const DArray& q, const DArray& dq,
                           const nb::tuple& ref) {
        const ReferenceSample r = reference_tuple(ref, s.n(), s.m());
        return Vec(s.step(t, map(q), map(dq), r.view()));
      }, "t"_a, "q"_a.noconvert(), "dq"_a.noconvert(), "ref"_a,
         "the torque [N·m] on a reference given by the caller")
      .def_prop_ro("tau_raw", [](const Controller& s) { return s.tau_raw(); })
      .def_prop_ro("log", [](const Controller& s) { return s.log(); })
      .def("set_ik", &Controller::set_ik, "ik"_a)
      .def_prop_ro("has_ik", &Controller::has_ik)
      .def("step_position", [](Controller& s, double t, const DArray& q, const DArray& dq,
                               const DArray& x, const DArray& dx, const DArray& ddx) {
        require(s.ik() != nullptr, "no IK: set one (set_ik) to stream targets");
        return Vec(s.step_target(t, map(q), map(dq), s.ik()->position_of(map(x)),
                                 Mat3::Identity(), map(dx), map(ddx)));
      }, "t"_a, "q"_a.noconvert(), "dq"_a.noconvert(), "x_d"_a.noconvert(),
         "dx_d"_a.noconvert(), "ddx_d"_a.noconvert(),
         "the torque [N·m] on a streamed position target x_d (m,) with its rates")
      .def("step_pose", [](Controller& s, double t, const DArray& q, const DArray& dq,
                           const DArray& p, const RArray& R, const DArray& twist,
                           const DArray& accel) {
        require(s.ik() != nullptr, "no IK: set one (set_ik) to stream targets");
        require(p.shape(0) == 3 && twist.shape(0) == 6 && accel.shape(0) == 6,
                "a pose target: p (3,), R (3, 3), its twist and acceleration (6,) each");
        Mat3 rot;
        const auto view = R.view();
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) rot(r, c) = view(r, c);
        const Mat& S = s.ik()->model()->info().selection;  // ẋ = S [v; ω]
        const TaskVec dx = S * Eigen::Map<const Eigen::Matrix<double, 6, 1>>(twist.data());
        const TaskVec ddx = S * Eigen::Map<const Eigen::Matrix<double, 6, 1>>(accel.data());
        return Vec(s.step_target(t, map(q), map(dq), Eigen::Map<const Vec3>(p.data()), rot, dx,
                                 ddx));
      }, "t"_a, "q"_a.noconvert(), "dq"_a.noconvert(), "p_d"_a.noconvert(), "R_d"_a.noconvert(),
         "twist"_a.noconvert(), "acceleration"_a.noconvert(),
         "the torque [N·m] on a streamed pose target p_d (3,), R_d (3, 3) with its world-aligned "
         "twist [v; ω] and acceleration (6,) each")
      .def_prop_ro("target_residual", &Controller::target_residual)
      .def_prop_ro("q_d", [](const Controller& s) { return s.reference().q_d; },
                   "q_d of the last call's reference [rad]");

}

// One run of the closed loop (LoopRun) on fresh copies of its parts: a run shares nothing that
// changes with another run, in any thread. A Ctrl-C reaches Python's handler only with the GIL:
// the loop takes it now and then to look, and to show the progress; an exception either raises
// is raised once the chunk stopped.
struct Loop {
  Loop(const Law& controller, const PlantEngine& engine, const Arm& arm, const LoopSpec& spec,
       nb::object progress)
      : ctrl_(controller.fresh()), plant_(engine.fresh()), arm_(arm),
        run_(spec, *ctrl_, *plant_, arm_), progress_(std::move(progress)), steps_(spec.steps) {}

  nb::dict run(LoopSpec spec) {
    std::unique_lock<std::mutex> busy(busy_, std::try_to_lock);
    require(busy.owns_lock(), "this Loop is running in another thread (one run, one thread)");
    spec.interrupted = [this](int k) {
      nb::gil_scoped_acquire acquire;
      if (PyErr_CheckSignals() != 0) return true;
      if (!progress_.is_none()) {
        try {
          progress_(k, steps_);
        } catch (nb::python_error& e) {
          e.restore();
          return true;
        }
      }
      return false;
    };
    LoopLog log;
    try {
      nb::gil_scoped_release release;
      log = run_.run(spec);
    } catch (const PythonRaised&) {
      throw nb::python_error();
    }
    if (log.interrupted) throw nb::python_error();  // what the check raised
    return log_dict(std::move(log));
  }

  std::unique_ptr<Law> ctrl_;
  std::unique_ptr<PlantEngine> plant_;
  Arm arm_;
  LoopRun run_;
  nb::object progress_;
  int steps_;
  std::mutex busy_;
};

void bind_loop(nb::module_& m) {
  nb::class_<LoopSpec>(m, "LoopSpec", "what the closed loop needs besides its three parts")
      .def(nb::init<>())
      .def_rw("steps", &LoopSpec::steps)
      .def_rw("first", &LoopSpec::first)
      .def_rw("delay", &LoopSpec::delay)
      .def_rw("q0", &LoopSpec::q0)
      .def_rw("dq0", &LoopSpec::dq0)
      .def_rw("torque_limit", &LoopSpec::torque_limit)
      .def_rw("plant", &LoopSpec::plant)
      .def_rw("noise_q", &LoopSpec::noise_q)
      .def_rw("noise_dq", &LoopSpec::noise_dq)
      .def_rw("q_d", &LoopSpec::q_d)
      .def_rw("dq_d", &LoopSpec::dq_d)
      .def_rw("ddq_d", &LoopSpec::ddq_d)
      .def_rw("p_d", &LoopSpec::p_d)
      .def_rw("R_d", &LoopSpec::R_d)
      .def_rw("x_d", &LoopSpec::x_d)
      .def_rw("dx_d", &LoopSpec::dx_d)
      .def_rw("ddx_d", &LoopSpec::ddx_d)
      .def_prop_rw("measure", [](const LoopSpec& s) { return std::string(measure_name(s.measure)); },
                   [](LoopSpec& s, const std::string& name) { s.measure = measure_from_name(name); })
      .def_rw("divergence_speed", &LoopSpec::divergence_speed)
      .def_rw("check_every", &LoopSpec::check_every);

  nb::class_<Loop>(m, "Loop", "one run of the closed loop in chunks (LoopRun): each run(spec) "
                   "goes on from where the previous one ended, the GIL released")
      .def(nb::init<const Law&, const PlantEngine&, const Arm&, const LoopSpec&, nb::object>(),
           "controller"_a, "engine"_a, "arm"_a, "spec"_a, "progress"_a = nb::none())
      .def("run", &Loop::run, "spec"_a,
           "the samples spec.first ... spec.first + rows - 1 (rows of spec.q_d); the logs")
      .def_prop_ro("next", [](const Loop& l) { return l.run_.next(); }, "the next sample")
      .def_prop_ro("finished", [](const Loop& l) { return l.run_.finished(); },
                   "whether the run has ended (its last sample, a divergence or a stop)");

  m.def("run",
        [](const Law& controller, const PlantEngine& engine, const Arm& arm,
           const LoopSpec& spec, nb::object progress) {
          require(spec.first == 0 && spec.q_d.rows() == spec.steps + 1,
                  "the loop's arrays need steps + 1 rows (the whole run)");
          Loop loop(controller, engine, arm, spec, std::move(progress));
          return loop.run(spec);
        },
        "controller"_a, "engine"_a, "arm"_a, "spec"_a, "progress"_a = nb::none(),
        "the closed loop of elregion.sim.simulate in one call, the GIL released; the logs");

}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "elregion's compiled core: the arm, the plant, the laws, the closed loop and the "
            "hardware step (see elregion/core.py)";
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const FormatVersionError& e) {
      nb::object cls = nb::module_::import_("elregion.exceptions").attr("ControllerFileError");
      nb::object err = cls(e.what(), nb::none(), e.version);
      PyErr_SetObject(cls.ptr(), err.ptr());
    } catch (const FileError& e) {
      nb::object cls = nb::module_::import_("elregion.exceptions").attr("ControllerFileError");
      nb::object err = cls(e.what());
      PyErr_SetObject(cls.ptr(), err.ptr());
    } catch (const InvalidMeasurement& e) {
      nb::object cls = nb::module_::import_("elregion.exceptions").attr("InvalidMeasurement");
      nb::object value = e.values.size() == 1 && e.field == "t" ? nb::cast(e.values[0])
                                                                : nb::cast(e.values);
      nb::object err = cls(e.field, value, e.expected);
      PyErr_SetObject(cls.ptr(), err.ptr());
    } catch (const InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const PythonRaised&) {
      // the Python exception is already set
    }
  });

  bind_arm(m);
  bind_plant(m);
  bind_controller(m);
  py::bind_controllers(m);
  py::bind_law(m);

  bind_stepper(m);
  py::bind_paths(m);
  bind_loop(m);
  m.attr("PINOCCHIO_VERSION") = pinocchio_version();
  m.attr("MAX_JOINTS") = kMaxJoints;
  m.attr("FUZZY_MAX_SETS") = kFuzzyMaxSets;
  m.attr("FUZZY_MAX_RULES") = kFuzzyMaxRules;
}
