// Goldfarb–Idnani dual active set (see qp.hpp). Notation of docs/theory, "The kernel's QP":
// constraints are one-sided, nᵀx ≥ β; J Jᵀ = H⁻¹ with Jᵀ N_A = [R; 0] for the active
// normals N_A; the primal step direction is z = J₂ J₂ᵀ n and the change of the
// active multipliers r = R⁻¹ J₁ᵀ n (eq-gi-1); a full step t₂ = −s(x)/(zᵀn) makes the
// chosen side hold, a partial step t₁ = min uⱼ/rⱼ (rⱼ > 0) stops where a multiplier
// would turn negative (eq-gi-2).
#include "kernel/qp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace taskqp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// (c, s) with c a + s b = hypot(a, b) and −s a + c b = 0.
inline void givens(double a, double b, double& c, double& s) {
  const double h = std::hypot(a, b);
  if (h == 0.0) {
    c = 1.0;
    s = 0.0;
    return;
  }
  c = a / h;
  s = b / h;
}

// Columns (i, j) of M become (c Mᵢ + s Mⱼ, −s Mᵢ + c Mⱼ).
inline void rotate_columns(MatrixXd& M, Index i, Index j, double c, double s) {
  for (Index k = 0; k < M.rows(); ++k) {
    const double a = M(k, i);
    const double b = M(k, j);
    M(k, i) = c * a + s * b;
    M(k, j) = -s * a + c * b;
  }
}

bool all_finite(const VectorRef& v) { return v.allFinite(); }

bool sides_ordered(const VectorRef& lo, const VectorRef& hi) {
  for (Index i = 0; i < lo.size(); ++i) {
    if (std::isnan(lo(i)) || std::isnan(hi(i)) || lo(i) > hi(i)) return false;
  }
  return true;
}

}  // namespace

const char* status_name(QpStatus status) {
  switch (status) {
    case QpStatus::kOptimal:
      return "optimal";
    case QpStatus::kInfeasible:
      return "infeasible";
    case QpStatus::kMaxIterations:
      return "maximum iterations reached";
    case QpStatus::kNotConvex:
      return "Hessian not positive definite";
    case QpStatus::kInvalid:
      return "invalid problem data";
  }
  return "unknown";
}

bool DualActiveSetQp::initialise(const QpData& qp) {
  n_ = qp.factor != nullptr ? qp.x0->size() : qp.g.size();
  q_ = 0;
  active_.clear();
  iterations_ = 0;
  x_.resize(n_);
  mult_.setZero(n_ + 1);
  R_.resize(n_, n_);
  if (qp.factor != nullptr) {
    J_ = *qp.factor;
    x_ = *qp.x0;
    return J_.allFinite() && x_.allFinite();
  }
  if (qp.h_diagonal) {
    J_.setZero(n_, n_);
    for (Index i = 0; i < n_; ++i) {
      const double h = qp.H(i, i);
      if (!(h > 0.0)) return false;
      J_(i, i) = 1.0 / std::sqrt(h);
      x_(i) = -qp.g(i) / h;
    }
    return true;
  }
  Eigen::LLT<MatrixXd> llt(qp.H);
  if (llt.info() != Eigen::Success) return false;
  // J = L⁻ᵀ, so that J Jᵀ = (L Lᵀ)⁻¹ = H⁻¹.
  J_.setIdentity(n_, n_);
  llt.matrixU().solveInPlace(J_);
  x_ = -llt.solve(qp.g);
  return x_.allFinite();
}

double DualActiveSetQp::normal_dot(const QpData& qp, const Side& s, const VectorXd& w) const {
  switch (s.kind) {
    case 0:
      return s.sign * qp.A_eq.row(s.index).dot(w);
    case 1:
      return s.sign * qp.C.row(s.index).dot(w);
    default:
      return s.sign * w(s.index);
  }
}

double DualActiveSetQp::side_value(const QpData& qp, const Side& s) const {
  switch (s.kind) {
    case 0:
      return qp.b_eq(s.index);
    case 1:
      return s.sign > 0 ? qp.l(s.index) : -qp.u(s.index);
    default:
      return s.sign > 0 ? qp.lb(s.index) : -qp.ub(s.index);
  }
}

// d = Jᵀn, then z = J₂ d₂ and r = R⁻¹ d₁ (eq-gi-1).
void DualActiveSetQp::project_normal(const QpData& qp, const Side& s) {
  switch (s.kind) {
    case 0:
      d_.noalias() = J_.transpose() * qp.A_eq.row(s.index).transpose();
      break;
    case 1:
      d_.noalias() = J_.transpose() * qp.C.row(s.index).transpose();
      break;
    default:
      d_ = J_.row(s.index).transpose();
  }
  if (s.sign < 0) d_ = -d_;
  const Index free = n_ - q_;
  z_.noalias() = J_.rightCols(free) * d_.tail(free);
  r_ = R_.topLeftCorner(q_, q_).triangularView<Eigen::Upper>().solve(d_.head(q_));
}

// Rotate d₂ onto its first entry (and J with it), so that R grows by one column.
bool DualActiveSetQp::add_active(const Side& s) {
  for (Index j = n_ - 1; j > q_; --j) {
    if (d_(j) == 0.0) continue;
    double c, sn;
    givens(d_(j - 1), d_(j), c, sn);
    d_(j - 1) = c * d_(j - 1) + sn * d_(j);
    d_(j) = 0.0;
    rotate_columns(J_, j - 1, j, c, sn);
  }
  if (std::abs(d_(q_)) <= std::numeric_limits<double>::epsilon() * d_.norm()) return false;
  R_.col(q_).head(q_ + 1) = d_.head(q_ + 1);
  active_.push_back(s);
  ++q_;
  if (s.kind == 1) row_active_[s.index] = s.sign > 0 ? 1 : 2;
  if (s.kind == 2) bound_active_[s.index] = s.sign > 0 ? 1 : 2;
  return true;
}

// Remove the k-th active side: R loses a column and is made triangular again
// by rotations of neighbouring rows, applied to the same columns of J.
void DualActiveSetQp::drop_active(Index k) {
  const Side s = active_[k];
  if (s.kind == 1) row_active_[s.index] = 0;
  if (s.kind == 2) bound_active_[s.index] = 0;
  for (Index j = k; j + 1 < q_; ++j) {
    R_.col(j).head(j + 2) = R_.col(j + 1).head(j + 2);
    mult_(j) = mult_(j + 1);
  }
  active_.erase(active_.begin() + k);
  --q_;
  for (Index j = k; j < q_; ++j) {
    double c, sn;
    givens(R_(j, j), R_(j + 1, j), c, sn);
    for (Index col = j; col < q_; ++col) {
      const double a = R_(j, col);
      const double b = R_(j + 1, col);
      R_(j, col) = c * a + sn * b;
      R_(j + 1, col) = -sn * a + c * b;
    }
    R_(j + 1, j) = 0.0;
    rotate_columns(J_, j, j + 1, c, sn);
  }
}

QpStatus DualActiveSetQp::add_equalities(const QpData& qp) {
  for (Index i = 0; i < qp.b_eq.size(); ++i) {
    const Side s{0, i, 1.0};
    project_normal(qp, s);
    const double beta = side_value(qp, s);
    const double residual = beta - normal_dot(qp, s, x_);
    const double outside = d_.tail(n_ - q_).norm();
    if (outside <= 1e-12 * d_.norm() || outside == 0.0) {
      // In the span of the equalities already held: redundant if consistent.
      const double scale = qp.A_eq.row(i).norm();
      if (std::abs(residual) <= 1e-9 * (scale + std::abs(beta)) + 1e-12) continue;
      return QpStatus::kInfeasible;
    }
    const double t = residual / (outside * outside);
    x_.noalias() += t * z_;
    mult_.head(q_) -= t * r_;
    const double u_new = t;
    if (!add_active(s)) return QpStatus::kInfeasible;
    mult_(q_ - 1) = u_new;
  }
  return QpStatus::kOptimal;
}

// The side broken the most (per unit row norm) beyond the tolerance; false if none.
bool DualActiveSetQp::most_violated(const QpData& qp, const QpSettings& settings, Side& chosen) {
  double worst = 0.0;
  bool found = false;
  const double tol = settings.feasibility_tolerance;
  if (qp.C.rows()) {
    Cx_.noalias() = qp.C * x_;
    for (Index i = 0; i < qp.C.rows(); ++i) {
      if (row_active_[i]) continue;
      const double norm = row_norm_(i);
      const double lo = qp.l(i), hi = qp.u(i);
      if (lo > -kInf) {
        const double gap = (lo - Cx_(i)) / norm - tol * (1.0 + std::abs(lo) / norm);
        if (gap > worst) {
          worst = gap;
          chosen = Side{1, i, 1.0};
          found = true;
        }
      }
      if (hi < kInf) {
        const double gap = (Cx_(i) - hi) / norm - tol * (1.0 + std::abs(hi) / norm);
        if (gap > worst) {
          worst = gap;
          chosen = Side{1, i, -1.0};
          found = true;
        }
      }
    }
  }
  for (Index j = 0; j < qp.lb.size(); ++j) {
    if (bound_active_[j]) continue;
    const double lo = qp.lb(j), hi = qp.ub(j);
    if (lo > -kInf) {
      const double gap = (lo - x_(j)) - tol * (1.0 + std::abs(lo));
      if (gap > worst) {
        worst = gap;
        chosen = Side{2, j, 1.0};
        found = true;
      }
    }
    if (hi < kInf) {
      const double gap = (x_(j) - hi) - tol * (1.0 + std::abs(hi));
      if (gap > worst) {
        worst = gap;
        chosen = Side{2, j, -1.0};
        found = true;
      }
    }
  }
  return found;
}

// Steps of eq-gi-2 until the side p holds and joins the active set.
QpStatus DualActiveSetQp::enforce(const QpData& qp, const QpSettings& settings, const Side& p,
                                  int& budget) {
  double u_p = 0.0;  // multiplier p gathers on its way in
  while (true) {
    if (--budget < 0) return QpStatus::kMaxIterations;
    ++iterations_;
    project_normal(qp, p);
    // Partial step: the first active inequality whose multiplier reaches zero.
    double t1 = kInf;
    Index blocking = -1;
    for (Index j = 0; j < q_; ++j) {
      if (active_[j].kind == 0 || r_(j) <= 0.0) continue;
      const double ratio = mult_(j) / r_(j);
      if (ratio < t1) {
        t1 = ratio;
        blocking = j;
      }
    }
    // Full step: p holds with equality.
    const double outside = d_.tail(n_ - q_).norm();
    const bool dependent =
        outside == 0.0 || outside <= settings.dependence_tolerance * d_.norm();
    double t2 = kInf;
    if (!dependent) {
      const double s_p = normal_dot(qp, p, x_) - side_value(qp, p);
      t2 = std::max(0.0, -s_p) / (outside * outside);
    }
    const double t = std::min(t1, t2);
    if (t == kInf) return QpStatus::kInfeasible;
    mult_.head(q_) -= t * r_;
    u_p += t;
    if (dependent) {  // only the multipliers move: drop the blocking side and retry
      drop_active(blocking);
      continue;
    }
    x_.noalias() += t * z_;
    if (t2 <= t1) {
      if (!add_active(p)) return QpStatus::kInfeasible;
      mult_(q_ - 1) = u_p;
      return QpStatus::kOptimal;
    }
    drop_active(blocking);
  }
}

void DualActiveSetQp::write_multipliers(const QpData& qp, QpResult& out) const {
  out.y.setZero(qp.b_eq.size());
  out.z.setZero(qp.C.rows());
  out.z_box.setZero(qp.lb.size());
  for (Index j = 0; j < q_; ++j) {
    const Side& s = active_[j];
    const double value = -s.sign * mult_(j);  // H x + g = Σ u n  ⇒  the signs of qp.hpp
    if (s.kind == 0) out.y(s.index) = value;
    if (s.kind == 1) out.z(s.index) = value;
    if (s.kind == 2) out.z_box(s.index) = value;
  }
}

QpStatus DualActiveSetQp::solve(const QpData& qp, const QpSettings& settings, QpResult& out) {
  const bool factored = qp.factor != nullptr && qp.x0 != nullptr;
  const Index n = factored ? qp.x0->size() : qp.g.size();
  const bool box = qp.lb.size() > 0;
  out.iterations = 0;
  out.active = 0;
  const bool given_ok = factored ? qp.factor->rows() == n && qp.factor->cols() == n
                                 : qp.H.rows() == n && qp.H.cols() == n && qp.g.size() == n;
  const bool shapes_ok = given_ok &&
                         (qp.A_eq.rows() == 0 || qp.A_eq.cols() == n) &&
                         qp.b_eq.size() == qp.A_eq.rows() &&
                         (qp.C.rows() == 0 || qp.C.cols() == n) && qp.l.size() == qp.C.rows() &&
                         qp.u.size() == qp.C.rows() && (!box || qp.lb.size() == n) &&
                         qp.ub.size() == qp.lb.size();
  if (!shapes_ok || (!factored && (!qp.H.allFinite() || !all_finite(qp.g))) ||
      !qp.A_eq.allFinite() ||
      !all_finite(qp.b_eq) || !qp.C.allFinite() || !sides_ordered(qp.l, qp.u) ||
      !sides_ordered(qp.lb, qp.ub)) {
    out.status = QpStatus::kInvalid;
    return out.status;
  }
  if (!initialise(qp)) {
    out.status = QpStatus::kNotConvex;
    return out.status;
  }
  row_active_.assign(static_cast<size_t>(qp.C.rows()), 0);
  bound_active_.assign(static_cast<size_t>(qp.lb.size()), 0);
  row_norm_.resize(qp.C.rows());
  for (Index i = 0; i < qp.C.rows(); ++i) {
    const double norm = qp.C.row(i).norm();
    row_norm_(i) = norm > 0.0 ? norm : 1.0;  // a zero row keeps its sides' sign as violation
  }
  QpStatus status = add_equalities(qp);
  int budget = settings.max_iterations > 0
                   ? settings.max_iterations
                   : 50 + 5 * static_cast<int>(n + qp.C.rows() + qp.lb.size());
  Side p{};
  while (status == QpStatus::kOptimal && most_violated(qp, settings, p)) {
    status = enforce(qp, settings, p, budget);
  }
  out.x = x_;
  out.status = status;
  out.iterations = iterations_;
  out.active = static_cast<int>(q_);
  write_multipliers(qp, out);
  return status;
}

}  // namespace taskqp
