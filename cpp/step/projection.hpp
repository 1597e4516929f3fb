// The position-level projection onto the hard frame and CoM constraints, in C++
// (docs/architecture, "The one-call step"; the reference is the Python
// ConstraintProjector of taskqp/problem/projection.py, which the tests hold it to).
//
// From q⁺ = q ⊕ v dt: the constraints' errors e(q⁺) − target and their Jacobian
// (joint Jacobians, frame placements, the kernel's frame rows at gain 1; the CoM
// and its Jacobian), then Gauss–Newton minimum-norm corrections inside the
// displacement box (lower − v) dt ≤ δq ≤ (upper − v) dt: the truncated-SVD
// pseudoinverse, by a Cholesky factor of J Jᵀ where that provably is the same, and
// the box's least squares by the kernel's dense QP when the free correction leaves
// the box. A correction that does not shrink the residual is halved, twice at most.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "rows/frame_rows.hpp"
#include "step/robot.hpp"

namespace taskqp {

// A CoM constraint's block: its first row and its kept rows of (x, y, z).
struct ComBlock {
  Index start = 0;
  std::vector<int> rows;
};

struct ProjectionSettings {
  double tolerance = 1e-7;  // m and rad, per task's position and orientation rows
  int max_iterations = 3;
  double eps = 1e-10;       // singular-value threshold of the pseudoinverse
};

struct ProjectionOutcome {
  int iterations = 0;
  double position = 0.0, orientation = 0.0;                  // after (m, rad)
  double initial_position = 0.0, initial_orientation = 0.0;  // at q⁺ (m, rad)
  bool converged = true;
  bool failed = false;          // the box QP did not solve: the caller projects its own way
  std::vector<int64_t> limited;  // tangent indices a bound stopped, sorted
};

class Projection {
 public:
  // frames: blocks of the frame rows (first row, kept rows, support columns) and their
  // frame ids; coms: the CoM blocks; segments: per task (start, mid, stop), its
  // position rows [start, mid) (m) and orientation rows [mid, stop) (rad); m rows in all.
  Projection(const StepRobot& robot, std::vector<FrameBlock> frames,
             std::vector<int64_t> frame_ids, std::vector<ComBlock> coms,
             std::vector<std::array<Index, 3>> segments, Index m);
  ~Projection();

  // frame_targets: 4 x 4 row-major per frame; com_targets: 3 per CoM block; row_target:
  // the e(q⁺) each row asks for (m), or null for 0. v_out (nv) is written when
  // iterations > 0: the velocity whose step lands on the constraints.
  ProjectionOutcome correct(const Eigen::Ref<const Eigen::VectorXd>& q0,
                            const Eigen::Ref<const Eigen::VectorXd>& v, double dt,
                            const double* lower, const double* upper,
                            const double* frame_targets, const double* com_targets,
                            const double* row_target, const ProjectionSettings& settings,
                            double* v_out);

  Index rows() const { return m_; }
  Index frames() const { return static_cast<Index>(frame_ids_.size()); }
  Index coms() const { return static_cast<Index>(coms_.size()); }

 private:
  // r = e(q) − target and the worst task's position and orientation norms; A = ∂e/∂q.
  // jacobian = false: r and the norms only (A is left as it was).
  void evaluate(const Eigen::VectorXd& q, Eigen::VectorXd& r, double& pos, double& rot,
                bool jacobian);

  std::unique_ptr<StepRobot> robot_;
  std::unique_ptr<FrameRows> frame_rows_;
  std::vector<int64_t> frame_ids_;
  std::vector<ComBlock> coms_;
  std::vector<std::array<Index, 3>> segments_;
  Index m_, nv_;
  const double* frame_targets_ = nullptr;
  const double* com_targets_ = nullptr;
  const double* row_target_ = nullptr;
  std::vector<double> placements_, scale_, ff_, b_;
  RowMatrixXd A_;  // the rows' Jacobian at the last evaluation (m x nv)
};

// argmin ½ xᵀHx + gᵀx over lb ≤ x ≤ ub by the kernel's dense QP (H n x n, column-major,
// positive definite): its status (0 optimal), x written when optimal. Compiled as the
// solvers are (projection_qp.cpp), so that every Eigen allocation of the QP stays there.
int box_qp(const double* H, const double* g, const double* lb, const double* ub, Index n,
           double* x);

}  // namespace taskqp
