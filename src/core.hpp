// elregion._core: declarations shared by the compiled core's translation units.
//
// The Python implementation is the reference for everything here (see elregion/core.py):
// each function computes the same operations in the same order as the Python code it names,
// and tests/test_core.py requires both paths to agree.
//
// Split into translation units so that a change recompiles only its own part: plant.cpp (the
// articulated-body algorithm), arm.cpp (kinematics, inertia, Coriolis, gravity), measure.cpp (the
// kinematic Hessian and the measure's gradient), afrbc.cpp (AFRBC), controllers.cpp
// and loop.cpp (Eigen only), module.cpp (the Python bindings).
#pragma once

#include <pinocchio/multibody.hpp>

#include <Eigen/Dense>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace elcore {

namespace pin = pinocchio;

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
// A vector argument: any contiguous vector (a VectorXd, a VecJ, a column of a map), no copy.
using VecIn = Eigen::Ref<const Vec>;
// Vectors and matrices of at most kMaxJoints rows and columns, kept inline (no heap allocation
// in a control step): the working types of the compiled AFRBC, which takes arms up to this size.
constexpr int kMaxJoints = 16;
using VecJ = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
using MatJ = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;
// A task-space vector (at most 6 coordinates), inline.
using TaskVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;

// What the core needs of a Pinocchio model to rebuild it: the joints (revolute or prismatic,
// aligned or not), their placements and inertias, the armature and gravity.
struct ModelSpec {
  std::vector<std::string> kinds;
  std::vector<int> parents;
  std::vector<Mat3> rotations;
  std::vector<Vec3> translations;
  std::vector<Vec3> axes;
  std::vector<double> masses;
  std::vector<Vec3> levers;
  std::vector<Mat3> inertias;
  Vec armature;
  Vec3 gravity;
};

pin::Model build_model(const ModelSpec& spec);

// The plant's dynamics (elregion/plants/pinocchio_plant.py): q̈ = ABA(q, v, τ − friction).
class PlantCore {
 public:
  PlantCore(const ModelSpec& spec, const Vec& viscous, const Vec& coulomb, double coulomb_speed);
  int nv() const { return model_.nv; }
  // q̈ (valid until the next call).
  const Vec& acceleration(const VecIn& q, const VecIn& v, const VecIn& tau);
  // One classic RK4 step of h under the held torque (elregion.plants.base.rk4).
  void rk4(Vec& q, Vec& v, const Vec& tau, double h);
  // M(q) with the armature on its diagonal, both triangles (Robot.mass_matrix).
  Mat mass_matrix(const Vec& q);

 private:
  pin::Model model_;
  pin::Data data_;
  Vec viscous_, coulomb_;
  double coulomb_speed_;
  bool has_friction_ = false;
  Vec applied_, a1_, a2_, a3_, a4_, q2_, q3_, q4_, v2_, v3_, v4_;  // workspaces of a step
};

// A robot with its task frame and task space (elregion/robot.py: Robot.update and friends).
class ArmCore {
 public:
  // selection: the (m, 6) task selection with the angular rows scaled by L (_scaled_selection);
  // pose: a pose task (else a position task, whose selection's angular columns are zero).
  ArmCore(const ModelSpec& spec, int frame_parent, const Mat3& frame_rotation,
          const Vec3& frame_translation, const Mat& selection, bool pose);
  int n() const { return model_.nv; }
  int m() const { return static_cast<int>(selection_.rows()); }
  bool pose() const { return pose_; }

  // Robot.update(q, dq, dynamics=False, jacobian_dot=False): p, R, J.
  void kinematics(const VecIn& q);
  // Robot.update(q, dq, dynamics=False, jacobian_dot=True): p, R, J and J̇.
  void kinematics_dot(const VecIn& q, const VecIn& dq);
  // M (both triangles), C and G at (q, dq) (the dynamics part of Robot.update).
  void dynamics(const VecIn& q, const VecIn& dq);
  const Vec& gravity(const VecIn& q);  // valid until the next call
  // Robot.jacobian(q): the task Jacobian at q alone (the members p, R, J are left as they were).
  Mat jacobian_at(const VecIn& q);
  // Robot.jacobian_and_hessian(q): J and H[k] = ∂J/∂q_k, each (m, n) (measure.cpp).
  void jacobian_and_hessian(const VecIn& q, Mat& J, std::vector<Mat>& H);
  // SingularityMeasure.value_and_gradient(q) of the measure `kind` (measure.cpp).
  double measure_and_gradient(const std::string& kind, const VecIn& q, Vec& grad);
  // Robot.forward_dynamics (valid until the next call)
  const Vec& forward_dynamics(const VecIn& q, const VecIn& dq, const VecIn& tau);
  // Seconds per pass of the Pinocchio calls a control step needs (bench.py's floor), in C++.
  double time_pinocchio(const Vec& q, const Vec& dq, int repeats);

  // Robot._coordinates and Robot.task_error at the last kinematics pass.
  TaskVec coordinates() const;
  TaskVec task_error(const Vec3& p_d, const Mat3& R_d) const;
  static double orientation_error(const Mat3& R, const Mat3& R_d);

  Vec3 p;
  Mat3 R;
  Mat J, dJ, M, C;
  Vec G;

 private:
  pin::Model model_;
  pin::Data data_;
  pin::FrameIndex frame_ = 0;
  Mat selection_;
  Mat J6_, dJ6_;
  bool pose_;
};

// The reference at one sample (elregion.trajectories.Reference): views into the run's arrays.
struct Reference {
  Eigen::Map<const Vec> q_d, dq_d, ddq_d;
  Eigen::Map<const Vec3> p_d;
  Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R_d;
  Eigen::Map<const Vec> dx_d, ddx_d;
};

// A controller of the core: tau_raw and its logged channels at a measured sample. A controller
// with memory keeps it inside (the Python contract's explicit state, here as members):
// compute() reads it and remembers what the sample decided, advance() alone moves it on, and
// reset() returns it to the initial state.
class ControlCore {
 public:
  virtual ~ControlCore() = default;
  virtual int channels() const = 0;
  virtual void compute(double t, const Vec& q, const Vec& dq, const Reference& ref,
                       Vec& tau_raw, double* log) = 0;
  virtual void advance(double /*dt*/) {}
  virtual void reset() {}
  ArmCore& arm() { return *arm_; }

 protected:
  explicit ControlCore(std::shared_ptr<ArmCore> arm) : arm_(std::move(arm)) {}
  std::shared_ptr<ArmCore> arm_;
};

// elregion/controllers/dls.py: task-space computed torque with a (damped) inverse Jacobian.
// Channels: sigma_min, damping.
class InverseJacobianCore : public ControlCore {
 public:
  InverseJacobianCore(std::shared_ptr<ArmCore> arm, double kp, double kd, double sigma_threshold,
                      double lambda_max, double posture_gain, double joint_damping, bool damped);
  int channels() const override { return 2; }
  void compute(double t, const Vec& q, const Vec& dq, const Reference& ref, Vec& tau_raw,
               double* log) override;

 private:
  double kp_, kd_, sigma_threshold_, lambda_max_, posture_gain_, joint_damping_;
  bool damped_;
};

// elregion/controllers/transpose.py: Jacobian-transpose PD with gravity. No channels.
class TransposeCore : public ControlCore {
 public:
  TransposeCore(std::shared_ptr<ArmCore> arm, double kp, double kd, double joint_damping);
  int channels() const override { return 0; }
  void compute(double t, const Vec& q, const Vec& dq, const Reference& ref, Vec& tau_raw,
               double* log) override;

 private:
  double kp_, kd_, joint_damping_;
};

// elregion/controllers/servo.py: MoveIt-Servo-style resolved rate (slowed by the condition
// number of J, with its probe of the direction) and a computed-torque inner loop.
// Channels: condition_number, servo_scale.
struct ServoGains {
  double kx = 10.0, kv = 40.0;
  double lower = 17.0, hard_stop = 30.0, leaving_multiplier = 2.0, step_scale = 0.01;
  double posture_gain = 0.0;
  bool velocity_limits = true;
  Vec velocity_limit;  // [rad/s] per joint (inf: none)
};

class ServoCore : public ControlCore {
 public:
  ServoCore(std::shared_ptr<ArmCore> arm, ServoGains gains);
  int channels() const override { return 2; }
  void compute(double t, const Vec& q, const Vec& dq, const Reference& ref, Vec& tau_raw,
               double* log) override;

 private:
  ServoGains g_;
};

// The smallest singular value of a matrix (numpy.linalg.svd(J)[-1]) and all of them.
Vec singular_values(const Mat& J);

// Everything elregion/sim.py's loop needs besides the controller and the plant.
struct LoopSpec {
  double dt = 0.0;
  int steps = 0;
  int substeps = 1;
  int delay = 0;
  Vec q0, dq0;
  Vec torque_limit, controller_limit;  // the simulator's and the controller's saturation
  Vec lower, upper;                    // the plant's joint limits (±inf: none)
  bool joint_limits = true;            // hard stops on
  Vec tau_ext;
  bool has_window = false;
  double window_start = 0.0, window_end = 0.0;
  RowMat noise_q, noise_dq;            // (steps + 1, n) or empty
  RowMat q_d, dq_d, ddq_d, p_d, R_d, dx_d, ddx_d;  // the reference at every sample
  std::string measure;                 // abs_det, sigma_min or manipulability
  double divergence_speed = 1e4;
  // Called with the sample k every `check_every` samples (with the GIL released, Python's signal
  // handlers cannot run until asked; the progress bar is shown from here): true ends the run
  // where it is (a Ctrl-C). Empty: never called.
  std::function<bool(int)> interrupted;
  int check_every = 1000;
};

struct LoopLog {
  RowMat q, dq, x, p, tau, tau_cmd, gravity, excess, channels;
  Vec s, rot;
  bool diverged = false;
  double diverged_at = 0.0;
  int last = 0;  // the last logged sample
  bool interrupted = false;
};

// The closed loop of elregion.sim.simulate: controller, saturation, logging, plant step.
LoopLog run_loop(const LoopSpec& spec, ControlCore& controller, PlantCore& plant, ArmCore& log_arm);

// The singularity measure s of a task Jacobian (SingularityMeasure.of_jacobian).
double measure_of(const std::string& kind, const Mat& J);
// The same on inline storage (no heap allocation: AFRBC's measure regions at every step).
double measure_of_inline(const std::string& kind, const MatJ& J);

}  // namespace elcore
