// elregion._core: the compiled plant step (RK4 on Pinocchio's ABA with the plant's friction).
//
// The Python implementation (elregion/plants/pinocchio_plant.py, elregion/plants/base.py) is
// the reference: this module computes the same operations in the same order, and the tests
// (tests/test_core.py) require it to agree with the Python path.
//
// Pinocchio is used header-only (no library of the pin wheel is linked): the model is rebuilt
// here from the joint types, placements, inertias, armature and gravity of the Python model.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>

#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace nb = nanobind;
namespace pin = pinocchio;

using Vec = Eigen::VectorXd;
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using RefVec = Eigen::Ref<const Vec>;

namespace {

pin::JointModel make_joint(const std::string& kind, const Vec3& axis) {
  if (kind == "JointModelRX") return pin::JointModelRX();
  if (kind == "JointModelRY") return pin::JointModelRY();
  if (kind == "JointModelRZ") return pin::JointModelRZ();
  if (kind == "JointModelPX") return pin::JointModelPX();
  if (kind == "JointModelPY") return pin::JointModelPY();
  if (kind == "JointModelPZ") return pin::JointModelPZ();
  if (kind == "JointModelRevoluteUnaligned") return pin::JointModelRevoluteUnaligned(axis);
  if (kind == "JointModelPrismaticUnaligned") return pin::JointModelPrismaticUnaligned(axis);
  throw std::invalid_argument("the compiled core has no joint of type " + kind);
}

// The plant's dynamics: q̈ = ABA(q, v, τ − viscous·v − coulomb·tanh(v / coulomb_speed)).
class PlantCore {
 public:
  PlantCore(const std::vector<std::string>& kinds, const std::vector<int>& parents,
            const std::vector<Mat3>& rotations, const std::vector<Vec3>& translations,
            const std::vector<Vec3>& axes, const std::vector<double>& masses,
            const std::vector<Vec3>& levers, const std::vector<Mat3>& inertias,
            const Vec& armature, const Vec3& gravity, const Vec& viscous, const Vec& coulomb,
            double coulomb_speed)
      : viscous_(viscous), coulomb_(coulomb), coulomb_speed_(coulomb_speed) {
    const std::size_t n = kinds.size();
    if (parents.size() != n || rotations.size() != n || translations.size() != n ||
        axes.size() != n || masses.size() != n || levers.size() != n || inertias.size() != n)
      throw std::invalid_argument("one entry per joint in every list");
    for (std::size_t i = 0; i < n; ++i) {
      const auto parent = static_cast<pin::JointIndex>(parents[i]);
      if (parent > i) throw std::invalid_argument("a joint's parent must come before it");
      const pin::JointIndex id = model_.addJoint(parent, make_joint(kinds[i], axes[i]),
                                                 pin::SE3(rotations[i], translations[i]),
                                                 "joint" + std::to_string(i + 1));
      model_.appendBodyToJoint(id, pin::Inertia(masses[i], levers[i], inertias[i]),
                               pin::SE3::Identity());
    }
    if (model_.nq != model_.nv) throw std::invalid_argument("the core needs nq = nv");
    const auto nv = static_cast<Eigen::Index>(model_.nv);
    if (armature.size() != nv || viscous.size() != nv || coulomb.size() != nv)
      throw std::invalid_argument("armature, viscous and coulomb need one value per joint");
    model_.armature = armature;
    model_.gravity.linear(gravity);
    data_ = pin::Data(model_);
    has_friction_ = (viscous_.array() != 0.0).any() || (coulomb_.array() != 0.0).any();
  }

  int nv() const { return model_.nv; }

  // ABA of the true model under the joint torque less friction, as PinocchioPlant._accel.
  Vec acceleration(const RefVec& q, const RefVec& v, const RefVec& tau) {
    check(q, v, tau);
    return accel(q, v, tau);
  }

  // One classic RK4 step of h under the held torque, as elregion.plants.base.rk4.
  std::pair<Vec, Vec> rk4(const RefVec& q, const RefVec& v, const RefVec& tau, double h) {
    check(q, v, tau);
    const Vec a1 = accel(q, v, tau);
    const Vec q2 = q + 0.5 * h * v, v2 = v + 0.5 * h * a1;
    const Vec a2 = accel(q2, v2, tau);
    const Vec q3 = q + 0.5 * h * v2, v3 = v + 0.5 * h * a2;
    const Vec a3 = accel(q3, v3, tau);
    const Vec q4 = q + h * v3, v4 = v + h * a3;
    const Vec a4 = accel(q4, v4, tau);
    const double c = h / 6.0;
    Vec q_new = q + c * (((v + 2 * v2) + 2 * v3) + v4);
    Vec v_new = v + c * (((a1 + 2 * a2) + 2 * a3) + a4);
    return {std::move(q_new), std::move(v_new)};
  }

 private:
  void check(const RefVec& q, const RefVec& v, const RefVec& tau) const {
    if (q.size() != model_.nq || v.size() != model_.nv || tau.size() != model_.nv)
      throw std::invalid_argument("q, v and tau need one value per joint");
  }

  Vec accel(const Vec& q, const Vec& v, const Vec& tau) {
    Vec applied = tau;
    if (has_friction_) {
      for (Eigen::Index j = 0; j < applied.size(); ++j) {
        applied[j] = (applied[j] - viscous_[j] * v[j]) -
                     coulomb_[j] * std::tanh(v[j] / coulomb_speed_);
      }
    }
    return pin::aba(model_, data_, q, v, applied, pin::Convention::LOCAL);
  }

  pin::Model model_;
  pin::Data data_;
  Vec viscous_, coulomb_;
  double coulomb_speed_;
  bool has_friction_ = false;
};

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "elregion's compiled core: the plant step (see elregion/core.py)";
  nb::class_<PlantCore>(m, "PlantCore")
      .def(nb::init<const std::vector<std::string>&, const std::vector<int>&,
                    const std::vector<Mat3>&, const std::vector<Vec3>&,
                    const std::vector<Vec3>&, const std::vector<double>&,
                    const std::vector<Vec3>&, const std::vector<Mat3>&, const Vec&,
                    const Vec3&, const Vec&, const Vec&, double>(),
           nb::arg("kinds"), nb::arg("parents"), nb::arg("rotations"), nb::arg("translations"),
           nb::arg("axes"), nb::arg("masses"), nb::arg("levers"), nb::arg("inertias"),
           nb::arg("armature"), nb::arg("gravity"), nb::arg("viscous"), nb::arg("coulomb"),
           nb::arg("coulomb_speed"))
      .def_prop_ro("nv", &PlantCore::nv)
      .def("acceleration", &PlantCore::acceleration, nb::arg("q"), nb::arg("v"),
           nb::arg("tau"))
      .def("rk4", &PlantCore::rk4, nb::arg("q"), nb::arg("v"), nb::arg("tau"), nb::arg("h"));
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
}
