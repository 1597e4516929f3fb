#include "kernel/weighted.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernel/bounds.hpp"

namespace taskqp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

// eq-weighted-closed-form: Cholesky of H, or the KKT system [H Eᵀ; E 0] with hard equalities.
bool Weighted::closed_form(const HardRows& hard) {
  const Index nv = g_.size();
  if (hard.E.rows() == 0) {
    if (llt_.info() != Eigen::Success) return false;
    out_.v = -llt_.solve(g_);
    return out_.v.allFinite();
  }
  const Index me = hard.E.rows();
  MatrixXd K = MatrixXd::Zero(nv + me, nv + me);
  K.topLeftCorner(nv, nv) = H_;
  K.topRightCorner(nv, me) = hard.E.transpose();
  K.bottomLeftCorner(me, nv) = hard.E;
  VectorXd rhs(nv + me);
  rhs << -g_, hard.d;
  Eigen::PartialPivLU<MatrixXd> lu(K);
  const VectorXd sol = lu.solve(rhs);
  if (!sol.allFinite()) return false;
  out_.v = sol.head(nv);
  return (hard.E * out_.v - hard.d).norm() <= 1e-9 * (1.0 + hard.d.norm());
}

const WeightedOutcome& Weighted::solve(const HardRows& hard, const LevelRows& rows) {
  const Index nv = hard.lb.size();
  const Index mi = rows.Ai.rows();
  const MatrixXd A = rows.w.asDiagonal() * rows.A;  // diag(w) A, w ∘ b
  const VectorXd b = rows.w.cwiseProduct(rows.b);
  H_.setZero(nv, nv);
  H_.selfadjointView<Eigen::Lower>().rankUpdate(A.transpose());
  H_.diagonal().array() += damping_;
  H_.triangularView<Eigen::StrictlyUpper>() = H_.transpose();
  g_.noalias() = -(A.transpose() * b);
  llt_.compute(H_);
  out_.used_qp = false;
  out_.status = QpStatus::kOptimal;
  bool done = false;
  if (try_closed_form_ && closed_form(hard)) {
    double over = excess(out_.v, hard.lb, hard.ub);
    if (hard.C.rows()) over = std::max(over, excess(hard.C * out_.v, hard.l, hard.u));
    if (mi) over = std::max(over, excess(rows.Ai * out_.v, rows.li, rows.ui));
    done = over <= 0.0;
  }
  if (!done) {
    // Variables (v, s): the slacks of the inequality rows are free, weighted by c².
    // The QP starts from H's Cholesky factor: J = blockdiag(L⁻ᵀ, 1/c), x₀ = (−H⁻¹g, 0).
    if (llt_.info() != Eigen::Success) {
      out_.status = QpStatus::kNotConvex;
      return out_;
    }
    // Rows that bind nothing are left out (binding_rows); an inequality row left out
    // keeps a zero slack, so its slack variable goes too.
    const std::vector<Index> hard_kept = binding_rows(hard.C, hard.l, hard.u, hard.lb, hard.ub);
    const std::vector<Index> kept = binding_rows(rows.Ai, rows.li, rows.ui, hard.lb, hard.ub);
    const Index mc = static_cast<Index>(hard_kept.size());
    const Index ms = static_cast<Index>(kept.size());
    const Index n = nv + ms;
    J0_.setZero(n, n);
    J0_.topLeftCorner(nv, nv).setIdentity();
    llt_.matrixU().solveInPlace(J0_.topLeftCorner(nv, nv));
    for (Index k = 0; k < ms; ++k) {
      const double c = rows.ci(kept[k]);
      J0_(nv + k, nv + k) = 1.0 / std::sqrt(std::max(c * c, damping_));
    }
    x0_.setZero(n);
    x0_.head(nv) = -llt_.solve(g_);
    VectorXd lb = VectorXd::Constant(n, -kInf), ub = VectorXd::Constant(n, kInf);
    lb.head(nv) = hard.lb;
    ub.head(nv) = hard.ub;
    MatrixXd E = MatrixXd::Zero(hard.E.rows(), n);
    E.leftCols(nv) = hard.E;
    MatrixXd C = MatrixXd::Zero(mc + ms, n);
    VectorXd l(mc + ms), u(mc + ms);
    for (Index k = 0; k < mc; ++k) {
      C.row(k).head(nv) = hard.C.row(hard_kept[k]);
      l(k) = hard.l(hard_kept[k]);
      u(k) = hard.u(hard_kept[k]);
    }
    for (Index k = 0; k < ms; ++k) {
      C.row(mc + k).head(nv) = rows.Ai.row(kept[k]);
      C(mc + k, nv + k) = -1.0;
      l(mc + k) = rows.li(kept[k]);
      u(mc + k) = rows.ui(kept[k]);
    }
    const MatrixXd none(0, 0);
    const VectorXd empty(0);
    QpData qp{none, empty, E, hard.d, C, l, u, lb, ub, false};
    qp.factor = &J0_;
    qp.x0 = &x0_;
    out_.status = qp_.solve(qp, QpSettings{}, qp_result_);
    if (out_.status != QpStatus::kOptimal) return out_;
    out_.v = qp_result_.x.head(nv);
    out_.used_qp = true;
  }
  out_.violation = excess(out_.v, hard.lb, hard.ub);
  if (hard.C.rows()) out_.violation = std::max(out_.violation, excess(hard.C * out_.v, hard.l, hard.u));
  out_.eq_violation = hard.E.rows() ? (hard.E * out_.v - hard.d).cwiseAbs().maxCoeff() : 0.0;
  // The QP's minimiser is unique, so the closed form is only a shortcut to it:
  // worth trying next step unless this answer presses on a bound or a hard row.
  const double near = std::max(1e-9, tolerance_) * (1.0 + (nv ? out_.v.cwiseAbs().maxCoeff() : 0.0));
  double m = margin(out_.v, hard.lb, hard.ub);
  if (hard.C.rows()) m = std::min(m, margin(hard.C * out_.v, hard.l, hard.u));
  out_.touches = m <= near;
  if (fast_path_) try_closed_form_ = !out_.used_qp || !out_.touches;
  return out_;
}

}  // namespace taskqp
