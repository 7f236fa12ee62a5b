// The closed loop of elregion.sim.simulate: the controller on noisy, possibly delayed
// measurements, both saturations, the plant's control period, the logs, the divergence checks.
// Every controller and every plant runs here (Python ones through their trampolines).
#pragma once

#include "elregion/arm.hpp"
#include "elregion/law.hpp"
#include "elregion/plant.hpp"

#include <functional>

namespace elregion {

struct LoopSpec {
  int steps = 0;               // control samples after the first, of the whole run
  int first = 0;               // the run's sample that row 0 of the arrays below is (a chunk)
  int delay = 0;               // measurement delay [samples]
  Vec q0, dq0;                 // the initial state
  Vec torque_limit;            // the simulator's saturation [N·m]
  PlantSpec plant;
  RowMat noise_q, noise_dq;    // (rows, n) measurement noise, or empty
  // The reference at the samples first ... first + rows - 1 (trajectories.ReferenceSamples),
  // rows = samples: all steps + 1 of them, or a chunk of the run (LoopRun).
  RowMat q_d, dq_d, ddq_d, p_d, R_d, x_d, dx_d, ddx_d;
  Measure measure = Measure::abs_det;  // the logged singularity measure
  double divergence_speed = 1e4;       // [rad/s]
  // Called with the sample k every check_every samples: true ends the run where it is (a Ctrl-C
  // seen by Python). Empty: never called.
  std::function<bool(int)> interrupted;
  int check_every = 1000;
};

// Checks the run's constants, and the arrays as a chunk of `rows` samples from spec.first.
void check_loop_spec(const LoopSpec& spec, Eigen::Index n, Eigen::Index m);

struct LoopLog {
  RowMat q, dq, x, p, tau, tau_cmd, gravity, excess, channels;  // rows of the chunk
  Vec s, rot;
  bool diverged = false;
  double diverged_at = 0.0;
  int last = 0;  // the last logged sample (of the run, not of the chunk)
  bool interrupted = false;
};

// One run, in chunks of samples: the first call to run() starts it (the controller and the plant
// reset, the state at q0, dq0), each later call goes on from where the previous one ended, so a
// run of any length needs the memory of one chunk (elregion.simulation.loop streams it). The
// results are those of one call over all the samples, bit for bit.
class LoopRun {
 public:
  // controller and plant are used as given (take fresh() copies for a run of your own); log_arm
  // logs the plant's own state. `spec` gives the run's constants (its arrays are not read).
  LoopRun(const LoopSpec& spec, Law& controller, PlantEngine& plant, Arm& log_arm);
  // The samples chunk.first ... chunk.first + rows - 1; chunk.first must be next(), and the
  // constants those of the constructor's spec.
  LoopLog run(const LoopSpec& chunk);
  int next() const { return next_; }   // the next sample to run
  // The last sample ran, or the run stopped (a divergence, an interruption, an exception).
  bool finished() const { return finished_; }

 private:
  LoopLog run_chunk(const LoopSpec& chunk);
  Law& controller_;
  PlantEngine& plant_;
  Arm& arm_;
  int steps_, delay_;
  Vec q_, v_, excess_;   // the state at sample next_, and the excess of the period ending there
  RowMat seen_q_, seen_v_;  // the last delay + 1 states (a ring: row k % (delay + 1))
  int next_ = 0;
  bool finished_ = false;
};

// The whole run in one chunk (spec.first = 0, steps + 1 rows).
LoopLog run_loop(const LoopSpec& spec, Law& controller, PlantEngine& plant, Arm& log_arm);

}  // namespace elregion
