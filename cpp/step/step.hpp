// One control step in C++ (docs/architecture, "The one-call step"): the kinematics
// on the step's own pinocchio::Data (step/robot.hpp), the rows of the built-in tasks into their
// blocks of the layout's buffers, the limits' velocity box, and the cascade or the
// weighted QP on those buffers.
//
// The Python layout (taskqp/problem/layout.py) owns every buffer; this class only
// holds pointers into them, fixed between two compilations of the layout. Each
// built-in task reads a small parameter array that Python writes when a target,
// gain or feed-forward changes (taskqp/problem/step_plan.py); its rows are the
// Python task's (taskqp/tasks/*.py), which the tests hold it to.
#pragma once

#include <memory>
#include <vector>

#include "kernel/cascade.hpp"
#include "kernel/weighted.hpp"
#include "rows/frame_rows.hpp"
#include "step/robot.hpp"

namespace taskqp {

// A built-in task's block. Kinds: what taskqp/problem/step_plan.py compiles.
enum class StepTask : int {
  kCom = 1, kPosture = 2, kDamping = 3, kCoupling = 4, kLinear = 5, kGradient = 6
};

// One term w ∇H of a gradient task (tasks/gradient.py): a JointLimitCost (the one-DoF
// joints with a finite range: 2 c (q − centre) in their velocity columns) or a
// PostureCost (W (q ⊖ q_ref), through dDifference' when the robot floats).
struct GradientTerm {
  bool posture = false;
  double weight = 0.0;
  std::vector<Index> iq, iv;              // joint limit
  std::vector<double> c, center;
  const double* ref = nullptr;            // posture: q_ref (nq), refreshed by Python
  Eigen::MatrixXd W;                      // posture: empty for the identity
  bool floating = false;
};

struct TaskBlock {
  StepTask kind = StepTask::kDamping;
  Index start = 0;                // first row in the layout's A
  std::vector<Index> rows;        // the task's rows that have a block (nonzero cost)
  std::vector<Index> tangent;     // posture, damping: the selected tangent indices;
                                  // coupling: the joints' velocity columns
  std::vector<Index> config;      // coupling: the joints' q entries
  bool constant_jacobian = true;  // posture: every selected joint has one q and one v entry
  Index own_rows = 0;             // linear: the task's row count m
  std::vector<GradientTerm> terms;  // gradient: the rows are I v ≈ −α Σ w ∇H, α = params[0]
  // com: (−gain/dt, target 3); posture: (−gain/dt, target nq); coupling: (−gain/dt,
  // offset, ratios); linear: (A m x nv row-major, b m).
  const double* params = nullptr;
  double* A = nullptr;  // the buffer the rows go to: a level's A and b, or the hard E and d
  double* b = nullptr;
};

// An inequality task's rows lower ≤ A v ≤ upper, written into a level's (Ai, li, ui)
// or the hard part's (C, l, u) at the pointers given.
enum class StepInequality : int { kComBox = 1, kLinear = 2 };

struct InequalityBlock {
  StepInequality kind = StepInequality::kLinear;
  Index rows = 0;
  double* A = nullptr;  // rows x nv, row-major
  double* lower = nullptr;
  double* upper = nullptr;
  // com box: (gain/dt, lower 3, upper 3); linear: (A rows x nv, lower, upper).
  const double* params = nullptr;
};

// Limit kinds of the box, applied in the order given (the precedence order).
enum class StepLimit : int { kVelocity = 0, kAcceleration = 1, kConfiguration = 2 };

struct LimitPart {
  StepLimit kind = StepLimit::kVelocity;
  int64_t index = 0;                // position in the Solver's limits (for the sources)
  const double* a = nullptr;        // velocity: v_max (nv); acceleration: a_max (nv)
  const double* v_prev = nullptr;   // acceleration: the previous velocity (nv)
  std::vector<Index> iq, iv;        // configuration: bounded one-DoF joints
  std::vector<double> q_min, q_max;
  double gain = 0.5;
};

struct StepOutputs {
  double* lb = nullptr;  // the layout's box (written when the step owns the limits)
  double* ub = nullptr;
  int64_t* lower_winner = nullptr;  // per side: the limit (its index) that set it, or −1
  int64_t* upper_winner = nullptr;
  uint8_t* clipped = nullptr;       // where a bound was clipped into the box so far
};

class Step {
 public:
  // The step computes on a copy of `robot`: the same model, data of its own.
  Step(const StepRobot& robot, Index nv) : robot_(std::make_unique<StepRobot>(robot)), nv_(nv) {}

  // The frame tasks (their rows by FrameRows, from data.J and data.oMf).
  // A group of frame tasks whose rows go to (A, b): a level's or the hard E and d.
  // roots: per block the root frame of a relative frame task (its target is in the
  // root's frame), or −1 for a frame task's world target.
  void add_frames(std::vector<FrameBlock> blocks, std::vector<int64_t> frame_ids,
                  std::vector<int64_t> roots, const double* targets, const double* scale,
                  const double* ff, double* A, double* b);
  // A term of the last task added (a gradient task).
  void add_gradient_term(GradientTerm term) { tasks_.back().terms.push_back(std::move(term)); }
  void add_task(TaskBlock task) {
    needs_com_ = needs_com_ || task.kind == StepTask::kCom;
    tasks_.push_back(std::move(task));
  }
  void add_limit(LimitPart part) { limits_.push_back(std::move(part)); }
  void add_inequality(InequalityBlock block) {
    needs_com_ = needs_com_ || block.kind == StepInequality::kComBox;
    inequalities_.push_back(block);
  }
  void set_outputs(const StepOutputs& out) { out_ = out; }
  // Kinematics, every built-in block, the box; false if a row came out non-finite.
  bool prepare(const Eigen::Ref<const Eigen::VectorXd>& q, double dt);
  StepRobot& robot() { return *robot_; }
  const StepRobot& robot() const { return *robot_; }

 private:
  void com_rows(const TaskBlock& t);
  void posture_rows(const TaskBlock& t, const Eigen::Ref<const Eigen::VectorXd>& q);
  void damping_rows(const TaskBlock& t);
  void coupling_rows(const TaskBlock& t, const Eigen::Ref<const Eigen::VectorXd>& q);
  void linear_rows(const TaskBlock& t);
  void gradient_rows(const TaskBlock& t);
  void box(const Eigen::Ref<const Eigen::VectorXd>& q, double dt);
  bool finite_rows() const;

  std::unique_ptr<StepRobot> robot_;
  Index nv_;
  struct FrameGroup {
    std::unique_ptr<FrameRows> rows;
    std::vector<int64_t> ids, roots;
    std::vector<double> placements, composed;  // composed: world targets of relative tasks
    bool relative = false;
    const double *targets = nullptr, *scale = nullptr, *ff = nullptr;
    double *A = nullptr, *b = nullptr;
    std::vector<Index> written;  // its rows (the finiteness check)
  };
  void frame_rows(FrameGroup& g);
  std::vector<FrameGroup> frames_;
  std::vector<TaskBlock> tasks_;
  std::vector<LimitPart> limits_;
  std::vector<InequalityBlock> inequalities_;
  bool inequality_rows();  // false if a row is not finite or its sides cross
  bool needs_com_ = false;
  StepOutputs out_;
  Eigen::MatrixXd dd_;  // posture: d(q ⊖ q*)/dq
  Eigen::VectorXd e_, target_, lo_, hi_, total_, g_;
};

}  // namespace taskqp
