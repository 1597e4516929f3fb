// The projection's box least squares on the kernel's dense QP, compiled with the
// solvers' flags (step/solvers.hpp says why allocations must stay on one side).
#include "kernel/qp.hpp"
#include "step/projection.hpp"

namespace taskqp {

int box_qp(const double* H, const double* g, const double* lb, const double* ub, Index n,
           double* x) {
  const Eigen::Map<const MatrixXd> Hm(H, n, n);
  const Eigen::Map<const VectorXd> gm(g, n), lbm(lb, n), ubm(ub, n);
  const MatrixXd none(0, n);
  const VectorXd empty(0);
  const QpData qp{Hm, gm, none, empty, none, empty, empty, lbm, ubm};
  QpResult out;
  DualActiveSetQp solver;
  const QpStatus status = solver.solve(qp, QpSettings{}, out);
  if (status == QpStatus::kOptimal) Eigen::Map<VectorXd>(x, n) = out.x;
  return static_cast<int>(status);
}

}  // namespace taskqp
