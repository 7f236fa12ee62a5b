// The plant's step (elregion/plants/pinocchio_plant.py, elregion/plants/base.py) and the
// rebuilding of a Pinocchio model from the Python model's joints, placements and inertias.
#include "core.hpp"

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>

#include <cmath>
#include <stdexcept>

namespace elcore {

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

}  // namespace

pin::Model build_model(const ModelSpec& s) {
  const std::size_t n = s.kinds.size();
  if (s.parents.size() != n || s.rotations.size() != n || s.translations.size() != n ||
      s.axes.size() != n || s.masses.size() != n || s.levers.size() != n ||
      s.inertias.size() != n)
    throw std::invalid_argument("one entry per joint in every list");
  pin::Model model;
  for (std::size_t i = 0; i < n; ++i) {
    const auto parent = static_cast<pin::JointIndex>(s.parents[i]);
    if (parent > i) throw std::invalid_argument("a joint's parent must come before it");
    const pin::JointIndex id = model.addJoint(parent, make_joint(s.kinds[i], s.axes[i]),
                                              pin::SE3(s.rotations[i], s.translations[i]),
                                              "joint" + std::to_string(i + 1));
    model.appendBodyToJoint(id, pin::Inertia(s.masses[i], s.levers[i], s.inertias[i]),
                            pin::SE3::Identity());
  }
  if (model.nq != model.nv) throw std::invalid_argument("the core needs nq = nv");
  if (s.armature.size() != model.nv)
    throw std::invalid_argument("armature needs one value per joint");
  model.armature = s.armature;
  model.gravity.linear(s.gravity);
  return model;
}

PlantCore::PlantCore(const ModelSpec& spec, const Vec& viscous, const Vec& coulomb,
                     double coulomb_speed)
    : model_(build_model(spec)), viscous_(viscous), coulomb_(coulomb),
      coulomb_speed_(coulomb_speed) {
  if (viscous.size() != model_.nv || coulomb.size() != model_.nv)
    throw std::invalid_argument("viscous and coulomb need one value per joint");
  data_ = pin::Data(model_);
  has_friction_ = (viscous_.array() != 0.0).any() || (coulomb_.array() != 0.0).any();
}

// ABA of the true model under the joint torque less friction, as PinocchioPlant._accel.
Vec PlantCore::acceleration(const Vec& q, const Vec& v, const Vec& tau) {
  Vec applied = tau;
  if (has_friction_) {
    for (Eigen::Index j = 0; j < applied.size(); ++j) {
      applied[j] = (applied[j] - viscous_[j] * v[j]) -
                   coulomb_[j] * std::tanh(v[j] / coulomb_speed_);
    }
  }
  return pin::aba(model_, data_, q, v, applied, pin::Convention::LOCAL);
}

void PlantCore::rk4(Vec& q, Vec& v, const Vec& tau, double h) {
  const Vec a1 = acceleration(q, v, tau);
  const Vec q2 = q + 0.5 * h * v, v2 = v + 0.5 * h * a1;
  const Vec a2 = acceleration(q2, v2, tau);
  const Vec q3 = q + 0.5 * h * v2, v3 = v + 0.5 * h * a2;
  const Vec a3 = acceleration(q3, v3, tau);
  const Vec q4 = q + h * v3, v4 = v + h * a3;
  const Vec a4 = acceleration(q4, v4, tau);
  const double c = h / 6.0;
  Vec q_new = q + c * (((v + 2 * v2) + 2 * v3) + v4);
  Vec v_new = v + c * (((a1 + 2 * a2) + 2 * a3) + a4);
  q = std::move(q_new);
  v = std::move(v_new);
}

Mat PlantCore::mass_matrix(const Vec& q) {
  Mat M = pin::crba(model_, data_, q, pin::Convention::LOCAL);
  for (Eigen::Index i = 0; i < M.rows(); ++i)  // crba fills the upper triangle
    for (Eigen::Index j = 0; j < i; ++j) M(i, j) = M(j, i);
  return M;
}

}  // namespace elcore
