#include "step/hard_check.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace taskqp {

namespace {

// max over rows of (lower − a v, a v − upper) / max(‖a‖, 1); a non-finite norm counts 1.
// A non-finite a v is reported as an infinite excess, so that the answer goes to the
// Python reference, which names what broke, rather than passing as held.
double rows_violation(const RowMatrixRef& A, const VectorRef& lower, const VectorRef& upper,
                      const Eigen::VectorXd& v) {
  double worst = 0.0;
  for (Index i = 0; i < A.rows(); ++i) {
    double norm = A.row(i).norm();
    norm = std::isfinite(norm) ? std::max(norm, 1.0) : 1.0;
    const double av = A.row(i).dot(v) / norm;
    if (!std::isfinite(av)) return std::numeric_limits<double>::infinity();
    worst = std::max({worst, lower(i) / norm - av, av - upper(i) / norm});
  }
  return worst;
}

}  // namespace

double hard_rows_violation(const HardRows& hard, const Eigen::VectorXd& v) {
  double worst = 0.0;
  if (hard.E.rows() > 0 && hard.E.cols() == v.size()) {
    worst = rows_violation(hard.E, hard.d, hard.d, v);
  }
  if (hard.C.rows() > 0 && hard.C.cols() == v.size()) {
    worst = std::max(worst, rows_violation(hard.C, hard.l, hard.u, v));
  }
  return worst;
}

}  // namespace taskqp
