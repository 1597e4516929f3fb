// One level's split of the remaining freedom (docs/theory, eq-l-1a to eq-l-3).
//
// With M = A Z (the level's weighted rows in the coordinates of the freedom Z,
// m x r) and c = b − A v*, find an orthonormal change of coordinates Q (r x r)
// whose first p columns span the level's retained row space, the unconstrained
// minimiser t (p) of the level's objective in those coordinates, and a factor
// F (p x p) of the inverse of its Hessian there (F Fᵀ = H₁₁⁻¹), which is all the
// level QP needs (it starts from t with J = F).
//
// Truncation is the closed form's: singular values σ ≤ eps are dropped. A
// column-pivoted Householder QR decides it when it can (eq-l-1a): the singular
// values of its R are those of M; if R = [R₁₁ R₁₂; 0 R₂₂] with ‖R₂₂‖_F at
// rounding level and σ_min(R₁₁) ≥ 1/‖R₁₁⁻¹‖_F > eps, then exactly k = dim R₁₁
// singular values exceed eps, and the level keeps the span of its k pivot
// rows (equal to the truncated SVD's up to rounding, since the dropped σ are).
// Otherwise (σ near eps), and whenever damping asks for σ/(σ² + λ²), the SVD
// M = U S Vᵀ decides (eq-l-1b).
#pragma once

#include <Eigen/QR>
#include <Eigen/SVD>

#include "kernel/qp.hpp"

namespace taskqp {

struct LevelSplit {
  bool rotate = true;  // false: Q is the identity (a tall level that takes every direction)
  MatrixXd Q;          // r x r when rotate, unless given by `reflectors`
  // A wide level's Q as the Householder reflectors of its QR (applied, never formed).
  const Eigen::ColPivHouseholderQR<MatrixXd>* reflectors = nullptr;
  Index p = 0;
  MatrixXd F;          // p x p, F Fᵀ = H₁₁⁻¹
  VectorXd t;          // p
  double scale = 1.0;  // ≈ the largest σ² (1 when p = 0), for the regulariser
  bool used_svd = false;
};

class LevelSplitter {
 public:
  // Fills `split` for M (m x r, m > 0, r > 0) and c (m).
  void split(const MatrixXd& M, const VectorXd& c, double eps, double lam2, LevelSplit& split);

 private:
  bool wide_by_qr(const MatrixXd& M, const VectorXd& c, double eps, LevelSplit& split);
  bool tall_by_qr(const MatrixXd& M, const VectorXd& c, double eps, LevelSplit& split);
  void by_svd(const MatrixXd& M, const VectorXd& c, double eps, double lam2, LevelSplit& split);
  Eigen::ColPivHouseholderQR<MatrixXd> pivoted_;
  Eigen::HouseholderQR<MatrixXd> qr_;
  MatrixXd Rinv_;
  MatrixXd L_;     // wide_by_qr's L′ when the level's rank is below its rows
  VectorXd h_, x_;
};

}  // namespace taskqp
