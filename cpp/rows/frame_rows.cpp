#include "rows/frame_rows.hpp"

namespace taskqp {

namespace {

using RowMatrix4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;

// A block's frame pose and its error e = log6(T_target⁻¹ T_frame) (eq-frame-rows), with
// the error transform's translation p, which Jlog6 needs too.
struct FrameError {
  Matrix3 Rf;
  Vector3 pf;
  Vector3 p;
  Vector6 e;
};

FrameError frame_error(const double* placement, const double* target) {
  const Eigen::Map<const RowMatrix4> Tf(placement);
  const Eigen::Map<const RowMatrix4> Tt(target);
  FrameError out;
  out.Rf = Tf.topLeftCorner<3, 3>();
  out.pf = Tf.topRightCorner<3, 1>();
  const Matrix3 Rt = Tt.topLeftCorner<3, 3>();
  const Vector3 pt = Tt.topRightCorner<3, 1>();
  // The error transform T_target⁻¹ T_frame = (Rtᵀ Rf, Rtᵀ (pf − pt)).
  const Matrix3 R = Rt.transpose() * out.Rf;
  out.p = Rt.transpose() * (out.pf - pt);
  out.e = log6(R, out.p);
  return out;
}

}  // namespace

void FrameRows::fill_b(const double* placements, const double* targets, const double* scale,
                       const double* ff, double* b) const {
  for (size_t k = 0; k < blocks_.size(); ++k) {
    const FrameBlock& blk = blocks_[k];
    const Vector6 e = frame_error(placements + 16 * k, targets + 16 * k).e;
    for (size_t i = 0; i < blk.rows.size(); ++i) {
      const int r = blk.rows[i];
      b[blk.start + static_cast<Index>(i)] = scale[k] * e(r) + ff[6 * k + r];
    }
  }
}

void FrameRows::fill(const MatrixRef& J_world, const double* placements, const double* targets,
                     const double* scale, const double* ff, double* A, double* b) const {
  for (size_t k = 0; k < blocks_.size(); ++k) {
    const FrameBlock& blk = blocks_[k];
    const FrameError err = frame_error(placements + 16 * k, targets + 16 * k);
    const Matrix3& Rf = err.Rf;
    const Vector3& pf = err.pf;
    const Vector6& e = err.e;
    const Matrix6 Jl = jlog6(e, err.p);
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
