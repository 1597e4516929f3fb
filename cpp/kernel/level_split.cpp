#include "kernel/level_split.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace taskqp {

namespace {

// R⁻¹ of the leading k x k upper triangle of a packed QR and ‖R⁻¹‖_F (inf if R is
// singular): a triangular solve of the identity, column-major like `packed`, so that
// the inner loops run down contiguous columns.
double inverse_norm(const MatrixXd& packed, Index k, MatrixXd& Rinv) {
  for (Index j = 0; j < k; ++j) {
    if (packed(j, j) == 0.0) return std::numeric_limits<double>::infinity();
  }
  Rinv.setIdentity(k, k);
  packed.topLeftCorner(k, k).triangularView<Eigen::Upper>().solveInPlace(Rinv);
  const double norm = Rinv.norm();
  return std::isfinite(norm) ? norm : std::numeric_limits<double>::infinity();
}

// The same for a lower triangle L (k x k): L⁻¹ and ‖L⁻¹‖_F.
double lower_inverse_norm(const MatrixXd& L, MatrixXd& Linv) {
  const Index k = L.rows();
  for (Index j = 0; j < k; ++j) {
    if (L(j, j) == 0.0) return std::numeric_limits<double>::infinity();
  }
  Linv.setIdentity(k, k);
  L.triangularView<Eigen::Lower>().solveInPlace(Linv);
  const double norm = Linv.norm();
  return std::isfinite(norm) ? norm : std::numeric_limits<double>::infinity();
}

}  // namespace

// eq-l-1a, wide level (m ≤ r): Mᵀ P = Q R. With R₂₂ dropped, Pᵀ M = T Q₁ᵀ with
// T = [R₁₁ R₁₂]ᵀ (m x k), so in y = Qᵀx the objective is ½‖T y₁ − Pᵀc‖²:
// T = Q_T R_T gives F = R_T⁻¹ and t = R_T⁻¹ Q_Tᵀ Pᵀ c (when k = m, T = Rᵀ and
// F = R⁻ᵀ directly).
bool LevelSplitter::wide_by_qr(const MatrixXd& M, const VectorXd& c, double eps,
                               LevelSplit& split) {
  const Index m = M.rows();
  pivoted_.compute(M.transpose());
  const MatrixXd& packed = pivoted_.matrixQR();
  // k: the leading block whose trailing remainder is rounding (column pivoting
  // puts the largest remaining column first, so the remainder shrinks with k).
  const double rounding = 64.0 * std::numeric_limits<double>::epsilon() *
                          std::max(1.0, std::abs(packed(0, 0)));
  Index k = m;
  double tail2 = 0.0;
  while (k > 0) {
    // Row k−1 of R from its diagonal on (below it, `packed` holds reflectors).
    const double add = packed.block(k - 1, k - 1, 1, m - k + 1).squaredNorm();
    if (std::sqrt(tail2 + add) > rounding) break;
    tail2 += add;
    --k;
  }
  if (k == 0) return false;
  if (inverse_norm(packed, k, Rinv_) * eps >= 1.0) return false;
  const VectorXd pc = pivoted_.colsPermutation().transpose() * c;  // Pᵀc
  split.p = k;
  split.used_svd = false;
  split.rotate = true;
  split.scale = packed(0, 0) * packed(0, 0);  // the largest row norm² of M ≤ σ₀²
  split.reflectors = &pivoted_;
  if (k == m) {
    split.F = Rinv_.transpose();
    split.t.noalias() = split.F * pc;
    return true;
  }
  // T = [L; X] with L = R₁₁ᵀ lower triangular and X = R₁₂ᵀ ((m − k) x k): Givens
  // rotations fold each row of X into L from its last column on (row i of L reaches
  // column i, so the rotation of rows (i, x) keeps L lower triangular and zeroes
  // xᵢ), giving T = Q_T [L′; 0] in O((m − k) k²) instead of a QR of T. Then
  // L′ᵀL′ = TᵀT, F = L′⁻¹ (F Fᵀ = (TᵀT)⁻¹) and t = L′⁻¹ (Q_Tᵀ Pᵀc)₁ (least squares).
  L_ = packed.topLeftCorner(k, k).transpose().triangularView<Eigen::Lower>();
  h_ = pc.head(k);
  for (Index row = k; row < m; ++row) {
    x_ = packed.col(row).head(k);  // row `row` of T: column `row` of [R₁₁ R₁₂]
    double eta = pc(row);
    for (Index i = k - 1; i >= 0; --i) {
      if (x_(i) == 0.0) continue;
      const double a = L_(i, i), b = x_(i);
      const double r = std::hypot(a, b);
      const double c = a / r, sn = b / r;
      for (Index j = 0; j < i; ++j) {
        const double lij = L_(i, j), xj = x_(j);
        L_(i, j) = c * lij + sn * xj;
        x_(j) = -sn * lij + c * xj;
      }
      L_(i, i) = r;
      x_(i) = 0.0;
      const double hi = h_(i);
      h_(i) = c * hi + sn * eta;
      eta = -sn * hi + c * eta;
    }
  }
  if (lower_inverse_norm(L_, Rinv_) * eps >= 1.0) return false;
  split.F = Rinv_;
  split.t.noalias() = Rinv_.triangularView<Eigen::Lower>() * h_;
  return true;
}

// eq-l-1a, tall level (m > r) of full column rank: M = Q R takes every
// direction: H = RᵀR, F = R⁻¹, t = R⁻¹ Q₁ᵀ c (least squares).
bool LevelSplitter::tall_by_qr(const MatrixXd& M, const VectorXd& c, double eps,
                               LevelSplit& split) {
  const Index r = M.cols();
  qr_.compute(M);
  if (inverse_norm(qr_.matrixQR(), r, Rinv_) * eps >= 1.0) return false;
  split.p = r;
  split.used_svd = false;
  split.rotate = false;
  split.reflectors = nullptr;
  split.scale = M.rowwise().squaredNorm().maxCoeff();
  split.F = Rinv_;
  const VectorXd qc = qr_.householderQ().transpose() * c;
  split.t.noalias() = Rinv_ * qc.head(r);
  return true;
}

// eq-l-1b: M = U S Vᵀ keeping σ > eps; h = σ² + λ², t = σ ∘ Uᵀc / h (eq-l-2, eq-l-3).
void LevelSplitter::by_svd(const MatrixXd& M, const VectorXd& c, double eps, double lam2,
                           LevelSplit& split) {
  Eigen::JacobiSVD<MatrixXd> svd(M, Eigen::ComputeThinU | Eigen::ComputeFullV);
  const VectorXd& sigma = svd.singularValues();
  Index p = 0;
  while (p < sigma.size() && sigma(p) > eps) ++p;
  split.p = p;
  split.used_svd = true;
  split.rotate = true;
  split.reflectors = nullptr;
  split.Q = svd.matrixV();
  const VectorXd rhs = svd.matrixU().leftCols(p).transpose() * c;  // U_pᵀ c
  const VectorXd s = sigma.head(p);
  const VectorXd h = s.cwiseProduct(s).array() + lam2;
  split.t = s.cwiseProduct(rhs).cwiseQuotient(h);
  split.F = h.cwiseSqrt().cwiseInverse().asDiagonal();
  split.scale = p ? s(0) * s(0) : 1.0;
}

void LevelSplitter::split(const MatrixXd& M, const VectorXd& c, double eps, double lam2,
                          LevelSplit& split) {
  if (lam2 == 0.0) {
    const bool done = M.rows() <= M.cols() ? wide_by_qr(M, c, eps, split)
                                           : tall_by_qr(M, c, eps, split);
    if (done) return;
  }
  by_svd(M, c, eps, lam2, split);
}

}  // namespace taskqp
