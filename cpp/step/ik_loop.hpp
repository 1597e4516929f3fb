// Position-level IK iterated in C++: the loop of taskqp/ik/solve.py (its docstring
// says the policy) over the one-call step, for goals the loop can measure itself
// (frame tasks with a world target, CoM tasks). Every rule and constant is the
// Python loop's, in the same order, so the same start and restart draws give the
// same iterates to rounding; tests/test_ik_kernel.py holds the two together.
//
// The velocity of an iteration comes from a callback (the bound step's kinematics,
// rows, box and solve, with the checks of taskqp/formulations/compiled.py). When it
// cannot answer alone (a step the Python formulation would hand to its DAQP
// fallback, or rows that are not finite), the loop gives up and says so; the
// caller then runs the Python loop from the start, so the outcome stays the Python
// loop's in every case.
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <functional>
#include <vector>

#include "step/robot.hpp"

namespace taskqp {

// One goal task as taskqp/ik/goals.py measures it.
struct IkGoal {
  bool com = false;          // a CoM task (else a frame task)
  int level = 0;             // priority level (1-based; 0 a hard constraint)
  int frame = -1;            // frame task: its frame id
  Eigen::Matrix4d target = Eigen::Matrix4d::Identity();  // frame: world pose; CoM: translation
  double cost[6] = {0, 0, 0, 0, 0, 0};  // row_costs: 6 (frame) or 3 (CoM)
  bool p_axes[3] = {false, false, false}, r_axes[3] = {false, false, false};
  double tol_p = 0.0, tol_r = 0.0;
};

struct IkBudget {
  int64_t max_iterations = 200, max_restarts = 20, stall_iterations = 5;
  double dt = 1.0;
  bool line_search = true;
};

// Why the loop stopped: taskqp.ik.result.StopReason, in this order.
enum class IkReason : int { kConverged = 0, kMaxIterations = 1, kStalled = 2, kSolverFailed = 3 };

struct IkOutcome {
  bool aborted = false;  // the velocity callback could not answer: run the Python loop
  Eigen::VectorXd q;     // the converged point, else the best one of the run
  IkReason reason = IkReason::kConverged;
  int64_t iterations = 0, restarts = 0;
  bool success = false;
  std::vector<double> errors;  // at q, in the order of goals.py's Goal.measure
};

// v at q (nv), or false when only the Python path can answer.
using IkVelocity = std::function<bool(const Eigen::VectorXd& q, Eigen::VectorXd& v)>;

// The start of restart k (k = 0, 1, ... in order, each asked once).
using IkDraw = std::function<Eigen::VectorXd(int64_t k)>;

// level_order: the levels in ranking order (hard constraints last, as _Run's);
// iq, lo, hi: the bounded one-DoF joints (ik/sampling.py, bounded_joints);
// draws: how many restart starts draw() can give.
IkOutcome ik_loop(StepRobot& robot, const std::vector<IkGoal>& goals,
                  const std::vector<int>& level_order, const std::vector<int64_t>& iq,
                  const std::vector<double>& lo, const std::vector<double>& hi,
                  int64_t draws, const IkDraw& draw, const Eigen::VectorXd& q0,
                  const IkBudget& budget, const IkVelocity& velocity);

// numpy.random.default_rng(SeedSequence(entropy, spawn_key=...)).random(): NumPy's
// SeedSequence (a pool of 4 words) seeding its PCG64 (XSL-RR 128/64), so that the C++
// loop draws, from the same seed, the numbers the Python loop's generator draws
// (tests/test_ik_cache.py holds the two equal). entropy and spawn_key as NumPy reads
// them: each integer split into 32-bit words, least significant first.
class SeededUniform {
 public:
  SeededUniform(const std::vector<uint32_t>& entropy, const std::vector<uint32_t>& spawn_key);
  double next();  // in [0, 1): the next of Generator.random()

 private:
  unsigned __int128 state_ = 0, inc_ = 0;
  void step();
};

// The default sampler's restart starts (ik/sampling.py, sample_configuration) from
// uniform numbers: q_ref with each bounded joint at lo + (hi - lo) u, moved toward
// q_ref by spread < 1; rounded as NumPy's array operations round (no fused
// multiply-add), so the starts equal the Python loop's.
Eigen::VectorXd restart_start(const Eigen::VectorXd& q_ref, const std::vector<int64_t>& iq,
                              const std::vector<double>& lo, const std::vector<double>& hi,
                              double spread, SeededUniform& uniform);

}  // namespace taskqp
