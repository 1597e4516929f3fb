// How far a vector is outside, or inside, two-sided bounds (±inf for a free side).
#pragma once

#include <algorithm>
#include <limits>

#include "qp.hpp"

namespace taskqp {

// Largest amount by which lo ≤ w ≤ hi fails (0 if it holds).
inline double excess(const VectorXd& w, const VectorRef& lo, const VectorRef& hi) {
  double worst = 0.0;
  for (Index i = 0; i < w.size(); ++i) worst = std::max({worst, lo(i) - w(i), w(i) - hi(i)});
  return worst;
}

// Smallest distance of w to a finite side of lo ≤ w ≤ hi (inf if none).
inline double margin(const VectorXd& w, const VectorRef& lo, const VectorRef& hi) {
  double m = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < w.size(); ++i) m = std::min({m, w(i) - lo(i), hi(i) - w(i)});
  return m;
}

}  // namespace taskqp
