#include "rows/frame_rows.hpp"

namespace taskqp {

namespace {

using RowMatrix4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;

}  // namespace

void FrameRows::fill(const MatrixRef& J_world, const double* placements, const double* targets,
                     const double* scale, const double* ff, double* A, double* b) const {
  for (size_t k = 0; k < blocks_.size(); ++k) {
    const FrameBlock& blk = blocks_[k];
    const Eigen::Map<const RowMatrix4> Tf(placements + 16 * k);
    const Eigen::Map<const RowMatrix4> Tt(targets + 16 * k);
    const Matrix3 Rf = Tf.topLeftCorner<3, 3>();
    const Vector3 pf = Tf.topRightCorner<3, 1>();
    const Matrix3 Rt = Tt.topLeftCorner<3, 3>();
    const Vector3 pt = Tt.topRightCorner<3, 1>();
    // The error transform T_target⁻¹ T_frame = (Rtᵀ Rf, Rtᵀ (pf − pt)).
    const Matrix3 R = Rt.transpose() * Rf;
    const Vector3 p = Rt.transpose() * (pf - pt);
    const Vector6 e = log6(R, p);
    const Matrix6 Jl = jlog6(e, p);
    for (size_t i = 0; i < blk.rows.size(); ++i) {
      const int r = blk.rows[i];
      double* row = A + (blk.start + static_cast<Index>(i)) * nv_;
      std::fill(row, row + nv_, 0.0);
      b[blk.start + static_cast<Index>(i)] = scale[k] * e(r) + ff[6 * k + r];
    }
    auto write = [&](Index j, double sign) {
      // The joint's twist at the world origin, seen in the frame's axes (Ad(T_f⁻¹)).
      const Vector3 v = J_world.col(j).head<3>();
      const Vector3 w = J_world.col(j).tail<3>();
      Vector6 local;
      local.head<3>() = Rf.transpose() * (v - pf.cross(w));
      local.tail<3>() = Rf.transpose() * w;
      const Vector6 col = Jl * local;
      for (size_t i = 0; i < blk.rows.size(); ++i) {
        A[(blk.start + static_cast<Index>(i)) * nv_ + j] = sign * col(blk.rows[i]);
      }
    };
    for (const Index j : blk.support) write(j, 1.0);
    for (const Index j : blk.minus) write(j, -1.0);
  }
}

}  // namespace taskqp
