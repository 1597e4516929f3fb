// Python bindings of the kernel (module taskqp._kernel), with nanobind.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <nanobind/ndarray.h>

#include <vector>

#include "cascade.hpp"
#include "qp.hpp"
#include "weighted.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using taskqp::MatrixXd;
using taskqp::VectorXd;
using CMat = Eigen::Ref<const MatrixXd>;
using RMat = Eigen::Ref<const taskqp::RowMatrixXd>;
using CVec = Eigen::Ref<const VectorXd>;

nb::tuple solve_qp(const CMat& H, const CVec& g, const CMat& A_eq, const CVec& b_eq,
                   const CMat& C, const CVec& l, const CVec& u, const CVec& lb, const CVec& ub,
                   bool h_diagonal, double feasibility_tolerance, int max_iterations) {
  taskqp::QpData qp{H, g, A_eq, b_eq, C, l, u, lb, ub, h_diagonal};
  taskqp::QpSettings settings;
  settings.feasibility_tolerance = feasibility_tolerance;
  settings.max_iterations = max_iterations;
  taskqp::DualActiveSetQp solver;
  taskqp::QpResult result;
  solver.solve(qp, settings, result);
  return nb::make_tuple(static_cast<int>(result.status),
                        std::string(taskqp::status_name(result.status)), result.x, result.y,
                        result.z, result.z_box, result.iterations);
}

using IndexVec = Eigen::Ref<const Eigen::Matrix<int64_t, Eigen::Dynamic, 1>>;

// Rows k of a stacked block, by offsets (offsets[k] to offsets[k + 1]).
std::vector<taskqp::LevelRows> split_levels(const RMat& A, const CVec& b, const CVec& w,
                                            const IndexVec& eq, const RMat& Ai, const CVec& li,
                                            const CVec& ui, const CVec& ci, const IndexVec& in) {
  std::vector<taskqp::LevelRows> levels;
  const Eigen::Index count = eq.size() - 1;
  levels.reserve(static_cast<size_t>(count));
  for (Eigen::Index k = 0; k < count; ++k) {
    const Eigen::Index s = eq(k), m = eq(k + 1) - eq(k);
    const Eigen::Index si = in(k), mi = in(k + 1) - in(k);
    levels.push_back(taskqp::LevelRows{A.middleRows(s, m), b.segment(s, m), w.segment(s, m),
                                       Ai.middleRows(si, mi),
                                       li.segment(si, mi), ui.segment(si, mi),
                                       ci.segment(si, mi)});
  }
  return levels;
}

// (status, failed level, v, stats: rank / freedom / used_qp / residual / slack per level,
//  slacks per inequality row, QP calls, violation of the box and hard rows at v)
nb::tuple solve_cascade(taskqp::Cascade& cascade, const CVec& lb, const CVec& ub, const RMat& E,
                        const CVec& d, const RMat& C, const CVec& l, const CVec& u,
                        const RMat& A, const CVec& b, const CVec& w, const IndexVec& eq,
                        const RMat& Ai, const CVec& li, const CVec& ui, const CVec& ci,
                        const IndexVec& in) {
  const taskqp::HardRows hard{lb, ub, E, d, C, l, u};
  const std::vector<taskqp::LevelRows> levels = split_levels(A, b, w, eq, Ai, li, ui, ci, in);
  const taskqp::CascadeOutcome& out = cascade.solve(hard, levels);
  MatrixXd stats(static_cast<Eigen::Index>(out.levels.size()), 5);
  for (size_t k = 0; k < out.levels.size(); ++k) {
    const taskqp::LevelOutcome& o = out.levels[k];
    stats.row(static_cast<Eigen::Index>(k)) << o.rank, o.freedom, o.used_qp ? 1.0 : 0.0,
        o.residual, o.slack;
  }
  return nb::make_tuple(static_cast<int>(out.status), out.failed_level, out.v, stats,
                        out.slacks, out.qp_calls, out.violation);
}

// (status, v, used_qp, violation, equality violation, touches)
nb::tuple solve_weighted(taskqp::Weighted& weighted, const CVec& lb, const CVec& ub,
                         const RMat& E, const CVec& d, const RMat& C, const CVec& l,
                         const CVec& u, const RMat& A, const CVec& b, const CVec& w,
                         const RMat& Ai, const CVec& li, const CVec& ui, const CVec& ci) {
  const taskqp::HardRows hard{lb, ub, E, d, C, l, u};
  const taskqp::LevelRows rows{A, b, w, Ai, li, ui, ci};
  const taskqp::WeightedOutcome& out = weighted.solve(hard, rows);
  return nb::make_tuple(static_cast<int>(out.status), out.v, out.used_qp, out.violation,
                        out.eq_violation, out.touches);
}

}  // namespace

NB_MODULE(_kernel, m) {
  m.doc() = "taskqp's compiled kernel: cascade, weighted QP, dense dual active-set QP";
  m.def("solve_qp", &solve_qp, "H"_a, "g"_a, "A_eq"_a, "b_eq"_a, "C"_a, "l"_a, "u"_a, "lb"_a,
        "ub"_a, "h_diagonal"_a = false, "feasibility_tolerance"_a = 1e-11,
        "max_iterations"_a = 0,
        "Goldfarb-Idnani solve of a dense QP: (status, name, x, y, z, z_box, iterations).");
  m.def("status_name", [](int status) {
    return std::string(taskqp::status_name(static_cast<taskqp::QpStatus>(status)));
  });

  nb::class_<taskqp::Cascade>(m, "Cascade")
      .def("__init__",
           [](taskqp::Cascade* self, double eps, double lam2, double mu,
              double feasibility_tolerance, double tolerance, bool fast_path) {
             taskqp::CascadeSettings s;
             s.eps = eps;
             s.lam2 = lam2;
             s.mu = mu;
             s.feasibility_tolerance = feasibility_tolerance;
             s.tolerance = tolerance;
             s.fast_path = fast_path;
             new (self) taskqp::Cascade(s);
           },
           "eps"_a, "lam2"_a, "mu"_a, "feasibility_tolerance"_a, "tolerance"_a, "fast_path"_a)
      .def("solve", &solve_cascade, "lb"_a, "ub"_a, "E"_a, "d"_a, "C"_a, "l"_a, "u"_a, "A"_a,
           "b"_a, "w"_a, "eq_offsets"_a, "Ai"_a, "li"_a, "ui"_a, "ci"_a, "in_offsets"_a);

  nb::class_<taskqp::Weighted>(m, "Weighted")
      .def(nb::init<double, double, bool>(), "damping"_a, "tolerance"_a, "fast_path"_a)
      .def("solve", &solve_weighted, "lb"_a, "ub"_a, "E"_a, "d"_a, "C"_a, "l"_a, "u"_a, "A"_a,
           "b"_a, "w"_a, "Ai"_a, "li"_a, "ui"_a, "ci"_a);
}
