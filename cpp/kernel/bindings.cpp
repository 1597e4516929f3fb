// Python bindings of the kernel (module taskqp._kernel), with nanobind.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <nanobind/ndarray.h>

#include <memory>
#include <vector>

#include "collision/broad_phase.hpp"
#include "kernel/cascade.hpp"
#include "collision/damper_rows.hpp"
#include "rows/frame_rows.hpp"
#include "kernel/index_arrays.hpp"
#include "kernel/layout_buffers.hpp"
#include "kernel/qp.hpp"
#include "kernel/weighted.hpp"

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

// ---------------------------------------------------------------- bound problems
// The layout's buffers are fixed between compilations, so a formulation binds them
// once and each control step calls solve() with nothing to convert (each array
// argument costs ~0.4 µs to check and map).
using In1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using In2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using InIdx = taskqp::IndexArray;
using Out1 = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Out2 = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

struct BoundCascade {
  explicit BoundCascade(const taskqp::CascadeSettings& s) : cascade(s) {}
  taskqp::Cascade cascade;
  taskqp::LayoutBuffers in;
  Out1 v, slacks;
  Out2 stats;

  // (status, failed level, QP calls, violation); v, stats and slacks are written in place.
  nb::tuple solve() {
    if (!in.hard) throw nb::value_error("taskqp kernel: solve() before bind()");
    const taskqp::CascadeOutcome& out = cascade.solve(*in.hard, in.levels);
    const size_t rows = std::min<size_t>(out.levels.size(), stats.shape(0));
    double* st = stats.data();
    for (size_t k = 0; k < rows; ++k) {
      const taskqp::LevelOutcome& o = out.levels[k];
      st[5 * k + 0] = o.rank;
      st[5 * k + 1] = o.freedom;
      // 0: closed form, 1: a QP, 2: its QP failed and the level kept the answer above.
      st[5 * k + 2] = o.unsolved ? 2.0 : (o.used_qp ? 1.0 : 0.0);
      st[5 * k + 3] = o.residual;
      st[5 * k + 4] = o.slack;
    }
    if (static_cast<Eigen::Index>(v.shape(0)) == out.v.size()) {
      Eigen::Map<VectorXd>(v.data(), out.v.size()) = out.v;
    }
    if (static_cast<Eigen::Index>(slacks.shape(0)) == out.slacks.size()) {
      Eigen::Map<VectorXd>(slacks.data(), out.slacks.size()) = out.slacks;
    }
    return nb::make_tuple(static_cast<int>(out.status), out.failed_level, out.qp_calls,
                          out.violation);
  }
};

struct BoundWeighted {
  BoundWeighted(double damping, double tolerance, bool fast_path)
      : weighted(damping, tolerance, fast_path) {}
  taskqp::Weighted weighted;
  taskqp::LayoutBuffers in;
  std::vector<int64_t> offsets;  // the stack's levels, for their residuals
  Out1 v, residuals;

  // (status, used_qp, violation, equality violation); v is written in place.
  nb::tuple solve() {
    if (!in.hard || in.levels.empty()) throw nb::value_error("taskqp kernel: solve() before bind()");
    const taskqp::LevelRows& all = *in.all;
    const taskqp::WeightedOutcome& out = weighted.solve(*in.hard, all);
    if (out.status == taskqp::QpStatus::kOptimal &&
        static_cast<Eigen::Index>(v.shape(0)) == out.v.size()) {
      Eigen::Map<VectorXd>(v.data(), out.v.size()) = out.v;
      // ‖diag(w)(A v − b)‖ of each level of the stack (the weighted QP sums them all).
      const VectorXd r = all.w.cwiseProduct(all.A * out.v - all.b);
      for (size_t k = 0; k + 1 < offsets.size(); ++k) {
        residuals.data()[k] = r.segment(offsets[k], offsets[k + 1] - offsets[k]).norm();
      }
    }
    return nb::make_tuple(static_cast<int>(out.status), out.used_qp, out.violation,
                          out.eq_violation);
  }
};

// The frame tasks' rows, written into the layout's buffers (bound once).
struct BoundFrameRows {
  taskqp::FrameRows rows;
  nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu> A;
  Out1 b;
  nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu> placements, targets;
  In1 scale;
  In2 ff;
  bool bound = false;

  void fill(const CMat& J_world) {
    if (!bound) throw nb::value_error("taskqp kernel: FrameRows.fill() before bind()");
    if (J_world.rows() != 6 || J_world.cols() != rows.nv()) {
      throw nb::value_error("taskqp kernel: the joint Jacobian must be 6 x nv");
    }
    rows.fill(J_world, placements.data(), targets.data(), scale.data(), ff.data(), A.data(),
              b.data());
  }
};

taskqp::Vector6 log6_of(const Eigen::Matrix4d& M) {
  return taskqp::log6(M.topLeftCorner<3, 3>(), M.topRightCorner<3, 1>());
}

void damper_rows_of(const nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>& normals,
                    const nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>& points,
                    const CMat& J_world, const In2& support_difference, const InIdx& pairs,
                    const In1& distances, double ds, double di, double xi, Out2 A, Out1 lower) {
  const size_t m = pairs.shape(0);
  const int64_t n_pairs = static_cast<int64_t>(support_difference.shape(0));
  if (normals.shape(0) != m || points.shape(0) != m || normals.shape(1) != 3 ||
      points.shape(1) != 3 || distances.shape(0) != m || J_world.rows() != 6 ||
      static_cast<int64_t>(support_difference.shape(1)) != J_world.cols() ||
      static_cast<int64_t>(A.shape(1)) != J_world.cols() || A.shape(0) < m ||
      lower.shape(0) < m) {
    throw nb::value_error("taskqp kernel: damper_rows arrays of the wrong size");
  }
  taskqp::check_indices(pairs, n_pairs, "taskqp kernel: damper_rows");
  using PointMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>;
  const taskqp::DamperRows in{PointMap(normals.data(), static_cast<Eigen::Index>(m), 3),
                              PointMap(points.data(), static_cast<Eigen::Index>(m), 3), J_world,
                              taskqp::map_rows(support_difference), pairs.data(), distances.data()};
  taskqp::damper_rows(in, ds, di, xi, A.data(), lower.data());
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

  nb::class_<BoundCascade>(m, "Cascade")
      .def("__init__",
           [](BoundCascade* self, double eps, double lam2, double mu,
              double feasibility_tolerance, double tolerance, bool fast_path,
              bool equilibrate_equalities) {
             taskqp::CascadeSettings s;
             s.eps = eps;
             s.lam2 = lam2;
             s.mu = mu;
             s.feasibility_tolerance = feasibility_tolerance;
             s.tolerance = tolerance;
             s.fast_path = fast_path;
             s.equilibrate_equalities = equilibrate_equalities;
             new (self) BoundCascade(s);
           },
           "eps"_a, "lam2"_a, "mu"_a, "feasibility_tolerance"_a, "tolerance"_a, "fast_path"_a,
           "equilibrate_equalities"_a = true)
      .def(
          "bind",
          [](BoundCascade& self, In1 lb, In1 ub, In2 E, In1 d, In2 C, In1 l, In1 u, In2 A, In1 b,
             In1 w, InIdx eq, In2 Ai, In1 li, In1 ui, In1 ci, InIdx in, Out1 v, Out2 stats,
             Out1 slacks) {
            self.in.bind("taskqp kernel", lb, ub, E, d, C, l, u, A, b, w, eq, Ai, li, ui, ci, in);
            if (v.shape(0) != lb.shape(0) || stats.shape(1) != 5 ||
                slacks.shape(0) != C.shape(0) + Ai.shape(0)) {
              throw nb::value_error("taskqp kernel: output buffers of the wrong size");
            }
            self.v = v, self.stats = stats, self.slacks = slacks;
          },
          "lb"_a, "ub"_a, "E"_a, "d"_a, "C"_a, "l"_a, "u"_a, "A"_a, "b"_a, "w"_a,
          "eq_offsets"_a, "Ai"_a, "li"_a, "ui"_a, "ci"_a, "in_offsets"_a, "v"_a, "stats"_a,
          "slacks"_a,
          "Bind the layout's buffers (kept alive) and the outputs solve() writes into.")
      .def("solve", &BoundCascade::solve,
           "Run the cascade on the bound buffers: (status, failed level, QP calls, violation).");

  m.def("log6", &log6_of, "M"_a, "SE(3) log of a 4 x 4 pose: (v, ω), linear part first.");
  m.def(
      "jlog6",
      [](const Eigen::Matrix4d& M) {
        const taskqp::Vector6 e = log6_of(M);
        return taskqp::Matrix6(taskqp::jlog6(e, M.topRightCorner<3, 1>()));
      },
      "M"_a, "d log6(M exp6(δ))/dδ at δ = 0 (6 x 6).");

  nb::class_<BoundFrameRows>(m, "FrameRows")
      .def(
          "__init__",
          [](BoundFrameRows* self, InIdx starts, nb::ndarray<const uint8_t, nb::ndim<2>,
                                                           nb::c_contig, nb::device::cpu> kept,
             InIdx support, InIdx support_offsets, int64_t nv) {
            const size_t k = starts.shape(0);
            if (kept.shape(0) != k || kept.shape(1) != 6 || support_offsets.shape(0) != k + 1) {
              throw nb::value_error("taskqp kernel: FrameRows block arrays of the wrong size");
            }
            std::vector<taskqp::FrameBlock> blocks(k);
            for (size_t i = 0; i < k; ++i) {
              blocks[i].start = starts.data()[i];
              for (int r = 0; r < 6; ++r) {
                if (kept.data()[6 * i + r]) blocks[i].rows.push_back(r);
              }
              for (int64_t s = support_offsets.data()[i]; s < support_offsets.data()[i + 1]; ++s) {
                const int64_t col = support.data()[s];
                if (col < 0 || col >= nv) throw nb::value_error("taskqp kernel: support column");
                blocks[i].support.push_back(col);
              }
            }
            new (self) BoundFrameRows{taskqp::FrameRows(std::move(blocks), nv), {}, {}, {}, {},
                                      {}, {}, false};
          },
          "starts"_a, "kept"_a, "support"_a, "support_offsets"_a, "nv"_a)
      .def(
          "bind",
          [](BoundFrameRows& self,
             nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu> A, Out1 b,
             nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu> placements,
             nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu> targets,
             In1 scale, In2 ff) {
            const size_t k = self.rows.size();
            if (static_cast<int64_t>(A.shape(1)) != self.rows.nv() || b.shape(0) != A.shape(0) ||
                placements.shape(0) != k || targets.shape(0) != k || placements.shape(1) != 4 ||
                placements.shape(2) != 4 || targets.shape(1) != 4 || targets.shape(2) != 4 ||
                scale.shape(0) != k || ff.shape(0) != k || ff.shape(1) != 6) {
              throw nb::value_error("taskqp kernel: FrameRows buffers of the wrong size");
            }
            self.A = A, self.b = b, self.placements = placements, self.targets = targets;
            self.scale = scale, self.ff = ff, self.bound = true;
          },
          "A"_a, "b"_a, "placements"_a, "targets"_a, "scale"_a, "ff"_a)
      .def("fill", &BoundFrameRows::fill, "J_world"_a,
           "Write every frame block's rows from the joint Jacobian (6 x nv, data.J).");

  nb::class_<BoundWeighted>(m, "Weighted")
      .def(nb::init<double, double, bool>(), "damping"_a, "tolerance"_a, "fast_path"_a)
      .def(
          "bind",
          [](BoundWeighted& self, In1 lb, In1 ub, In2 E, In1 d, In2 C, In1 l, In1 u, In2 A, In1 b,
             In1 w, InIdx eq, In2 Ai, In1 li, In1 ui, In1 ci, InIdx in, Out1 v, Out1 residuals) {
            // One QP sums every level: eq only splits the residuals, in is not needed.
            (void)in;
            const int64_t whole_a[2] = {0, static_cast<int64_t>(A.shape(0))};
            const int64_t whole_i[2] = {0, static_cast<int64_t>(Ai.shape(0))};
            const size_t two[1] = {2};
            self.in.bind("taskqp kernel", lb, ub, E, d, C, l, u, A, b, w, InIdx(whole_a, 1, two),
                         Ai, li, ui, ci, InIdx(whole_i, 1, two));
            const size_t levels = eq.shape(0);
            if (v.shape(0) != lb.shape(0) || levels < 1 || residuals.shape(0) + 1 != levels ||
                eq.data()[0] != 0 || eq.data()[levels - 1] != static_cast<int64_t>(A.shape(0))) {
              throw nb::value_error("taskqp kernel: output buffers or offsets of the wrong size");
            }
            self.offsets.assign(eq.data(), eq.data() + levels);
            for (size_t k = 0; k + 1 < levels; ++k) {
              if (self.offsets[k] > self.offsets[k + 1]) {
                throw nb::value_error("taskqp kernel: level offsets must not decrease");
              }
            }
            self.v = v, self.residuals = residuals;
          },
          "lb"_a, "ub"_a, "E"_a, "d"_a, "C"_a, "l"_a, "u"_a, "A"_a, "b"_a, "w"_a,
          "eq_offsets"_a, "Ai"_a, "li"_a, "ui"_a, "ci"_a, "in_offsets"_a, "v"_a, "residuals"_a,
          "Bind the layout's buffers (kept alive) and the velocity solve() writes into.")
      .def("solve", &BoundWeighted::solve,
           "Solve on the bound buffers: (status, used_qp, violation, equality violation).");

  nb::class_<taskqp::BroadPhase>(m, "BroadPhase")
      .def(
          "__init__",
          [](taskqp::BroadPhase* self, InIdx first, InIdx second, InIdx slot_of,
             const taskqp::BroadPhase::Points& centres_joint, const CVec& radii) {
            new (self) taskqp::BroadPhase(taskqp::indices(first), taskqp::indices(second),
                                          taskqp::indices(slot_of), centres_joint, radii);
          },
          "first"_a, "second"_a, "slot_of"_a, "centres_joint"_a, "radii"_a)
      .def("set_obstacle", &taskqp::BroadPhase::set_obstacle, "k"_a, "centre"_a, "radius"_a,
           "Obstacle k's ball (world centre, radius in m); its pairs' known bounds are dropped.")
      .def(
          "place",
          [](taskqp::BroadPhase& self,
             const nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>& H) {
            if (H.shape(1) != 4 || H.shape(2) != 4) {
              throw nb::value_error("taskqp kernel: placements must be (joints, 4, 4)");
            }
            self.place(H.data(), static_cast<Eigen::Index>(H.shape(0)));
          },
          "placements"_a, "The joints' world placements (joints, 4, 4): ball centres and motion.")
      .def("raise_budget", &taskqp::BroadPhase::raise_budget, "lo"_a, "hi"_a, "bound"_a,
           "Pairs lo..hi-1 are at least bound apart now (m).")
      .def(
          "candidates",
          [](taskqp::BroadPhase& self, double limit) { return taskqp::index_array(self.candidates(limit)); },
          "limit"_a, "Pairs whose lower bound is below limit (m), in increasing order.")
      .def(
          "remember",
          [](taskqp::BroadPhase& self, const InIdx& pairs, const CVec& distances) {
            self.remember(taskqp::indices(pairs), distances);
          },
          "pairs"_a, "distances"_a, "Exact distances of some pairs now (m).")
      .def("lower_bounds", &taskqp::BroadPhase::lower_bounds,
           "A lower bound of every pair's distance (m).")
      .def_prop_ro("centres", [](const taskqp::BroadPhase& self) {
        return taskqp::BroadPhase::Points(self.centres());
      }, "Every shape's ball centre in the world (m), a copy.");

  m.def("damper_rows", &damper_rows_of, "normals"_a, "points"_a, "J_world"_a,
        "support_difference"_a, "pairs"_a, "distances"_a, "ds"_a, "di"_a, "xi"_a, "A"_a,
        "lower"_a, "Write the velocity damper's rows of the given pairs into A and lower.");
}
