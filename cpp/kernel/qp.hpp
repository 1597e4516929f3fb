// Dense strictly convex QP by the dual active-set method of Goldfarb and Idnani (1983).
//
//     minimise    ½ xᵀ H x + gᵀ x
//     subject to  A_eq x = b_eq,   l ≤ C x ≤ u,   lb ≤ x ≤ ub        (docs/theory, eq-kernel-qp)
//
// The method starts from the unconstrained minimiser −H⁻¹g and adds violated
// constraints one at a time, dropping those whose multiplier would turn
// negative; every iterate is optimal for the constraints it holds active, so
// the answer is exact up to rounding (like quadprog and DAQP, unlike the
// first-order solvers). The factorisation is Jᵀ = Q L⁻¹ with the active
// normals' QR kept up to date by Givens rotations, so each step costs O(n²).
#pragma once

#include <Eigen/Dense>

#include <vector>

namespace taskqp {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MatrixRef = Eigen::Ref<const MatrixXd>;
using RowMatrixRef = Eigen::Ref<const RowMatrixXd>;  // rows as Python lays them out
using VectorRef = Eigen::Ref<const VectorXd>;

enum class QpStatus : int {
  kOptimal = 0,
  kInfeasible = 1,     // no x satisfies the constraints (or they meet degenerately)
  kMaxIterations = 2,  // the active set did not settle within the budget
  kNotConvex = 3,      // H is not positive definite
  kInvalid = 4,        // shapes or sides that no QP can have (l > u, NaN)
};

const char* status_name(QpStatus status);

// A QP's data by reference; empty matrices stand for absent blocks.
struct QpData {
  MatrixRef H;
  VectorRef g;
  MatrixRef A_eq;
  VectorRef b_eq;
  MatrixRef C;
  VectorRef l;
  VectorRef u;
  VectorRef lb;  // size n, or empty for no box; ±inf for a free side
  VectorRef ub;
  bool h_diagonal = false;  // H's off-diagonal entries are zero
  // Optional: a factor F with F Fᵀ = H⁻¹ and the unconstrained minimiser x₀ = −H⁻¹g,
  // known to the caller (a level's QR or SVD gives both): H and g are then not read.
  const MatrixXd* factor = nullptr;
  const VectorXd* x0 = nullptr;
};

struct QpSettings {
  // A side counts as broken past this distance (per unit row norm, relative to 1 + |side|).
  double feasibility_tolerance = 1e-11;
  // A new normal lies in the span of the active ones when the part of Jᵀn
  // outside their span is below this fraction of ‖Jᵀn‖.
  double dependence_tolerance = 1e-12;
  int max_iterations = 0;  // 0: 50 + 5 (n + rows)
};

// Multipliers follow the convention H x + g + A_eqᵀ y + Cᵀ z + z_box = 0:
// z > 0 where an upper side is active, z < 0 where a lower side is.
struct QpResult {
  VectorXd x;
  VectorXd y;
  VectorXd z;
  VectorXd z_box;
  QpStatus status = QpStatus::kInvalid;
  int iterations = 0;
  int active = 0;  // constraints active at x (equalities included)
};

class DualActiveSetQp {
 public:
  QpStatus solve(const QpData& qp, const QpSettings& settings, QpResult& out);
  // After solve(): per variable of the box, 0 if neither side is active at x, 1 if the
  // lower one is, 2 if the upper one is.
  const std::vector<char>& bound_activity() const { return bound_active_; }

 private:
  // One side of a row or bound, written nᵀx ≥ β: kind 0 equality, 1 row of C, 2 bound.
  struct Side {
    int kind;
    Index index;
    double sign;  // +1: lower side (or equality), −1: upper side
  };

  bool initialise(const QpData& qp);
  double normal_dot(const QpData& qp, const Side& s, const VectorXd& w) const;
  double side_value(const QpData& qp, const Side& s) const;
  void project_normal(const QpData& qp, const Side& s);
  bool add_active(const Side& s);
  void drop_active(Index k);
  QpStatus add_equalities(const QpData& qp);
  bool most_violated(const QpData& qp, const QpSettings& settings, Side& chosen);
  QpStatus enforce(const QpData& qp, const QpSettings& settings, const Side& p, int& budget);
  void write_multipliers(const QpData& qp, QpResult& out) const;

  Index n_ = 0;
  Index q_ = 0;  // active constraints
  MatrixXd J_;   // n x n, J Jᵀ = H⁻¹, first q columns span the active normals (scaled)
  MatrixXd R_;   // upper-triangular q x q in the top-left corner: J₁ᵀ N_active
  VectorXd x_, d_, z_, r_, mult_, Cx_, row_norm_;
  std::vector<Side> active_;
  std::vector<char> row_active_, bound_active_;  // 0 none, 1 lower, 2 upper
  int iterations_ = 0;
};

}  // namespace taskqp
