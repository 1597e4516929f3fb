// Every task in one QP, combined by its costs (docs/theory, eq-weighted-qp):
//
//     minimise  ½ ‖A v − b‖² + ½ λ ‖v‖² + ½ ‖diag(c) s‖²
//     subject to lb ≤ v ≤ ub,  E v = d,  l ≤ C v ≤ u,  li ≤ Ai v − s ≤ ui
//
// With nothing active the minimiser is the weighted least squares
// v = −H⁻¹g, H = AᵀA + λI, g = −Aᵀb (eq-weighted-closed-form; with E, its KKT system), which
// is returned when it keeps every bound; otherwise the dual active-set QP.
// The compiled twin of taskqp/formulations/weighted.py.
#pragma once

#include "kernel/cascade.hpp"
#include "kernel/qp.hpp"

#include <vector>

namespace taskqp {

struct WeightedOutcome {
  VectorXd v;
  bool used_qp = false;
  QpStatus status = QpStatus::kOptimal;
  double violation = 0.0;  // box and hard rows (per unit row norm) at v
  double eq_violation = 0.0;  // max |E v − d| per unit row norm
  bool touches = false;    // v within tolerance of a box side or hard row side
};

class Weighted {
 public:
  Weighted(double damping, double tolerance, bool fast_path)
      : damping_(damping), tolerance_(tolerance), fast_path_(fast_path),
        try_closed_form_(fast_path) {}
  const WeightedOutcome& solve(const HardRows& hard, const LevelRows& rows);

 private:
  // H = (diag(w) A)ᵀ diag(w) A + λI and g = −(diag(w) A)ᵀ (w ∘ b) into H_, g_ (eq-weighted-closed-form).
  void normal_equations(const LevelRows& rows);
  // The KKT point of eq-weighted-qp with the previous step's active bounds W held
  // (v_W on its sides, the rest free): H_FF v_F = −(g_F + H_FW v_W). Accepted only if it
  // keeps every free side and no held side's multiplier is negative, i.e. only if it is
  // the QP's (unique) minimiser; false leaves the usual path to find it. Box-only QPs.
  bool warm_box_solve(const HardRows& hard);
  // The previous answer's active sides: warm_lower_/warm_upper_ (for warm_box_solve).
  void remember_active_bounds(const HardRows& hard);
  // The answer's checks (violation, touches) and whether to try the closed form next.
  const WeightedOutcome& finish(const HardRows& hard);
  bool closed_form(const HardRows& hard);
  // J with J Jᵀ = H⁻¹ and the unconstrained minimiser −H⁻¹g: from H's Cholesky factor,
  // or, where that fails or is too ill-conditioned to trust (rows of very different
  // scales, e.g. 1e9 beside λ = 1e-9), from the QR of [A; √λ I], whose R is only as
  // ill-conditioned as A itself (H squares it). False if H is singular.
  bool factor(const MatrixXd& A, const VectorXd& b);
  double damping_, tolerance_;
  bool fast_path_, try_closed_form_;
  MatrixXd Aw_;  // diag(w) A
  VectorXd bw_;     // w ∘ b
  MatrixXd H_;
  VectorXd g_;
  // Bounds active at the last QP answer (indices into v, in increasing order).
  std::vector<Index> warm_lower_, warm_upper_;
  std::vector<Index> free_;  // warm_box_solve's free variables
  std::vector<char> held_;   // and per variable: 0 free, 1 on its lower side, 2 its upper
  Eigen::LLT<MatrixXd> reduced_llt_;
  MatrixXd Hff_;
  VectorXd rhs_, vw_, grad_;
  Eigen::LLT<MatrixXd> llt_;  // of H_, shared by the closed form and the QP's factor
  bool by_qr_ = false;        // the factor came from the QR of [A; √λ I]
  MatrixXd Rinv_;             // then: R⁻¹ (J = R⁻¹)
  VectorXd xu_;               // the unconstrained minimiser −H⁻¹g
  MatrixXd E_;                // the hard equalities, rows divided by their norms
  VectorXd d_;
  MatrixXd J0_;
  VectorXd x0_;
  WeightedOutcome out_;
  DualActiveSetQp qp_;
  QpResult qp_result_;
};

}  // namespace taskqp
