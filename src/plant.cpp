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
  for (Vec* w : {&applied_, &a1_, &a2_, &a3_, &a4_, &q2_, &q3_, &q4_, &v2_, &v3_, &v4_})
    *w = Vec::Zero(model_.nv);
}

// ABA of the true model under the joint torque less friction, as PinocchioPlant._accel.
const Vec& PlantCore::acceleration(const VecIn& q, const VecIn& v, const VecIn& tau) {
  if (tau.size() != model_.nv) throw std::invalid_argument("tau needs one value per joint");
  applied_ = tau;
  if (has_friction_) {
    for (Eigen::Index j = 0; j < applied_.size(); ++j) {
      applied_[j] = (applied_[j] - viscous_[j] * v[j]) -
                    coulomb_[j] * std::tanh(v[j] / coulomb_speed_);
    }
  }
  return pin::aba(model_, data_, q, v, applied_, pin::Convention::LOCAL);
}

// In the plant's own workspaces: a step allocates nothing.
void PlantCore::rk4(Vec& q, Vec& v, const Vec& tau, double h) {
  a1_ = acceleration(q, v, tau);
  q2_ = q + 0.5 * h * v;
  v2_ = v + 0.5 * h * a1_;
  a2_ = acceleration(q2_, v2_, tau);
  q3_ = q + 0.5 * h * v2_;
  v3_ = v + 0.5 * h * a2_;
  a3_ = acceleration(q3_, v3_, tau);
  q4_ = q + h * v3_;
  v4_ = v + h * a3_;
  a4_ = acceleration(q4_, v4_, tau);
  const double c = h / 6.0;
  q += c * (((v + 2 * v2_) + 2 * v3_) + v4_);  // with v before its own update
  v += c * (((a1_ + 2 * a2_) + 2 * a3_) + a4_);
}

Mat PlantCore::mass_matrix(const Vec& q) {
  Mat M = pin::crba(model_, data_, q, pin::Convention::LOCAL);
  for (Eigen::Index i = 0; i < M.rows(); ++i)  // crba fills the upper triangle
    for (Eigen::Index j = 0; j < i; ++j) M(i, j) = M(j, i);
  return M;
}

}  // namespace elcore
