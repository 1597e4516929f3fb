// The lexicographic cascade (docs/theory, "Strict priorities as a cascade").
//
// Level by level v = v* + Z w, Z an orthonormal basis of the freedom the
// levels above leave. Each level is split by LevelSplitter (eq-l-1a to eq-l-3);
// its closed-form step is kept when it breaks no hard bound, else one QP in
// the level's coordinates (and slacks of its inequality rows) is solved with
// the dual active-set method (eq-l-4). Inequality rows of a level then keep
// their optimal slacks as hard rows for the levels below (Kanoun et al. 2011).
// Freedom left after the last level goes to the minimum-norm velocity (eq-l-5),
// so with nothing active the result is the closed-form recursion.
//
// This is the compiled twin of taskqp/formulations/lexicographic.py, which
// stays the readable reference; the tests assert that the two agree.
#pragma once

#include <deque>
#include <vector>

#include "kernel/level_split.hpp"
#include "kernel/qp.hpp"

namespace taskqp {

struct CascadeSettings {
  double eps = 1e-4;           // singular values at or below this are truncated
  double lam2 = 0.0;           // damping λ²: a level inverts σ as σ/(σ² + λ²)
  double mu = 1e-10;           // weight of the directions a level leaves free, × its largest σ²
  double feasibility_tolerance = 0.0;  // overshoot a closed-form step may keep
  double tolerance = 1e-9;     // the kernel's promise on bounds (what rounding may cost)
  bool fast_path = true;       // try the closed-form step before a QP
  // A level QP that fails (after its retries) while v* keeps every side: true keeps v*
  // for that level (LevelOutcome::unsolved) and goes on; false fails the cascade, for a
  // caller with a fallback of its own (taskqp's Python reference on DAQP does the same
  // last, see formulations/level_retry.py).
  bool keep_known_on_failure = false;
  // Divide the hard equalities by their row norms before the hard level (the same
  // solutions when they can hold, and no row lost to the truncation at eps because it
  // was written small). Off where conflicting hard rows are to be solved in the least-
  // squares sense of their own units (on_infeasible="soften": a top soft level).
  bool equilibrate_equalities = true;
};

// One level's rows A v ≈ b with their costs w (the objective is ½‖diag(w)(A v − b)‖²).
struct LevelRows {
  RowMatrixRef A;
  VectorRef b;
  VectorRef w;
  RowMatrixRef Ai;  // inequality rows li ≤ Ai v ≤ ui, slacks weighted by ci
  VectorRef li;
  VectorRef ui;
  VectorRef ci;
};

// The hard part: lb ≤ v ≤ ub, E v = d (a level of its own, first), l ≤ C v ≤ u.
struct HardRows {
  VectorRef lb;
  VectorRef ub;
  RowMatrixRef E;
  VectorRef d;
  RowMatrixRef C;
  VectorRef l;
  VectorRef u;
};

struct LevelOutcome {
  int rank = 0;     // directions the level fixed
  int freedom = 0;  // dimension left below it
  bool used_qp = false;
  double residual = 0.0;  // ‖A v − b‖ (at the final v; the hard level: right after it)
  double slack = 0.0;     // ‖diag(c) s‖ of its inequality rows
  // The level QP failed (qp_status says how) although the velocity of the levels above
  // keeps every hard row and the box: the level keeps that velocity (its own rows not
  // improved), so a feasible answer is returned instead of a false infeasibility.
  bool unsolved = false;
  QpStatus qp_status = QpStatus::kOptimal;
};

struct CascadeOutcome {
  VectorXd v;
  std::vector<LevelOutcome> levels;  // the hard level first when it has rows
  VectorXd slacks;                   // per inequality row: hard rows, then each level's
  int qp_calls = 0;
  QpStatus status = QpStatus::kOptimal;
  int failed_level = -1;   // index into `levels` of a QP that failed
  double violation = 0.0;  // largest excess over the box and hard rows (per unit row norm) at v
};

class Cascade {
 public:
  explicit Cascade(const CascadeSettings& settings) : settings_(settings) {}
  const CascadeOutcome& solve(const HardRows& hard, const std::vector<LevelRows>& levels);

 private:
  // Rows that bind every later level: the box and inequality rows with kept slacks.
  void reset(const HardRows& hard);
  double violation_at(const VectorXd& v, const RowMatrixRef* Ai, const VectorRef* li,
                      const VectorRef* ui) const;
  // A block of inequality rows less those that bind nothing: free rows (−∞ ≤ a v ≤ ∞)
  // and rows every velocity in the box keeps. Their slack is zero at any answer, so
  // they are left out of every QP; `index` gives each kept row's place in the block.
  // The kept rows are equilibrated: each row and its sides divided by the row's norm,
  // its slack cost multiplied by it (c s is unchanged), so that whether a row binds and
  // by how much is decided in units of a unit row, whatever the scale the task wrote.
  // `norm` is each kept row's norm (1 for a zero row, which no velocity moves).
  struct BoundedRows {
    RowMatrixXd A;
    VectorXd l, u, c, norm;
    std::vector<Index> index;
  };
  void drop_unbinding_rows(const RowMatrixRef& A, const VectorRef& l, const VectorRef& u,
                           const VectorRef& c, BoundedRows& out) const;
  // One pass of the cascade; hard_first: the hard level is solved (its slacks) first,
  // else its inequality rows are kept with zero slack from the start (see solve()).
  void run(const HardRows& hard, const std::vector<LevelRows>& levels, bool hard_first);
  void keep_rows(const BoundedRows& rows, const VectorXd& slack);
  bool step(const MatrixXd& A, const VectorXd& b, const BoundedRows& rows, LevelOutcome& out,
            Index slack_start);
  bool split_used_columns(const MatrixXd& A, const VectorXd& b);
  void constraints_in(const MatrixXd& B, const RowMatrixRef* Ai, const VectorRef* li,
                      const VectorRef* ui, bool with_slacks = true);
  bool solve_level_qp();
  // solve_level_qp(), then once more with the QP's curvatures compressed to a spread of
  // 1e12 (rows of very different scales make the dual active-set method see dependence
  // and conflicts that rounding made), then the point `known` of the level's coordinates
  // if it keeps every side (out.unsolved); false only for a real conflict.
  bool solve_level_qp_or_keep(const VectorXd& known, LevelOutcome& out);
  bool slack_free_qp(const RowMatrixRef& Ai, const VectorRef& li, const VectorRef& ui);
  bool minimum_norm();

  // What one level works in, kept per level so that the sizes (and the memory)
  // stay the same from one control step to the next.
  struct Workspace {
    LevelSplit split;
    LevelSplitter splitter;
    MatrixXd B;   // Z Q: the level's directions first
    MatrixXd Z;   // the freedom this level leaves (B's last r − p columns)
    MatrixXd J0;  // the level QP's starting factor (F Fᵀ = H⁻¹) and point
    VectorXd x0;
    MatrixXd Cq;  // constraint rows in the level's coordinates, after pruning
    VectorXd lq, uq;
    Index mq = 0;
    DualActiveSetQp qp;
    QpResult result;
  };
  Workspace& workspace(size_t k);

  CascadeSettings settings_;
  CascadeOutcome out_;
  Index nv_ = 0;
  VectorXd v_;
  const MatrixXd* Z_ = nullptr;  // the freedom left so far (a workspace's Z), or identity
  bool z_identity_ = true;
  std::deque<Workspace> workspaces_;  // a deque: growing it keeps Z_ valid
  std::vector<BoundedRows> bounded_rows_;  // per level (the hard level first)
  MatrixXd En_;  // the hard equalities, each row divided by its norm (zero rows with d = 0 left out)
  VectorXd dn_;
  Workspace* w_ = nullptr;  // the level being solved
  bool in_hard_level_ = false;  // solving the hard level (its known slacks are a conflict)
  size_t level_ = 0;
  // Per step scratch, kept so that a control step allocates nothing new.
  MatrixXd Aw_;  // a level's diag(w) A and w ∘ b
  VectorXd bw_;
  MatrixXd M_;   // A Z, or the first level's used columns A_S
  VectorXd c_;   // b − A v*
  MatrixXd Bs_;  // split_used_columns' B_S
  std::vector<Index> used_;
  // The box, its bounded entries, and the hard inequality rows gathered so far.
  VectorXd lb_, ub_;
  std::vector<Index> bounded_;
  MatrixXd Ch_;
  VectorXd lh_, uh_;
  Index nh_ = 0;
};

}  // namespace taskqp
