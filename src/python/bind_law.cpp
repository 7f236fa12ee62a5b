// The bindings of AFRBC's law: the law itself (built from public specs, its derived gains, its
// pure compute and advance on an explicit state) and each of its pieces, so that every piece is
// tested against the Python reference at random inputs (tests/test_law.py).
#include "common.hpp"

#include <nanobind/stl/map.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/tuple.h>

namespace elregion::py {

using namespace nb::literals;

namespace {

VecJ J_(const Vec& v) { return VecJ(v); }
Vec V_(const VecJ& v) { return Vec(v); }

// The law as Python holds it: the law (shared, immutable) and a workspace for calls from Python
// (made with the GIL held, so they never run at once).
struct PyLaw {
  std::shared_ptr<const AFRBCLaw> law;
  std::unique_ptr<AFRBCWork> work;
};


nb::dict gains_dict(const AFRBCGains& g) {
  nb::dict d;
  d["tracking_radius"] = g.tracking_radius;
  d["w_A"] = g.w_A;
  d["K2_matrix"] = g.K2_matrix;
  d["K2_bandwidth"] = g.K2_bandwidth;
  d["K2"] = V_(g.K2);
  d["gamma"] = V_(g.gamma);
  d["Lambda"] = V_(g.Lambda);
  d["theta_max"] = V_(g.theta_max);
  d["budget"] = g.has_budget ? nb::cast(V_(g.budget)) : nb::none();
  d["guard"] = g.guard;
  d["yield"] = g.yield;
  d["redundant"] = g.redundant;
  d["predict"] = g.predict;
  d["use_nominal"] = g.use_nominal;
  d["fuzzy"] = g.fuzzy;
  d["full_external"] = g.full_external;
  d["push_band"] = g.push_band;
  d["position_rows"] = g.mp;
  d["derived_layer"] = g.derived_layer;
  d["switching"] = g.switching;
  d["delay"] = g.delay;
  return d;
}

PushResult push_result_from(const Vec& rho, const Mat& side, const Vec& weight) {
  PushResult p;
  p.rho = rho;
  p.side = side;
  p.weight = weight;
  require(side.rows() == rho.size() && weight.size() == rho.size(),
          "rho, side and weight: one row per region");
  return p;
}

nb::dict pushes_dict(const PushResult& p) {
  nb::dict d;
  d["push"] = V_(p.push);
  d["full"] = p.full.size() ? nb::cast(V_(p.full)) : nb::none();
  d["potential"] = p.potential;
  d["rho"] = p.rho;
  d["coefficients"] = p.coefficients;
  d["filtered"] = p.filtered;
  d["side"] = p.side;
  d["weight"] = p.weight;
  return d;
}

void check_state(const AFRBCLaw& law, const AFRBCState& s) {
  const AFRBCState init = law.initial_state();
  require(s.theta.rows() == init.theta.rows() && s.theta.cols() == init.theta.cols() &&
              s.coefficients.size() == init.coefficients.size() &&
              s.k_x.size() == init.k_x.size() && s.side.rows() == init.side.rows() &&
              s.q_hat.size() == init.q_hat.size() && s.a_hat.rows() == init.a_hat.rows() &&
              s.a_hat.cols() == init.a_hat.cols(),
          "a state of another law");
}

#define STATE_VEC(field) \
  .def_prop_ro(#field, [](const AFRBCState& s) { return Vec(s.field); })
#define STATE_MAT(field) \
  .def_prop_ro(#field, [](const AFRBCState& s) { return Mat(s.field); })

}  // namespace

namespace {

void bind_fuzzy(nb::module_& law) {

  nb::class_<RuleBase2>(law, "RuleBase2")
      .def("__init__", [](RuleBase2* self, const nb::dict& spec) {
        new (self) RuleBase2(specs::rule_base(to_spec(spec)));
      }, "spec"_a, "from RuleBase.spec()")
      .def("__call__", &RuleBase2::operator(), "a"_a, "b"_a)
      .def_prop_ro("rows", [](const RuleBase2& r) { return r.rows; });

  nb::class_<JointBasis>(law, "JointBasis")
      .def_static("make", [](const Mat& q_range, int sets, double sigma, bool with_dq,
                             std::array<double, 2> dq_range, double dq_sigma) {
        return JointBasis::make(q_range, sets, sigma, with_dq, dq_range.data(), dq_sigma);
      }, "q_range"_a, "sets"_a, "sigma"_a, "with_dq"_a, "dq_range"_a, "dq_sigma"_a)
      .def_prop_ro("rows", &JointBasis::rows)
      .def("__call__", [](const JointBasis& b, const Vec& q, const Vec& dq) {
        require(q.size() == b.centres.rows() && dq.size() == q.size(), "q, dq: (n,) each");
        Mat xi, mu, nu;
        b(q, dq, xi, mu, nu);
        return xi;
      }, "q"_a, "dq"_a);

  nb::class_<FullBasis>(law, "FullBasis")
      .def_static("make", [](const Mat& q_range, int sets, double sigma, bool with_dq,
                             std::array<double, 2> dq_range) {
        return FullBasis::make(q_range, sets, sigma, with_dq, dq_range.data());
      }, "q_range"_a, "sets"_a, "sigma"_a, "with_dq"_a, "dq_range"_a)
      .def_prop_ro("rows", &FullBasis::rows)
      .def("__call__", [](const FullBasis& b, const Vec& q, const Vec& dq) {
        const auto inputs = static_cast<Eigen::Index>(b.inputs.size());
        require((inputs == q.size() || inputs == 2 * q.size()) && dq.size() == q.size(),
                "q, dq: (n,) each");
        Vec xi;
        Mat out;
        b(q, dq, xi, out);
        return Vec(out.col(0));
      }, "q"_a, "dq"_a);

}

// The measurement filter, its prediction across a delay, and the gains held to the loop.
void bind_filter_pieces(nb::module_& law) {
  law.def("measurement_filter",
          [](double tau_v, double omega_q, const Vec& q_hat, const Vec& v_hat, const Vec& d_hat,
             const Vec& a_hat, const Vec& q, const Vec& dq, double h) {
            const auto n = q.size();
            require(n <= kMaxJoints && q_hat.size() == n && v_hat.size() == n &&
                        d_hat.size() == n && a_hat.size() == n && dq.size() == n,
                    "every vector of the filter: (n,), n <= 32");
            VecJ qo, dqo, dho;
            measurement_filter(tau_v, omega_q, J_(q_hat), J_(v_hat), J_(d_hat), J_(a_hat), q,
                               dq, h, qo, dqo, dho);
            return nb::make_tuple(V_(qo), V_(dqo), V_(dho));
          },
          "tau_v"_a, "omega_q"_a, "q_hat"_a, "v_hat"_a, "d_hat"_a, "a_hat"_a, "q"_a, "dq"_a,
          "h"_a, "(q̂, v̂, d̂) after the measurement (q, q̇) taken h [s] after the last");
  law.def("predict_present",
          [](const Mat& a_hat, const Vec& d_hat, double h, const Vec& q, const Vec& v) {
            const auto n = q.size();
            require(n <= kMaxJoints && a_hat.cols() == n && a_hat.rows() >= 1 &&
                        d_hat.size() == n && v.size() == n,
                    "a_hat (rows, n); d_hat, q, v (n,), n <= 32");
            VecJ qo = J_(q), vo = J_(v);
            predict_present(a_hat, J_(d_hat), h, qo, vo);
            return nb::make_tuple(V_(qo), V_(vo));
          },
          "a_hat"_a, "d_hat"_a, "h"_a, "q"_a, "v"_a,
          "(q, q̇) now from the filter's estimate at a measurement a_hat.rows − 1 samples old");
  law.def("pull_scale",
          [](const Mat& J, bool K2_matrix, double bandwidth, const Vec& K2, const Mat& M,
             double gain, double limit) {
            const auto n = J.cols();
            require(n >= 1 && n <= kMaxJoints && J.rows() >= 1 && J.rows() <= 6 &&
                        K2.size() == n && M.rows() == n && M.cols() == n,
                    "J (m, n), m <= 6; K2 (n,); M (n, n), n <= 32");
            return pull_scale(MatJ(J), K2_matrix, bandwidth, J_(K2), MatJ(M), gain, limit);
          },
          "J"_a, "K2_matrix"_a, "bandwidth"_a, "K2"_a, "M"_a, "gain"_a, "limit"_a,
          "the share of the task pull kept so that its joint-space stiffness is within the loop's");
  law.def("boundary_layer",
          [](const Mat& M, bool K2_matrix, double bandwidth, const Vec& K2, const Vec& Lambda,
             double h, double loop_gain, double velocity_noise, double tau_v) {
            const auto n = M.rows();
            require(n >= 1 && n <= kMaxJoints && M.cols() == n && K2.size() == n &&
                        Lambda.size() == n,
                    "M (n, n); K2, Lambda (n,), n <= 32");
            return boundary_layer(MatJ(M), K2_matrix, bandwidth, J_(K2), J_(Lambda), h,
                                  loop_gain, velocity_noise, tau_v);
          },
          "M"_a, "K2_matrix"_a, "bandwidth"_a, "K2"_a, "Lambda"_a, "h"_a, "loop_gain"_a,
          "velocity_noise"_a, "tau_v"_a, "φ [rad/s] of Λ sat(z2/φ) that a loop sampled every h holds");
}

// The region pushes and task potentials, the torque budget and guard, the virtual control.
void bind_pieces(nb::module_& law) {
  law.def("region_push",
          [](double rho, const Vec& grad, double scale, double coefficient, double alpha_s,
             int N, double push_max) {
            require(grad.size() <= kMaxJoints, "n <= 32");
            VecJ push = VecJ::Zero(grad.size());
            double potential = 0.0;
            region_push(rho, J_(grad), scale, coefficient, alpha_s, N, push_max, push, potential);
            return nb::make_tuple(V_(push), potential);
          },
          "rho"_a, "grad"_a, "scale"_a, "coefficient"_a, "alpha_s"_a, "N"_a, "push_max"_a);
  law.def("tracking_potential",
          [](const Vec& dx, double radius, double k_p, int N, int Ne, bool printed) {
            require(dx.size() <= 6, "a task of at most 6 coordinates");
            double pot, f_e;
            TaskVec grad;
            tracking_potential(TaskVec(dx), radius, k_p, N, Ne, printed, pot, grad, f_e);
            return nb::make_tuple(pot, Vec(grad), f_e);
          },
          "dx"_a, "radius"_a, "k_p"_a, "N"_a, "Ne"_a, "printed"_a);
  law.def("internal_task_potential",
          [](const Vec& x, const nb::dict& region, double k_x, int N) {
            const TaskRegionSpec r = specs::task_region_spec(to_spec(region));
            require(x.size() <= 6 && r.center.size() == x.size(), "x and the centre: (mp,)");
            double pot, outside;
            TaskVec grad;
            internal_task_potential(TaskVec(x), r, k_x, N, pot, grad, outside);
            return nb::make_tuple(pot, Vec(grad), outside);
          },
          "x"_a, "region"_a, "k_x"_a, "N"_a);
  law.def("without_inward",
          [](const Vec& motion, const Vec& rho, const Mat& side, const Vec& weight, bool band,
             double push_margin, double push_band) {
            require(motion.size() <= kMaxJoints && side.cols() == motion.size(),
                    "motion (n,), side (r, n)");
            const PushResult p = push_result_from(rho, side, weight);
            return V_(without_inward(J_(motion), p, band, push_margin, push_band));
          },
          "motion"_a, "rho"_a, "side"_a, "weight"_a, "band"_a, "push_margin"_a, "push_band"_a);
  law.def("resolved_rate",
          [](const Mat& J, const Vec& dx_d, const Vec& dq_d, const Vec& dx, const Vec& rho,
             const Mat& side, const Vec& weight, double sigma_threshold, double lambda_max,
             double error_rate, bool redundant, double push_margin, double push_band) {
            require(J.rows() <= 6 && J.cols() <= kMaxJoints && dx_d.size() == J.rows() &&
                        dx.size() == J.rows() && dq_d.size() == J.cols() &&
                        side.cols() == J.cols(),
                    "J (m, n), dx_d and dx (m,), dq_d (n,), side (r, n)");
            const PushResult p = push_result_from(rho, side, weight);
            return V_(resolved_rate(MatJ(J), dx_d, dq_d, TaskVec(dx), p, sigma_threshold,
                                    lambda_max, error_rate, redundant, push_margin, push_band));
          },
          "J"_a, "dx_d"_a, "dq_d"_a, "dx"_a, "rho"_a, "side"_a, "weight"_a,
          "sigma_threshold"_a, "lambda_max"_a, "error_rate"_a, "redundant"_a, "push_margin"_a,
          "push_band"_a);
  law.def("fit_budget",
          [](bool matrix, double bandwidth, double w_A, const Vec& K2, const Mat& M,
             const Vec& budget, const Vec& c0, const Vec& push, const Vec& pull) {
            const auto n = c0.size();
            require(n <= kMaxJoints && K2.size() == n && budget.size() == n &&
                        push.size() == n && pull.size() == n && M.rows() == n && M.cols() == n,
                    "every vector (n,), M (n, n)");
            Damping d;
            d.matrix = matrix;
            d.bandwidth = bandwidth;
            d.w_A = w_A;
            d.K2 = J_(K2);
            VecJ pu = J_(push), pl = J_(pull);
            const double share = fit_budget(d, MatJ(M), J_(budget), J_(c0), pu, pl);
            return nb::make_tuple(V_(pu), V_(pl), share);
          },
          "matrix"_a, "bandwidth"_a, "w_A"_a, "K2"_a, "M"_a, "budget"_a, "c0"_a, "push"_a,
          "pull"_a);
  law.def("within_limits",
          [](const Vec& tau, const Vec& statics, const Vec& fallback, const Vec& limit) {
            require(tau.size() <= kMaxJoints && statics.size() == tau.size() &&
                        fallback.size() == tau.size() && limit.size() == tau.size(),
                    "tau, statics, fallback, limit: (n,) each");
            VecJ t = J_(tau);
            const double scale = within_limits(t, J_(statics), J_(fallback), J_(limit));
            return nb::make_tuple(V_(t), scale);
          },
          "tau"_a, "statics"_a, "fallback"_a, "limit"_a);
  law.def("virtual_control",
          [](const std::string& mode, const Vec& A1, const Vec& eps_x, const Vec& dx_d,
             const Vec& dq_d, const Vec& v0, double eps) {
            require(A1.size() <= kMaxJoints && eps_x.size() <= 6 && dx_d.size() == eps_x.size()
                        && dq_d.size() == A1.size() && v0.size() == A1.size(),
                    "A1, dq_d, v0 (n,); eps_x, dx_d (m,)");
            Alpha1 a = Alpha1::resolved;
            if (mode == "min_norm") a = Alpha1::min_norm;
            else if (mode == "simple") a = Alpha1::simple;
            else if (mode == "projected") a = Alpha1::projected;
            else require(mode == "resolved", "mode: min_norm, simple, projected or resolved");
            double s;
            const VecJ alpha1 = virtual_control(a, J_(A1), TaskVec(eps_x), dx_d, dq_d, J_(v0),
                                                eps, s);
            return nb::make_tuple(V_(alpha1), s);
          },
          "mode"_a, "A1"_a, "eps_x"_a, "dx_d"_a, "dq_d"_a, "v0"_a, "eps"_a);
  law.def("switching", [](const Vec& z2, const Vec& Lambda, double phi) {
    require(z2.size() <= kMaxJoints && Lambda.size() == z2.size(), "z2, Lambda: (n,) each");
    return V_(switching(J_(z2), J_(Lambda), phi));
  }, "z2"_a, "Lambda"_a, "boundary_layer"_a);
  law.def("lowpass", &lowpass, "last"_a, "value"_a, "h"_a, "time_constant"_a);
}

void bind_schema(nb::module_& law) {
  law.def("parameter_choices", []() { return parameter_choices(); });
  law.def("parameter_fields", []() {
    nb::dict d;
    nb::list a, r, t;
#define ELREGION_APPEND_A(T, name) a.append(#name);
#define ELREGION_APPEND_R(T, name) r.append(#name);
#define ELREGION_APPEND_T(T, name) t.append(#name);
    ELREGION_AFRBC_PARAMS(ELREGION_APPEND_A)
    ELREGION_REGION_PARAMS(ELREGION_APPEND_R)
    ELREGION_TASK_PARAMS(ELREGION_APPEND_T)
#undef ELREGION_APPEND_A
#undef ELREGION_APPEND_R
#undef ELREGION_APPEND_T
    d["afrbc"] = a;
    d["regions"] = r;
    d["task_space"] = t;
    nb::list dls, tr, sv;
#define ELREGION_APPEND_1(name) dls.append(#name);
#define ELREGION_APPEND_2(name) tr.append(#name);
#define ELREGION_APPEND_3(T, name) sv.append(#name);
    ELREGION_DLS_PARAMS(ELREGION_APPEND_1)
    ELREGION_TRANSPOSE_PARAMS(ELREGION_APPEND_2)
    ELREGION_SERVO_PARAMS(ELREGION_APPEND_3)
#undef ELREGION_APPEND_1
#undef ELREGION_APPEND_2
#undef ELREGION_APPEND_3
    d["dls"] = dls;
    d["transpose"] = tr;
    d["servo"] = sv;
    return d;
  }, "the parameters each of the core's structs has, by section");

}

void bind_state(nb::module_& m) {
  nb::class_<AFRBCState>(m, "AFRBCState", "AFRBC's memory between samples (read only)")
      .def_ro("t", &AFRBCState::t)
      .def_ro("k_p", &AFRBCState::k_p)
      STATE_MAT(theta) STATE_VEC(coefficients) STATE_VEC(k_x) STATE_VEC(alpha1)
      STATE_VEC(alpha1_dot) STATE_MAT(side) STATE_VEC(q_hat) STATE_VEC(v_hat) STATE_MAT(a_hat)
      STATE_VEC(d_hat)
      .def("__copy__", [](const AFRBCState& s) { return s; })
      .def("__deepcopy__", [](const AFRBCState& s, nb::handle) { return s; }, "memo"_a)
      .def("as_dict", [](const AFRBCState& s) {
        nb::dict d;
        d["t"] = s.t;
        d["theta"] = s.theta;
        d["coefficients"] = s.coefficients;
        d["k_p"] = s.k_p;
        d["k_x"] = s.k_x;
        d["alpha1"] = V_(s.alpha1);
        d["alpha1_dot"] = V_(s.alpha1_dot);
        d["side"] = s.side;
        d["q_hat"] = V_(s.q_hat);
        d["v_hat"] = V_(s.v_hat);
        d["a_hat"] = s.a_hat;
        d["d_hat"] = V_(s.d_hat);
        return d;
      }, "every field, as plain values")
      .def("replace", [](const AFRBCState& s, const nb::kwargs& changes) {
        AFRBCState out = s;
        auto mat = [](nb::handle h, const Mat& like, const char* name) {
          Mat v = nb::cast<Mat>(h);
          require(v.rows() == like.rows() && v.cols() == like.cols(),
                  std::string(name) + " keeps its shape");
          return v;
        };
        auto vec = [](nb::handle h, Eigen::Index size, const char* name) {
          Vec v = nb::cast<Vec>(h);
          require(v.size() == size, std::string(name) + " keeps its shape");
          return v;
        };
        for (auto [key, value] : changes) {
          const std::string k = nb::cast<std::string>(key);
          if (k == "t") out.t = nb::cast<double>(value);
          else if (k == "k_p") out.k_p = nb::cast<double>(value);
          else if (k == "theta") out.theta = mat(value, s.theta, "theta");
          else if (k == "side") out.side = mat(value, s.side, "side");
          else if (k == "coefficients")
            out.coefficients = vec(value, s.coefficients.size(), "coefficients");
          else if (k == "k_x") out.k_x = vec(value, s.k_x.size(), "k_x");
          else if (k == "alpha1") out.alpha1 = J_(vec(value, s.alpha1.size(), "alpha1"));
          else if (k == "alpha1_dot")
            out.alpha1_dot = J_(vec(value, s.alpha1_dot.size(), "alpha1_dot"));
          else if (k == "q_hat") out.q_hat = J_(vec(value, s.q_hat.size(), "q_hat"));
          else if (k == "v_hat") out.v_hat = J_(vec(value, s.v_hat.size(), "v_hat"));
          else if (k == "a_hat") out.a_hat = mat(value, s.a_hat, "a_hat");
          else if (k == "d_hat") out.d_hat = J_(vec(value, s.d_hat.size(), "d_hat"));
          else throw InvalidArgument("AFRBCState has no field '" + k + "'");
        }
        return out;
      }, "changes"_a, "a copy with some fields replaced (same shapes)");
  nb::class_<AFRBCUpdate>(m, "AFRBCUpdate", "what one sample decided about the next state")
      .def_prop_ro("next", [](const AFRBCUpdate& u) { return u.next; })
      .def_prop_ro("theta_rate", [](const AFRBCUpdate& u) {
        return u.has_rate ? nb::cast(Mat(u.theta_rate)) : nb::none();
      })
      .def("__copy__", [](const AFRBCUpdate& u) { return u; })
      .def("__deepcopy__", [](const AFRBCUpdate& u, nb::handle) { return u; }, "memo"_a)
      .def("as_dict", [](const AFRBCUpdate& u) {
        nb::dict d;
        d["next"] = u.next;
        d["theta_rate"] = u.has_rate ? nb::cast(Mat(u.theta_rate)) : nb::none();
        return d;
      }, "every field, as plain values")
      .def("replace", [](const AFRBCUpdate& u, const Mat& theta_rate) {
        require(u.has_rate && theta_rate.rows() == u.theta_rate.rows() &&
                    theta_rate.cols() == u.theta_rate.cols(),
                "theta_rate keeps its shape (an update with an adaptation rate)");
        AFRBCUpdate out = u;
        out.theta_rate = theta_rate;
        return out;
      }, "theta_rate"_a, "a copy with another adaptation rate");

}

void bind_law_class(nb::module_& m) {
  nb::class_<PyLaw>(m, "AFRBCLaw", "AFRBC's law, built from its parameters and public specs")
      .def("__init__", [](PyLaw* self, std::shared_ptr<const ArmModel> model,
                          const nb::dict& setup) {
        require(model != nullptr, "AFRBC needs a model");
        auto law = std::make_shared<const AFRBCLaw>(model, specs::afrbc_setup(to_spec(setup), model->n()));
        new (self) PyLaw{law, law->work()};
      }, "model"_a, "setup"_a)
      .def_prop_ro("gains", [](const PyLaw& l) { return gains_dict(l.law->gains()); })
      .def_prop_ro("channels", [](const PyLaw& l) { return channel_list(l.law->channels()); })
      .def_prop_ro("rows", [](const PyLaw& l) { return l.law->approximator().rows; })
      .def_prop_ro("coefficient_max", [](const PyLaw& l) {
        const auto& regions = l.law->push_spec().regions;
        Vec out(static_cast<Eigen::Index>(regions.size()));
        for (std::size_t i = 0; i < regions.size(); ++i)
          out[static_cast<Eigen::Index>(i)] = regions[i].coefficient_max;
        return out;
      }, "the largest coefficient β/η of each region's push (coefficient_cap)")
      .def("initial_state", [](const PyLaw& l) { return l.law->initial_state(); })
      .def("compute", [](PyLaw& l, double t, const Vec& q, const Vec& dq, const nb::tuple& ref,
                         const AFRBCState& state) {
        const AFRBCLaw& law = *l.law;
        require(q.size() == law.n() && dq.size() == law.n(), "q, dq: one value per joint");
        check_state(law, state);
        const ReferenceSample r = reference_tuple(ref, law.n(), law.model()->m());
        AFRBCOutput out;
        law.resize(out);
        law.compute(*l.work, t, q, dq, r.view(), state, out);
        return nb::make_tuple(out.tau, out.tau_raw, out.log, out.update);
      }, "t"_a, "q"_a, "dq"_a, "ref"_a, "state"_a,
         "(tau, tau_raw, log, update) at a measured state; pure")
      .def("advance", [](const PyLaw& l, const AFRBCState& state, const AFRBCUpdate& u,
                         double dt) {
        check_state(*l.law, state);
        AFRBCState next;
        l.law->advance(state, u, dt, next);
        return next;
      }, "state"_a, "update"_a, "dt"_a, "the state dt [s] after the sample of `update`")
      .def("controller", [](const PyLaw& l) {
        return std::shared_ptr<Law>(std::make_shared<AFRBCRunner>(l.law));
      }, "the law as the loop and the stepper run it")
      .def("pushes", [](PyLaw& l, const Vec& q, const Vec& dq, double h, const Vec& filtered,
                        const Mat& side, const Vec& q_d) {
        const AFRBCLaw& law = *l.law;
        const auto n = law.n();
        const auto r = static_cast<Eigen::Index>(law.push_spec().regions.size());
        require(q.size() == n && dq.size() == n && q_d.size() == n && filtered.size() == r &&
                    side.rows() == r && side.cols() == n,
                "q, dq, q_d (n,); filtered (r,); side (r, n)");
        Arm& arm = l.work->arm;
        const MatJ J = arm.jacobian_at(q);
        PushResult out;
        out.resize(r, n, law.gains().full_external);
        region_pushes(law.push_spec(), arm, J_(q), J_(dq), h, filtered, side, q_d, J, out);
        return pushes_dict(out);
      }, "q"_a, "dq"_a, "h"_a, "filtered"_a, "side"_a, "q_d"_a,
         "Δε_q of every region (RegionPushes.__call__)")
      .def("region_rho", [](PyLaw& l, int i, const Vec& q) {
        const auto& regions = l.law->push_spec().regions;
        require(i >= 0 && i < static_cast<int>(regions.size()) && q.size() == l.law->n(),
                "a region index and q (n,)");
        return region_rho(regions[static_cast<std::size_t>(i)].region, l.work->arm, q, nullptr);
      }, "i"_a, "q"_a)
      .def("region_distance", [](PyLaw& l, int i, const Vec& q) {
        const auto& regions = l.law->push_spec().regions;
        require(i >= 0 && i < static_cast<int>(regions.size()) && q.size() == l.law->n(),
                "a region index and q (n,)");
        VecJ grad;
        const double rho =
            region_distance(regions[static_cast<std::size_t>(i)].region, l.work->arm, q, grad);
        return nb::make_tuple(rho, V_(grad));
      }, "i"_a, "q"_a)
      .def("basis", [](PyLaw& l, const Vec& q, const Vec& dq) {
        const AFRBCLaw& law = *l.law;
        require(law.gains().fuzzy, "this law has no fuzzy approximator");
        require(q.size() == law.n() && dq.size() == law.n(), "q, dq: (n,) each");
        Mat xi;
        law.approximator().basis(q, dq, l.work->basis, xi);
        return xi;
      }, "q"_a, "dq"_a, "ξ, (rows, n)")
      .def("adaptation_rate", [](const PyLaw& l, const Mat& theta, const Mat& xi,
                                 const Vec& z2) {
        const Approximator& a = l.law->approximator();
        require(l.law->gains().fuzzy && theta.rows() == a.rows && theta.cols() == a.n &&
                    xi.rows() == a.rows && xi.cols() == a.n && z2.size() == a.n,
                "theta, xi (rows, n); z2 (n,)");
        Mat out;
        a.rate(theta, xi, J_(z2), out);
        return out;
      }, "theta"_a, "xi"_a, "z2"_a, "dΘ̂/dt of (43), projected onto the box")
      .def("integrate", [](const PyLaw& l, Mat theta, const Mat& rate, double dt) {
        const Approximator& a = l.law->approximator();
        require(l.law->gains().fuzzy && theta.rows() == a.rows && theta.cols() == a.n &&
                    rate.rows() == a.rows && rate.cols() == a.n,
                "theta, rate (rows, n)");
        a.integrate(theta, rate, dt);
        return theta;
      }, "theta"_a, "rate"_a, "dt"_a)
      .def("task_pull", [](const PyLaw& l, const Vec& dx, const Vec& x_pos, double k_p,
                           const Vec& k_x) {
        const AFRBCLaw& law = *l.law;
        require(dx.size() == law.model()->m() && x_pos.size() == law.gains().mp &&
                    k_x.size() == static_cast<Eigen::Index>(law.setup().task_regions.size()),
                "dx (m,), x_pos (mp,), k_x (ri,)");
        PullSpec spec;
        spec.alpha_x = law.setup().task.alpha_x;
        spec.radius = law.gains().tracking_radius;
        spec.N = law.setup().regions.N;
        spec.Ne = law.setup().task.Ne;
        spec.printed = law.setup().task.printed;
        spec.regions = law.setup().task_regions;
        PullWork work;
        TaskVec pull;
        double potential;
        task_pull(spec, TaskVec(dx), TaskVec(x_pos), k_p, k_x, work, pull, potential);
        return nb::make_tuple(Vec(pull), potential);
      }, "dx"_a, "x_pos"_a, "k_p"_a, "k_x"_a, "Δε_x of (28) and P_x")
      .def("task_region_gains", [](const PyLaw& l, const Vec& x_pos, const Vec& v_pos,
                                   double h, const Vec& filtered) {
        const AFRBCLaw& law = *l.law;
        const auto& regions = law.setup().task_regions;
        require(x_pos.size() == law.gains().mp && v_pos.size() == x_pos.size() &&
                    filtered.size() == static_cast<Eigen::Index>(regions.size()),
                "x_pos, v_pos (mp,); filtered (ri,)");
        Vec k_x, kept;
        task_region_gains(regions, law.setup().task.tune_kx, law.setup().task.k_x,
                          law.setup().kx_system, TaskVec(x_pos), TaskVec(v_pos), h, filtered,
                          law.setup().afrbc.tuning_filter, k_x, kept);
        return nb::make_tuple(k_x, kept);
      }, "x_pos"_a, "v_pos"_a, "h"_a, "filtered"_a);
}

}  // namespace

void bind_law(nb::module_& m) {
  nb::module_ law = m.def_submodule("law", "the pieces of AFRBC's law, each bound for its test");
  bind_fuzzy(law);
  bind_filter_pieces(law);
  bind_pieces(law);
  bind_schema(law);
  bind_state(m);
  bind_law_class(m);
}

}  // namespace elregion::py
