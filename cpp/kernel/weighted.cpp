#include "kernel/weighted.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernel/bounds.hpp"

namespace taskqp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

// eq-weighted-closed-form: Cholesky of H, or the KKT system [H Eᵀ; E 0] with hard equalities
// (E's rows divided by their norms: the same solutions, a better conditioned system).
bool Weighted::closed_form(const HardRows& hard) {
  const Index nv = g_.size();
  if (hard.E.rows() == 0) {
    if (xu_.size() != nv) return false;
    out_.v = xu_;
    return out_.v.allFinite();
  }
  const Index me = E_.rows();
  MatrixXd K = MatrixXd::Zero(nv + me, nv + me);
  K.topLeftCorner(nv, nv) = H_;
  K.topRightCorner(nv, me) = E_.transpose();
  K.bottomLeftCorner(me, nv) = E_;
  VectorXd rhs(nv + me);
  rhs << -g_, d_;
  Eigen::PartialPivLU<MatrixXd> lu(K);
  const VectorXd sol = lu.solve(rhs);
  if (!sol.allFinite()) return false;
  out_.v = sol.head(nv);
  return (E_ * out_.v - d_).norm() <= 1e-9 * (1.0 + d_.norm() + out_.v.norm());
}

bool Weighted::factor(const MatrixXd& A, const VectorXd& b) {
  const Index nv = g_.size();
  llt_.compute(H_);
  by_qr_ = false;
  if (llt_.info() == Eigen::Success) {
    const VectorXd diag = llt_.matrixLLT().diagonal();
    // L's diagonal spans the square root of H's condition: past 1e7 (H past 1e14) the
    // Cholesky solve has lost most digits, and the QR below keeps them.
    if (nv == 0 || diag.maxCoeff() <= 1e7 * diag.minCoeff()) {
      xu_ = -llt_.solve(g_);
      return xu_.allFinite();
    }
  }
  if (!(damping_ > 0.0) && A.rows() < nv) return false;
  MatrixXd S(A.rows() + nv, nv);
  S.topRows(A.rows()) = A;
  S.bottomRows(nv).setZero();
  S.bottomRows(nv).diagonal().setConstant(std::sqrt(std::max(damping_, 0.0)));
  VectorXd rhs = VectorXd::Zero(A.rows() + nv);
  rhs.head(A.rows()) = b;
  Eigen::HouseholderQR<MatrixXd> qr(S);
  const MatrixXd R = qr.matrixQR().topRows(nv).triangularView<Eigen::Upper>();
  for (Index i = 0; i < nv; ++i) {
    if (R(i, i) == 0.0) return false;
  }
  Rinv_.setIdentity(nv, nv);
  R.triangularView<Eigen::Upper>().solveInPlace(Rinv_);
  const VectorXd qb = qr.householderQ().transpose() * rhs;
  xu_ = R.triangularView<Eigen::Upper>().solve(qb.head(nv));
  by_qr_ = true;
  return Rinv_.allFinite() && xu_.allFinite();
}

void Weighted::normal_equations(const LevelRows& rows) {
  const Index nv = rows.A.cols();
  Aw_.noalias() = rows.w.asDiagonal() * rows.A;
  bw_ = rows.w.cwiseProduct(rows.b);
  H_.setZero(nv, nv);
  H_.selfadjointView<Eigen::Lower>().rankUpdate(Aw_.transpose());
  H_.diagonal().array() += damping_;
  H_.triangularView<Eigen::StrictlyUpper>() = H_.transpose();
  g_.noalias() = -(Aw_.transpose() * bw_);
}

// With W held, eq-weighted-qp is the equality-constrained least squares of the free
// variables; its answer is the QP's minimiser exactly when it satisfies the QP's KKT
// conditions (eq-kernel-qp): the free variables inside their sides (to the dual
// active-set method's own tolerance) and, for each held side, the gradient
// (H v + g)ⱼ pointing out of the box (≥ 0 on a lower side, ≤ 0 on an upper one, up to
// its rounding). H is positive definite, so that point is unique: reusing W changes
// how fast the minimiser is found, never which one.
bool Weighted::warm_box_solve(const HardRows& hard) {
  const Index nv = g_.size();
  if (warm_lower_.empty() && warm_upper_.empty()) return false;
  VectorXd& v = out_.v;
  v.setZero(nv);
  std::vector<char>& held = held_;
  held.assign(static_cast<size_t>(nv), 0);
  for (const Index j : warm_lower_) {
    if (!std::isfinite(hard.lb(j))) return false;
    v(j) = hard.lb(j);
    held[j] = 1;
  }
  for (const Index j : warm_upper_) {
    if (!std::isfinite(hard.ub(j)) || held[j]) return false;
    v(j) = hard.ub(j);
    held[j] = 2;
  }
  free_.clear();
  for (Index j = 0; j < nv; ++j) {
    if (!held[j]) free_.push_back(j);
  }
  const Index nf = static_cast<Index>(free_.size());
  grad_.noalias() = H_ * v;  // H_FW v_W on the free rows (v_F = 0 here)
  Hff_.resize(nf, nf);
  rhs_.resize(nf);
  for (Index a = 0; a < nf; ++a) {
    for (Index c = 0; c <= a; ++c) Hff_(a, c) = H_(free_[a], free_[c]);
    rhs_(a) = -(g_(free_[a]) + grad_(free_[a]));
  }
  if (nf) {
    reduced_llt_.compute(Hff_);
    if (reduced_llt_.info() != Eigen::Success) return false;
    // The spread factor() trusts a Cholesky solve to (past it, the usual path's QR).
    const VectorXd diag = reduced_llt_.matrixLLT().diagonal();
    if (!(diag.maxCoeff() <= 1e7 * diag.minCoeff())) return false;
    reduced_llt_.solveInPlace(rhs_);
  }
  const double tol = QpSettings{}.feasibility_tolerance;
  for (Index a = 0; a < nf; ++a) {
    const Index j = free_[a];
    const double x = rhs_(a);
    if (!std::isfinite(x)) return false;
    if (hard.lb(j) - x > tol * (1.0 + std::abs(hard.lb(j)))) return false;
    if (x - hard.ub(j) > tol * (1.0 + std::abs(hard.ub(j)))) return false;
    v(j) = x;
  }
  // Each held side's multiplier: the gradient there, against the rounding of its sum.
  constexpr double kRounding = 64.0 * std::numeric_limits<double>::epsilon();
  for (Index j = 0; j < nv; ++j) {
    if (!held[j]) continue;
    const double gj = H_.col(j).dot(v) + g_(j);
    const double scale = H_.col(j).cwiseAbs().dot(v.cwiseAbs()) + std::abs(g_(j));
    if ((held[j] == 1 ? -gj : gj) > kRounding * scale) return false;
  }
  return true;
}

void Weighted::remember_active_bounds(const HardRows& hard) {
  warm_lower_.clear();
  warm_upper_.clear();
  const Index nv = hard.lb.size();
  if (!out_.used_qp) return;
  const std::vector<char>& active = qp_.bound_activity();
  if (static_cast<Index>(active.size()) < nv) return;
  for (Index j = 0; j < nv; ++j) {
    if (active[j] == 1) warm_lower_.push_back(j);
    if (active[j] == 2) warm_upper_.push_back(j);
  }
}

const WeightedOutcome& Weighted::solve(const HardRows& hard, const LevelRows& rows) {
  const Index nv = hard.lb.size();
  const Index mi = rows.Ai.rows();
  normal_equations(rows);
  // Only the box: the previous step's active bounds are tried first (warm_box_solve).
  const bool box_only = hard.E.rows() == 0 && hard.C.rows() == 0 && mi == 0;
  if (box_only && warm_box_solve(hard)) {
    out_.used_qp = true;
    out_.status = QpStatus::kOptimal;
    clip_to_box(out_.v, hard.lb, hard.ub, tolerance_);
    return finish(hard);
  }
  const MatrixXd& A = Aw_;
  const VectorXd& b = bw_;
  const bool factored = factor(A, b);
  if (hard.E.rows()) {
    // Rows of E divided by their norms (a zero row keeps its d: a conflict if d ≠ 0).
    E_ = hard.E;
    d_ = hard.d;
    for (Index i = 0; i < E_.rows(); ++i) {
      const double norm = E_.row(i).norm();
      if (norm > 0.0 && std::isfinite(norm)) {
        E_.row(i) /= norm;
        d_(i) /= norm;
      }
    }
  }
  out_.used_qp = false;
  out_.status = QpStatus::kOptimal;
  bool done = false;
  if (try_closed_form_ && factored && closed_form(hard)) {
    double over = excess(out_.v, hard.lb, hard.ub);
    if (hard.C.rows()) over = std::max(over, excess(hard.C * out_.v, hard.l, hard.u));
    if (mi) over = std::max(over, excess(rows.Ai * out_.v, rows.li, rows.ui));
    done = over <= 0.0;
  }
  if (!done) {
    // Variables (v, s): the slacks of the inequality rows are free, weighted by c².
    // The QP starts from H's Cholesky factor: J = blockdiag(L⁻ᵀ, 1/c), x₀ = (−H⁻¹g, 0).
    if (!factored) {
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
    if (by_qr_) {
      J0_.topLeftCorner(nv, nv) = Rinv_;
    } else {
      J0_.topLeftCorner(nv, nv).setIdentity();
      llt_.matrixU().solveInPlace(J0_.topLeftCorner(nv, nv));
    }
    // Inequality rows divided by their norms n (the same sides in units of a unit row),
    // their slacks s/n costed (c n)²: the same QP, whatever scale the task wrote.
    VectorXd norms(ms);
    for (Index k = 0; k < ms; ++k) {
      const double norm = rows.Ai.row(kept[k]).norm();
      norms(k) = norm > 0.0 && std::isfinite(norm) ? norm : 1.0;
      const double c = rows.ci(kept[k]) * norms(k);
      J0_(nv + k, nv + k) = 1.0 / std::sqrt(std::max(c * c, damping_));
    }
    x0_.setZero(n);
    x0_.head(nv) = xu_;
    VectorXd lb = VectorXd::Constant(n, -kInf), ub = VectorXd::Constant(n, kInf);
    lb.head(nv) = hard.lb;
    ub.head(nv) = hard.ub;
    MatrixXd E = MatrixXd::Zero(E_.rows() * (hard.E.rows() > 0), n);
    if (hard.E.rows()) E.leftCols(nv) = E_;
    const VectorXd d = hard.E.rows() ? d_ : VectorXd(hard.d);
    MatrixXd C = MatrixXd::Zero(mc + ms, n);
    VectorXd l(mc + ms), u(mc + ms);
    for (Index k = 0; k < mc; ++k) {
      const double norm = hard.C.row(hard_kept[k]).norm();
      const double s = norm > 0.0 && std::isfinite(norm) ? norm : 1.0;
      C.row(k).head(nv) = hard.C.row(hard_kept[k]) / s;
      l(k) = hard.l(hard_kept[k]) / s;
      u(k) = hard.u(hard_kept[k]) / s;
    }
    for (Index k = 0; k < ms; ++k) {
      C.row(mc + k).head(nv) = rows.Ai.row(kept[k]) / norms(k);
      C(mc + k, nv + k) = -1.0;
      l(mc + k) = rows.li(kept[k]) / norms(k);
      u(mc + k) = rows.ui(kept[k]) / norms(k);
    }
    const MatrixXd none(0, 0);
    const VectorXd empty(0);
    QpData qp{none, empty, E, d, C, l, u, lb, ub, false};
    qp.factor = &J0_;
    qp.x0 = &x0_;
    out_.status = qp_.solve(qp, QpSettings{}, qp_result_);
    // An "optimal" answer that breaks the (equilibrated) rows or the box past the
    // tolerance is rounding gone wrong on an ill-conditioned QP: retried as a failure.
    const auto broken = [&](const VectorXd& x) {
      const double scale = 1.0 + (x.size() ? x.head(nv).cwiseAbs().maxCoeff() : 0.0);
      double over = excess(x.head(nv), hard.lb, hard.ub);
      if (C.rows()) over = std::max(over, unit_excess(C, x, l, u));
      return over > 10.0 * tolerance_ * scale;
    };
    const bool first_broken = out_.status == QpStatus::kOptimal && broken(qp_result_.x);
    if ((out_.status != QpStatus::kOptimal || first_broken) && n > 0) {
      // Once more with the curvatures compressed to a spread of 1e12 (see
      // Cascade::solve_level_qp_or_keep): what weighs below that is rounding here.
      Eigen::JacobiSVD<MatrixXd> svd(J0_, Eigen::ComputeFullU);
      VectorXd sv = svd.singularValues();
      const double cap = 1e6 * sv.minCoeff();
      if (sv.maxCoeff() > cap && cap > 0.0) {
        J0_ = svd.matrixU() * sv.cwiseMin(cap).asDiagonal();
        const VectorXd first_x = qp_result_.x;
        const QpStatus retry = qp_.solve(qp, QpSettings{}, qp_result_);
        if (retry == QpStatus::kOptimal && !broken(qp_result_.x)) {
          out_.status = retry;
        } else if (first_broken) {
          qp_result_.x = first_x;  // the checks below report it; the caller falls back
        }
      }
    }
    if (out_.status != QpStatus::kOptimal) return out_;
    out_.v = qp_result_.x.head(nv);
    out_.used_qp = true;
    clip_to_box(out_.v, hard.lb, hard.ub, tolerance_);
  }
  if (box_only) {
    remember_active_bounds(hard);
  } else {
    warm_lower_.clear();
    warm_upper_.clear();
  }
  return finish(hard);
}

const WeightedOutcome& Weighted::finish(const HardRows& hard) {
  const Index nv = hard.lb.size();
  out_.violation = excess(out_.v, hard.lb, hard.ub);
  if (hard.C.rows()) {
    out_.violation = std::max(out_.violation, unit_excess(hard.C, out_.v, hard.l, hard.u));
  }
  // Per unit row norm as well (E_, d_: the rows divided by their norms).
  out_.eq_violation = hard.E.rows() ? (E_ * out_.v - d_).cwiseAbs().maxCoeff() : 0.0;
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
