// How far a vector is outside, or inside, two-sided bounds (±inf for a free side).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "kernel/qp.hpp"

namespace taskqp {

// Largest amount by which lo ≤ w ≤ hi fails (0 if it holds).
inline double excess(const VectorXd& w, const VectorRef& lo, const VectorRef& hi) {
  double worst = 0.0;
  for (Index i = 0; i < w.size(); ++i) worst = std::max({worst, lo(i) - w(i), w(i) - hi(i)});
  return worst;
}

// Largest amount by which l ≤ C v ≤ u fails per unit row norm (0 if it holds): a row
// written 1e9 times larger is not broken by its rounding, one 1e-9 times smaller is
// not held by any velocity. Zero rows count as they are.
template <typename Rows>
double unit_excess(const Rows& C, const VectorXd& v, const VectorRef& l, const VectorRef& u) {
  double worst = 0.0;
  for (Index i = 0; i < C.rows(); ++i) {
    const double norm = C.row(i).norm();
    const double s = norm > 0.0 && std::isfinite(norm) ? norm : 1.0;
    const double w = C.row(i).dot(v);
    worst = std::max({worst, (l(i) - w) / s, (w - u(i)) / s});
  }
  return worst;
}

// Entries of v past a side of lb ≤ v ≤ ub by at most tolerance (1 + max|v|) are put on
// it: rounding of a sum of large terms, not an answer that breaks the box.
inline void clip_to_box(VectorXd& v, const VectorRef& lb, const VectorRef& ub, double tolerance) {
  if (v.size() == 0) return;
  const double slop = tolerance * (1.0 + v.cwiseAbs().maxCoeff());
  for (Index i = 0; i < v.size(); ++i) {
    if (v(i) < lb(i) && lb(i) - v(i) <= slop) v(i) = lb(i);
    if (v(i) > ub(i) && v(i) - ub(i) <= slop) v(i) = ub(i);
  }
}

// Smallest distance of w to a finite side of lo ≤ w ≤ hi (inf if none).
inline double margin(const VectorXd& w, const VectorRef& lo, const VectorRef& hi) {
  double m = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < w.size(); ++i) m = std::min({m, w(i) - lo(i), hi(i) - w(i)});
  return m;
}

// True if every v in the box lb ≤ v ≤ ub keeps l ≤ a v ≤ u, with room to spare:
// over the box a v spans [Σ min(a_j lb_j, a_j ub_j), Σ max(a_j lb_j, a_j ub_j)],
// zero entries skipped (an unbounded column the row does not use leaves it bounded).
// Such a row binds nothing that the box does not already bind.
template <typename Row>
bool implied_by_box(const Row& a, double l, double u, const VectorRef& lb, const VectorRef& ub) {
  double low = 0.0, high = 0.0;
  for (Index j = 0; j < a.size(); ++j) {
    const double aj = a(j);
    if (aj > 0.0) {
      low += aj * lb(j);
      high += aj * ub(j);
    } else if (aj < 0.0) {
      low += aj * ub(j);
      high += aj * lb(j);
    }
  }
  constexpr double kRoom = 1e-9;  // relative: rounding of a v never reaches a side
  const bool lower_held = l == -std::numeric_limits<double>::infinity() ||
                          low - l >= kRoom * (1.0 + std::abs(l));
  const bool upper_held = u == std::numeric_limits<double>::infinity() ||
                          u - high >= kRoom * (1.0 + std::abs(u));
  return lower_held && upper_held;
}

// Indices of the rows of l ≤ A v ≤ u that can bind within the box lb ≤ v ≤ ub: not
// free (−∞ ≤ a v ≤ ∞) and not kept by every v in the box. The others keep a zero slack
// at any answer, so the QPs leave them out.
template <typename Rows>
std::vector<Index> binding_rows(const Rows& A, const VectorRef& l, const VectorRef& u,
                                const VectorRef& lb, const VectorRef& ub) {
  std::vector<Index> kept;
  for (Index i = 0; i < A.rows(); ++i) {
    const bool free = l(i) == -std::numeric_limits<double>::infinity() &&
                      u(i) == std::numeric_limits<double>::infinity();
    if (!free && !implied_by_box(A.row(i), l(i), u(i), lb, ub)) kept.push_back(i);
  }
  return kept;
}

}  // namespace taskqp
