#include "kernel/cascade.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernel/bounds.hpp"

namespace taskqp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Signed slack s of least magnitude with lo ≤ w − s ≤ hi.
VectorXd signed_violation(const VectorXd& w, const VectorRef& lo, const VectorRef& hi) {
  VectorXd s = VectorXd::Zero(w.size());
  for (Index i = 0; i < w.size(); ++i) {
    if (w(i) > hi(i)) s(i) = w(i) - hi(i);
    if (w(i) < lo(i)) s(i) = w(i) - lo(i);
  }
  return s;
}

double abs_max(const VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; }

}  // namespace

void Cascade::reset(const HardRows& hard) {
  nv_ = hard.lb.size();
  v_.setZero(nv_);
  z_identity_ = true;
  Z_ = nullptr;
  level_ = 0;
  lb_ = hard.lb;
  ub_ = hard.ub;
  bounded_.clear();
  for (Index j = 0; j < nv_; ++j) {
    if (lb_(j) > -kInf || ub_(j) < kInf) bounded_.push_back(j);
  }
  nh_ = 0;
}

double Cascade::violation_at(const VectorXd& v, const RowMatrixRef* Ai, const VectorRef* li,
                             const VectorRef* ui) const {
  double worst = excess(v, lb_, ub_);
  if (nh_) {
    const VectorXd w = Ch_.topRows(nh_) * v;
    worst = std::max(worst, excess(w, lh_.head(nh_), uh_.head(nh_)));
  }
  if (Ai && Ai->rows()) {
    const VectorXd w = (*Ai) * v;
    worst = std::max(worst, excess(w, *li, *ui));
  }
  return worst;
}

void Cascade::drop_unbinding_rows(const RowMatrixRef& A, const VectorRef& l,
                                  const VectorRef& u, const VectorRef& c,
                                  BoundedRows& out) const {
  out.index = binding_rows(A, l, u, lb_, ub_);
  const Index k = static_cast<Index>(out.index.size());
  out.A.resize(k, A.cols());
  out.l.resize(k);
  out.u.resize(k);
  out.c.resize(k);
  out.norm.resize(k);
  for (Index j = 0; j < k; ++j) {
    const Index i = out.index[j];
    const double norm = A.row(i).norm();
    const double s = norm > 0.0 && std::isfinite(norm) ? norm : 1.0;
    out.norm(j) = s;
    out.A.row(j) = A.row(i) / s;
    out.l(j) = l(i) / s;  // ±inf stays ±inf
    out.u(j) = u(i) / s;
    out.c(j) = c(i) * s;
  }
}

// E v = d with each row divided by its norm: the same solutions, and the level split's
// truncation at eps then never drops a hard equality because the task wrote it small.
// A zero row with d = 0 holds at every v and is left out; one with d ≠ 0 is kept, so
// that the hard level's residual shows the conflict.
static void equilibrate_equalities(const RowMatrixRef& E, const VectorRef& d, MatrixXd& En,
                                   VectorXd& dn) {
  En.resize(E.rows(), E.cols());
  dn.resize(E.rows());
  Index k = 0;
  for (Index i = 0; i < E.rows(); ++i) {
    const double norm = E.row(i).norm();
    if (norm == 0.0 && d(i) == 0.0) continue;
    const double s = norm > 0.0 && std::isfinite(norm) ? norm : 1.0;
    En.row(k) = E.row(i) / s;
    dn(k) = d(i) / s;
    ++k;
  }
  En.conservativeResize(k, E.cols());
  dn.conservativeResize(k);
}

// Every hard row in the coordinates x of v = v* + B x, then the level's rows
// li ≤ Ai v − s ≤ ui with slack columns (eq-l-4; without them when with_slacks is
// false, so that li ≤ Ai v ≤ ui is hard). Overshoot of v* that is only
// rounding of the levels above is forgiven, so x = 0 stays feasible; rows the
// level cannot move are dropped unless x = 0 breaks them (a real conflict).
void Cascade::constraints_in(const MatrixXd& B, const RowMatrixRef* Ai, const VectorRef* li,
                             const VectorRef* ui, bool with_slacks) {
  const Index r = B.cols();
  const Index mi = Ai ? Ai->rows() : 0;
  const Index ns = with_slacks ? mi : 0;
  const Index nb = static_cast<Index>(bounded_.size());
  const Index m = nb + nh_ + mi;
  w_->Cq.resize(m, r + ns);
  w_->lq.resize(m);
  w_->uq.resize(m);
  if (ns) w_->Cq.rightCols(ns).setZero();
  for (Index k = 0; k < nb; ++k) {
    const Index j = bounded_[k];
    w_->Cq.row(k).head(r) = B.row(j);
    w_->lq(k) = lb_(j) - v_(j);
    w_->uq(k) = ub_(j) - v_(j);
  }
  if (nh_) {
    w_->Cq.block(nb, 0, nh_, r).noalias() = Ch_.topRows(nh_) * B;
    const VectorXd w = Ch_.topRows(nh_) * v_;
    w_->lq.segment(nb, nh_) = lh_.head(nh_) - w;
    w_->uq.segment(nb, nh_) = uh_.head(nh_) - w;
  }
  if (mi) {
    const Index s = nb + nh_;
    w_->Cq.block(s, 0, mi, r).noalias() = (*Ai) * B;
    if (ns) w_->Cq.block(s, r, mi, mi).diagonal().setConstant(-1.0);
    const VectorXd w = (*Ai) * v_;
    w_->lq.segment(s, mi) = *li - w;
    w_->uq.segment(s, mi) = *ui - w;
  }
  const double slop = std::max(1e-9, settings_.tolerance) * (1.0 + abs_max(v_));
  for (Index i = 0; i < m; ++i) {
    if (w_->lq(i) <= slop) w_->lq(i) = std::min(w_->lq(i), 0.0);
    if (w_->uq(i) >= -slop) w_->uq(i) = std::max(w_->uq(i), 0.0);
  }
  const VectorXd norms2 = w_->Cq.rowwise().squaredNorm();
  const double floor = m ? 1e-10 * (1.0 + std::sqrt(norms2.maxCoeff())) : 0.0;
  w_->mq = 0;
  for (Index i = 0; i < m; ++i) {
    bool keep = norms2(i) > floor * floor || w_->lq(i) > 0.0 || w_->uq(i) < 0.0;
    if (i >= nb) keep = keep && (w_->lq(i) > -kInf || w_->uq(i) < kInf);
    if (!keep) continue;
    if (w_->mq != i) {
      w_->Cq.row(w_->mq) = w_->Cq.row(i);
      w_->lq(w_->mq) = w_->lq(i);
      w_->uq(w_->mq) = w_->uq(i);
    }
    ++w_->mq;
  }
}

// The level QP from its factor w_->J0 and minimiser w_->x0 (eq-l-4); one retry with
// every side widened by 1e-12 (relative) when x = 0 is feasible, which lifts an
// exactly degenerate vertex far below any tolerance.
bool Cascade::solve_level_qp() {
  const MatrixXd none(0, 0);
  const VectorXd empty(0);
  const Index n = w_->x0.size();
  const MatrixXd no_rows(0, n);
  // Sides broken by less than this count as held. Steps along directions weighted
  // only by μ carry rounding of order 1/√μ times the data's, so where the first try
  // met a degenerate vertex the last one accepts 1e-9 (what the result is checked to).
  constexpr double kTolerance[3] = {1e-11, 1e-11, 1e-9};
  QpSettings qs;
  for (int attempt = 0; attempt < 3; ++attempt) {
    qs.feasibility_tolerance = kTolerance[attempt];
    QpData qp{none, empty, no_rows, empty, w_->Cq.topRows(w_->mq), w_->lq.head(w_->mq), w_->uq.head(w_->mq),
              empty, empty, false};
    qp.factor = &w_->J0;
    qp.x0 = &w_->x0;
    if (w_->qp.solve(qp, qs, w_->result) == QpStatus::kOptimal) return true;
    if (attempt > 0) continue;  // the sides are widened once, on the first failure
    const bool zero_feasible =
        (w_->lq.head(w_->mq).array() <= 0.0).all() && (w_->uq.head(w_->mq).array() >= 0.0).all();
    if (!zero_feasible) break;  // a real conflict: no retry hides it
    const double widen = 1e-12 * (1.0 + abs_max(v_));
    w_->lq.head(w_->mq).array() -= widen;
    w_->uq.head(w_->mq).array() += widen;
  }
  out_.status = w_->result.status;
  return false;
}

bool Cascade::solve_level_qp_or_keep(const VectorXd& known, LevelOutcome& out) {
  if (solve_level_qp()) return true;
  const QpStatus first = out_.status;
  // J J ᵀ = H⁻¹: singular values of J past 1e6 times the smallest are curvatures below
  // 1e-12 of the largest, which weigh nothing at the level's scale; raised to that floor
  // they no longer drown the rows' normals in rounding.
  const Index n = w_->J0.rows();
  if (n > 0) {
    Eigen::JacobiSVD<MatrixXd> svd(w_->J0, Eigen::ComputeFullU);
    VectorXd s = svd.singularValues();
    const double cap = 1e6 * s.minCoeff();
    if (s.maxCoeff() > cap && cap > 0.0) {
      s = s.cwiseMin(cap);
      w_->J0 = svd.matrixU() * s.asDiagonal();
      out_.status = QpStatus::kOptimal;
      if (solve_level_qp()) return true;
    }
  }
  // Does the known point keep every side (up to what constraints_in forgives)?
  // Not on the hard level with nonzero known slacks: kept, they would read as a
  // conflict that no solve established.
  const bool slack_free = known.size() == 0 || known.cwiseAbs().maxCoeff() == 0.0;
  if (settings_.keep_known_on_failure && known.size() == n && (!in_hard_level_ || slack_free)) {
    const Index m = w_->mq;
    const VectorXd w = w_->Cq.topRows(m) * known;
    const double slop = std::max(1e-9, settings_.tolerance) * (1.0 + abs_max(v_));
    bool keeps = true;
    for (Index i = 0; i < m && keeps; ++i) {
      const double norm = std::max(w_->Cq.row(i).norm(), 1e-300);
      keeps = (w_->lq(i) - w(i)) / norm <= slop && (w(i) - w_->uq(i)) / norm <= slop;
    }
    if (keeps) {
      w_->result.x = known;
      out.unsolved = true;
      out.qp_status = first;
      out_.status = QpStatus::kOptimal;
      return true;
    }
  }
  out_.status = first;
  return false;
}

Cascade::Workspace& Cascade::workspace(size_t k) {
  if (workspaces_.size() <= k) workspaces_.resize(k + 1);
  return workspaces_[k];
}

// Lower levels keep a level's optimal slacks: li + s ≤ Ai v ≤ ui + s.
void Cascade::keep_rows(const BoundedRows& rows, const VectorXd& slack) {
  const Index mi = rows.A.rows();
  if (Ch_.rows() < nh_ + mi || Ch_.cols() != nv_) {
    Ch_.conservativeResize(std::max<Index>(2 * (nh_ + mi), 16), nv_);
    lh_.conservativeResize(Ch_.rows());
    uh_.conservativeResize(Ch_.rows());
  }
  Ch_.middleRows(nh_, mi) = rows.A;
  for (Index i = 0; i < mi; ++i) {
    const double pad = 1e-10 * (1.0 + std::abs(slack(i)));
    lh_(nh_ + i) = rows.l(i) > -kInf ? rows.l(i) + slack(i) - pad : -kInf;
    uh_(nh_ + i) = rows.u(i) < kInf ? rows.u(i) + slack(i) + pad : kInf;
  }
  nh_ += mi;
}

// A level made of inequality rows only, first without slacks: min ½ μ‖y‖² with
// li ≤ Ai (v* + B y) ≤ ui hard. Where a y keeps every row, zero slack is the level's
// optimum of eq-l-4 and the QP is r variables instead of r + mi; where none does,
// the caller solves eq-l-4 with the slacks.
bool Cascade::slack_free_qp(const RowMatrixRef& Ai, const VectorRef& li, const VectorRef& ui) {
  const Index r = w_->B.cols();
  const double mu = settings_.mu * std::max(w_->split.scale, 1.0);
  w_->J0.setZero(r, r);
  w_->J0.diagonal().setConstant(1.0 / std::sqrt(mu));
  w_->x0.setZero(r);
  constraints_in(w_->B, &Ai, &li, &ui, false);
  if (solve_level_qp()) return true;
  out_.status = QpStatus::kOptimal;  // not a failure: the slacks are needed
  return false;
}

// The first level's split (Z = I) on the columns S of A that are not all zero: a level
// often leaves whole joints out of its rows (the soles do not move the arms), and zero
// columns add nothing to its row space. A_S (m x |S|) is split as in step() and its
// B_S embedded in the rows S: B = [B_S's columns; then e_j, j ∉ S], the level's
// directions first. The same freedom and closed-form step as the split of A, at the
// cost of |S| columns instead of nv. False (nothing done) when every column is used.
bool Cascade::split_used_columns(const MatrixXd& A, const VectorXd& b) {
  used_.clear();
  for (Index j = 0; j < nv_; ++j) {
    if ((A.col(j).array() != 0.0).any()) used_.push_back(j);
  }
  const Index ns = static_cast<Index>(used_.size());
  if (ns == 0 || ns == nv_) return false;
  M_.resize(A.rows(), ns);
  for (Index k = 0; k < ns; ++k) M_.col(k) = A.col(used_[k]);
  c_.noalias() = b - A * v_;
  w_->splitter.split(M_, c_, settings_.eps, settings_.lam2, w_->split);
  if (!w_->split.rotate) {
    Bs_.setIdentity(ns, ns);
  } else if (w_->split.reflectors != nullptr) {
    Bs_ = w_->split.reflectors->householderQ();
  } else {
    Bs_ = w_->split.Q;
  }
  w_->B.setZero(nv_, nv_);
  for (Index k = 0; k < ns; ++k) {
    for (Index a = 0; a < ns; ++a) w_->B(used_[a], k) = Bs_(a, k);
  }
  Index col = ns, next = 0;
  for (Index j = 0; j < nv_; ++j) {
    if (next < ns && used_[next] == j) {
      ++next;
    } else {
      w_->B(j, col++) = 1.0;
    }
  }
  return true;
}

bool Cascade::step(const MatrixXd& A, const VectorXd& b, const BoundedRows& rows,
                   LevelOutcome& out, Index slack_start) {
  const RowMatrixRef Ai(rows.A);
  const VectorRef li(rows.l), ui(rows.u), ci(rows.c);
  w_ = &workspace(level_++);
  const Index r = z_identity_ ? nv_ : Z_->cols();
  const Index m = A.rows();
  const Index mi = Ai.rows();
  Index p = 0;
  w_->split.scale = 1.0;
  if (m && r && z_identity_ && split_used_columns(A, b)) {
    p = w_->split.p;
  } else if (m && r) {
    c_.noalias() = b - A * v_;
    if (z_identity_) {
      w_->splitter.split(A, c_, settings_.eps, settings_.lam2, w_->split);
    } else {
      M_.noalias() = A * *Z_;
      w_->splitter.split(M_, c_, settings_.eps, settings_.lam2, w_->split);
    }
    p = w_->split.p;
    if (!w_->split.rotate) {
      w_->B = z_identity_ ? MatrixXd::Identity(nv_, nv_) : *Z_;
    } else if (w_->split.reflectors != nullptr && z_identity_) {
      // B = Q, formed from its reflectors (which skips the identity's zeros).
      w_->B = w_->split.reflectors->householderQ();
    } else if (w_->split.reflectors != nullptr) {
      // B = Z Q with Q's m reflectors applied to Z from the right (4 n r m flops).
      w_->B = *Z_;
      w_->B.applyOnTheRight(w_->split.reflectors->householderQ());
    } else if (z_identity_) {
      w_->B = w_->split.Q;
    } else {
      w_->B.noalias() = *Z_ * w_->split.Q;
    }
  } else {
    w_->B = z_identity_ ? MatrixXd::Identity(nv_, nv_) : *Z_;
  }
  out.rank = static_cast<int>(p);
  VectorXd v_try = v_;
  if (p) v_try.noalias() += w_->B.leftCols(p) * w_->split.t;
  const bool accepted =
      settings_.fast_path &&
      violation_at(v_try, &Ai, &li, &ui) <= settings_.feasibility_tolerance;
  VectorXd slack = VectorXd::Zero(mi);
  if (accepted) {
    v_ = v_try;
  } else if (r == 0) {
    if (mi) slack = signed_violation(Ai * v_, li, ui);
  } else if (m == 0 && mi && slack_free_qp(Ai, li, ui)) {
    v_.noalias() += w_->B * w_->result.x;
    out.used_qp = true;
    ++out_.qp_calls;
  } else {
    // eq-l-4 in (y, s): H = blockdiag(H₁₁, μ I, diag(max(c², μ))), minimiser (t, 0, 0).
    const Index n = r + mi;
    const double mu = settings_.mu * std::max(w_->split.scale, 1.0);
    w_->J0.setZero(n, n);
    w_->J0.topLeftCorner(p, p) = w_->split.F;
    for (Index i = p; i < r; ++i) w_->J0(i, i) = 1.0 / std::sqrt(mu);
    for (Index i = 0; i < mi; ++i) w_->J0(r + i, r + i) = 1.0 / std::sqrt(std::max(ci(i) * ci(i), mu));
    w_->x0.setZero(n);
    w_->x0.head(p) = w_->split.t;
    constraints_in(w_->B, &Ai, &li, &ui);
    // Known to keep every side: y = 0 (v* itself) with the slacks its rows need there.
    VectorXd known = VectorXd::Zero(n);
    if (mi) known.tail(mi) = signed_violation(Ai * v_, li, ui);
    if (!solve_level_qp_or_keep(known, out)) return false;
    v_.noalias() += w_->B * w_->result.x.head(r);
    slack = w_->result.x.tail(mi);
    out.used_qp = true;
    ++out_.qp_calls;
  }
  if (mi) {
    keep_rows(rows, slack);
    out.slack = ci.cwiseProduct(slack).norm();
    for (Index i = 0; i < mi; ++i) {
      out_.slacks(slack_start + rows.index[i]) = slack(i) * rows.norm(i);
    }
  }
  if (!(z_identity_ && p == 0)) {
    w_->Z = w_->B.rightCols(r - p);
    Z_ = &w_->Z;
    z_identity_ = false;
  }
  out.freedom = static_cast<int>(r - p);
  return true;
}

// Leftover freedom to the smallest velocity (eq-l-5), as the closed form does.
bool Cascade::minimum_norm() {
  const Index r = z_identity_ ? nv_ : Z_->cols();
  if (r == 0) return true;
  w_ = &workspace(level_++);
  const MatrixXd Zm = z_identity_ ? MatrixXd::Identity(nv_, nv_) : *Z_;
  const VectorXd w = Zm.transpose() * v_;
  const VectorXd v_try = v_ - Zm * w;
  if (settings_.fast_path && violation_at(v_try, nullptr, nullptr, nullptr) <=
                                 settings_.feasibility_tolerance) {
    v_ = v_try;
    return true;
  }
  constraints_in(Zm, nullptr, nullptr, nullptr);
  w_->J0.setIdentity(r, r);  // H = I, g = Zᵀv: minimiser −Zᵀv
  w_->x0 = -w;
  LevelOutcome last;
  if (!solve_level_qp_or_keep(VectorXd::Zero(r), last)) return false;
  v_.noalias() += Zm * w_->result.x;
  ++out_.qp_calls;
  return true;
}

// Hard inequality rows with no hard equalities are most often feasible, and then
// the hard level's least slack is zero: the rows can go straight into the rows every
// level keeps, with no QP of their own. The cascade is run so first; if a level's
// QP then fails or the answer breaks a hard row, the rows may conflict, and the
// cascade runs again with the hard level solved first (its slacks, eq-l-4).
const CascadeOutcome& Cascade::solve(const HardRows& hard, const std::vector<LevelRows>& levels) {
  if (hard.E.rows() == 0 && hard.C.rows() > 0) {
    run(hard, levels, false);
    const double scale = 1.0 + (out_.v.size() ? out_.v.cwiseAbs().maxCoeff() : 0.0);
    if (out_.failed_level < 0 && out_.violation <= settings_.tolerance * scale) return out_;
  }
  run(hard, levels, true);
  return out_;
}

void Cascade::run(const HardRows& hard, const std::vector<LevelRows>& levels, bool hard_first) {
  reset(hard);
  out_.levels.clear();
  out_.qp_calls = 0;
  out_.status = QpStatus::kOptimal;
  out_.failed_level = -1;
  out_.violation = 0.0;
  Index total = hard.C.rows();
  for (const LevelRows& level : levels) total += level.Ai.rows();
  out_.slacks.setZero(total);
  Index slack_start = 0;
  if (bounded_rows_.size() < levels.size() + 1) bounded_rows_.resize(levels.size() + 1);
  if (hard.E.rows() || hard.C.rows()) {
    LevelOutcome o;
    const VectorXd ones = VectorXd::Ones(hard.C.rows());
    drop_unbinding_rows(hard.C, hard.l, hard.u, ones, bounded_rows_[0]);
    if (!hard_first) {
      keep_rows(bounded_rows_[0], VectorXd::Zero(bounded_rows_[0].A.rows()));
      o.freedom = static_cast<int>(nv_);
    } else {
      if (settings_.equilibrate_equalities) {
        equilibrate_equalities(hard.E, hard.d, En_, dn_);
      } else {
        En_ = hard.E;
        dn_ = hard.d;
      }
      in_hard_level_ = true;
      const bool ok = step(En_, dn_, bounded_rows_[0], o, 0);
      in_hard_level_ = false;
      if (!ok) {
        out_.failed_level = 0;
        out_.v = v_;
        return;
      }
    }
    o.residual = (hard.E * v_ - hard.d).norm();
    out_.levels.push_back(o);
    slack_start = hard.C.rows();
  }
  const size_t first = out_.levels.size();
  for (size_t k = 0; k < levels.size(); ++k) {
    const LevelRows& level = levels[k];
    LevelOutcome o;
    Aw_.noalias() = level.w.asDiagonal() * level.A;  // diag(w) A, w ∘ b
    bw_ = level.w.cwiseProduct(level.b);
    drop_unbinding_rows(level.Ai, level.li, level.ui, level.ci, bounded_rows_[k + 1]);
    if (!step(Aw_, bw_, bounded_rows_[k + 1], o, slack_start)) {
      out_.failed_level = static_cast<int>(out_.levels.size());
      out_.v = v_;
      return;
    }
    slack_start += level.Ai.rows();
    out_.levels.push_back(o);
  }
  if (!minimum_norm()) {
    out_.failed_level = static_cast<int>(out_.levels.size());
    out_.v = v_;
    return;
  }
  for (size_t k = 0; k < levels.size(); ++k) {
    const LevelRows& level = levels[k];
    out_.levels[first + k].residual = level.w.cwiseProduct(level.A * v_ - level.b).norm();
  }
  // Rounding of v = v* + B x (of order ε max|v|) may leave an entry past a side of the
  // box by far less than the tolerance, which is a lot for a side of 1e-9: such entries
  // are put on their side. A larger excess is left for the check to report.
  clip_to_box(v_, lb_, ub_, settings_.tolerance);
  // The final check of the original hard rows (not the slack-shifted ones).
  double worst = excess(v_, lb_, ub_);
  if (hard.C.rows()) worst = std::max(worst, unit_excess(hard.C, v_, hard.l, hard.u));
  out_.violation = worst;
  out_.v = v_;
}

}  // namespace taskqp
