#include "step/solvers.hpp"

namespace taskqp {

void CascadeDeleter::operator()(Cascade* p) const { delete p; }
void WeightedDeleter::operator()(Weighted* p) const { delete p; }

CascadePtr make_cascade(const CascadeSettings& settings) {
  return CascadePtr(new Cascade(settings));
}

WeightedPtr make_weighted(double damping, double tolerance, bool fast_path) {
  return WeightedPtr(new Weighted(damping, tolerance, fast_path));
}

void level_residuals(const LevelRows& all, const VectorXd& v, const int64_t* offsets,
                     size_t levels, double* out) {
  const VectorXd r = all.w.cwiseProduct(all.A * v - all.b);
  for (size_t k = 0; k < levels; ++k) {
    out[k] = r.segment(offsets[k], offsets[k + 1] - offsets[k]).norm();
  }
}

}  // namespace taskqp
