#include "collision/damper_rows.hpp"

namespace taskqp {

void damper_rows(const DamperRows& in, double ds, double di, double xi, double* A,
                 double* lower) {
  const Eigen::Index m = in.normals.rows();
  const Eigen::Index nv = in.J_world.cols();
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> rows(A, m, nv);
  Eigen::Matrix<double, 1, 6> w;
  for (Eigen::Index i = 0; i < m; ++i) {
    const Eigen::Vector3d n = in.normals.row(i).transpose();
    const Eigen::Vector3d p = in.points.row(i).transpose();
    w << n.transpose(), p.cross(n).transpose();  // eq-damper-rate: w = [n; p₁ × n]
    rows.row(i).noalias() = w * in.J_world;
    rows.row(i).array() *= in.support_difference.row(in.pairs[i]).array();
    lower[i] = -xi * (in.distances[i] - ds) / (di - ds);  // eq-damper
  }
}

}  // namespace taskqp
