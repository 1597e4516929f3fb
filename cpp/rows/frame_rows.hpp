// The rows of every frame task of a layout in one pass (docs/theory, eq-frame-rows):
//
//     e = log6(T_target⁻¹ T_frame),   A = Jlog6(e) · Ad(T_frame⁻¹) J_world[:, support],
//     b = −(gain/dt) e + b_ff,
//
// where J_world is Pinocchio's joint Jacobian (data.J: twists at the world origin
// in world axes, computed once per step with the kinematics) and `support` the
// velocity columns of the joints that move the frame. Only the rows of nonzero
// cost are written. The Python FrameTask computes the same rows with Pinocchio's
// log6 / Jlog6 / getFrameJacobian; the tests hold the two equal.
#pragma once

#include <vector>

#include "kernel/qp.hpp"
#include "rows/se3.hpp"

namespace taskqp {

struct FrameBlock {
  Index start = 0;                 // first row of the block in the layout's A
  std::vector<int> rows;           // kept rows of the 6 (linear first)
  std::vector<Index> support;      // velocity columns that move the frame
  // Columns whose twist is subtracted: a relative frame task's root moves these and
  // not the frame (A = Jlog6(e) Ad(T_frame⁻¹) (J_frame − J_root), world joint twists).
  std::vector<Index> minus;
};

class FrameRows {
 public:
  FrameRows(std::vector<FrameBlock> blocks, Index nv) : blocks_(std::move(blocks)), nv_(nv) {}
  size_t size() const { return blocks_.size(); }
  Index nv() const { return nv_; }
  // placements, targets: 4 x 4 row-major per block; scale: −gain/dt per block; ff: 6 per
  // block. A is the layout's row-major buffer (nv columns), b its right-hand side.
  void fill(const MatrixRef& J_world, const double* placements, const double* targets,
            const double* scale, const double* ff, double* A, double* b) const;
  // b alone (the same values as fill's): what a check of the errors needs.
  void fill_b(const double* placements, const double* targets, const double* scale,
              const double* ff, double* b) const;

 private:
  std::vector<FrameBlock> blocks_;
  Index nv_;
};

}  // namespace taskqp
