// Python bindings of the one-call step (module taskqp._step), with nanobind.
//
// A module of its own, linked to Pinocchio's C++ library: a Pinocchio that does not
// match the runtime's pin only disables it (taskqp/kernel/step.py), and the kernel
// (taskqp._kernel) keeps working. The cascade and the weighted QP are compiled into
// both modules (CMakeLists.txt, taskqp_solvers), so the step solves in the same call.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/config.hpp>  // PINOCCHIO_VERSION (the rest of Pinocchio stays in step.cpp)

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "kernel/cascade.hpp"
#include "kernel/index_arrays.hpp"
#include "kernel/layout_buffers.hpp"
#include "kernel/weighted.hpp"
#include "step/hard_check.hpp"
#include "step/ik_loop.hpp"
#include "step/robot.hpp"
#include "step/solvers.hpp"
#include "step/step.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using taskqp::Index;
using taskqp::VectorXd;
using In1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using In2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using In3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Out1 = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Out2 = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using OutIdx = nb::ndarray<int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using OutFlag = nb::ndarray<uint8_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Flags2 = nb::ndarray<const uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using InIdx = taskqp::IndexArray;
using Q = Eigen::Ref<const VectorXd>;

std::vector<Index> as_index(const InIdx& a, int64_t bound, const char* what) {
  std::vector<Index> out(a.data(), a.data() + a.shape(0));
  for (Index i : out) {
    if (i < 0 || i >= bound) throw nb::value_error((std::string("taskqp step: ") + what).c_str());
  }
  return out;
}

// A row buffer (a level's A and b, or the hard E and d) of the step's width.
template <class Self>
void check_rows(const Self& self, const Out2& A, const Out1& b) {
  if (static_cast<Index>(A.shape(1)) != self.nv || b.shape(0) != A.shape(0)) {
    throw nb::value_error("taskqp step: a row buffer of the wrong size");
  }
}

using Problem = taskqp::LayoutBuffers;

struct BoundStep {
  BoundStep(const taskqp::StepRobot& robot, Index nv) : step(robot, nv), nv(nv) {
    if (nv != robot.nv()) throw nb::value_error("taskqp step: nv is not the model's");
  }
  taskqp::Step step;
  Index nv;
  // Arrays the step reads or writes: held here so that Python cannot free them.
  std::vector<In1> keep1;
  std::vector<In3> keep3;
  std::vector<In2> keep2;
  std::vector<Out1> keep_out1;
  std::vector<Out2> keep_out2;
  Out1 lb, ub;
  OutIdx lower_winner, upper_winner;
  OutFlag clipped;
  bool outputs = false;
  Problem problem;
  taskqp::CascadePtr cascade;   // made and freed in native code (step/solvers.hpp)
  taskqp::WeightedPtr weighted;
  Out1 v, slacks, residuals;
  Out2 stats;

  void check_q(const Q& q) const {
    if (q.size() != step.robot().nq()) throw nb::value_error("taskqp step: q of the wrong size");
  }

  bool prepare(const Q& q, double dt) {
    if (!outputs) throw nb::value_error("taskqp step: prepare() before outputs()");
    check_q(q);
    nb::gil_scoped_release release;
    return step.prepare(q, dt);
  }

  nb::tuple solve() {
    if (!cascade && !weighted) throw nb::value_error("taskqp step: solve() before a solver is bound");
    // Only the tuple is made with the GIL held.
    {
      nb::gil_scoped_release release;
      solve_core();
    }
    return last();
  }

  // (rows finite, the solve's tuple): the whole step in one call, the GIL released.
  nb::tuple run(const Q& q, double dt) {
    if (!outputs || (!cascade && !weighted)) throw nb::value_error("taskqp step: run() before bind");
    check_q(q);
    bool finite;
    {
      nb::gil_scoped_release release;
      finite = step.prepare(q, dt);
      if (finite) solve_core();
    }
    if (!finite) return nb::make_tuple(false, nb::none());
    return nb::make_tuple(true, last());
  }

  // taskqp.ik.solve iterated here (step/ik_loop.hpp), the GIL released for the whole
  // solve. Each iteration's velocity is run()'s, with the checks with which
  // taskqp/formulations/compiled.py hands a step to its Python fallback: such a step
  // (or rows not finite, or a velocity not finite) aborts the loop, and the caller
  // runs the Python loop instead. check_violation: the lexicographic formulation
  // checks the bound violation even without a level QP (feasibility_tolerance > 0).
  nb::tuple ik(const std::vector<taskqp::IkGoal>& goals, const std::vector<int>& order,
               const std::vector<int64_t>& iq, const std::vector<double>& lo,
               const std::vector<double>& hi, int64_t draws, const taskqp::IkDraw& draw,
               const Q& q0, const taskqp::IkBudget& budget, bool check_violation) {
    if (!outputs || (!cascade && !weighted)) throw nb::value_error("taskqp step: ik() before bind");
    check_q(q0);
    // A start outside the limits: the Python loop runs the solve (its solver reports it).
    for (size_t j = 0; j < iq.size(); ++j) {
      const double x = q0[iq[j]];
      if (x < lo[j] || x > hi[j]) {
        return nb::make_tuple(false, nb::none(), 0, 0, 0, false, nb::none());
      }
    }
    const double dt = budget.dt;
    constexpr double kTol = 1e-9;  // formulations/compiled.py, KERNEL_TOLERANCE
    auto velocity = [&](const VectorXd& q, VectorXd& out) -> bool {
      if (!step.prepare(q, dt)) return false;
      solve_core();
      const Eigen::Map<const VectorXd> vv(v.data(), nv);
      if (!vv.allFinite()) return false;
      const double scale = 1.0 + (nv ? vv.cwiseAbs().maxCoeff() : 0.0);
      if (cascade) {
        if (i1_ >= 0) return false;
        if ((i2_ || check_violation) && d1_ > 10 * kTol * scale) return false;
      } else {
        if (status_ != 0) return false;
        if (used_qp_ && (d1_ > 10 * kTol * scale || d2_ > std::max(10 * kTol, 1e-7) * scale)) {
          return false;
        }
      }
      out = vv;
      return true;
    };
    taskqp::IkOutcome res;
    {
      nb::gil_scoped_release release;
      res = taskqp::ik_loop(step.robot(), goals, order, iq, lo, hi, draws, draw, q0, budget,
                            velocity);
    }
    if (res.aborted) return nb::make_tuple(false, nb::none(), 0, 0, 0, false, nb::none());
    const VectorXd errors =
        Eigen::Map<const VectorXd>(res.errors.data(), static_cast<Index>(res.errors.size()));
    return nb::make_tuple(true, res.q, static_cast<int>(res.reason), res.iterations, res.restarts,
                          res.success, errors);
  }

 private:
  // The outcome of the last solve, kept between solve_core (no GIL) and last().
  int status_ = 0, i1_ = 0;
  int64_t i2_ = 0;
  bool used_qp_ = false;
  double d1_ = 0.0, d2_ = 0.0;

  void solve_core() {
    if (cascade) {
      const taskqp::CascadeOutcome& out = cascade->solve(*problem.hard, problem.levels);
      const size_t n = std::min<size_t>(out.levels.size(), stats.shape(0));
      double* st = stats.data();
      for (size_t k = 0; k < n; ++k) {
        const taskqp::LevelOutcome& o = out.levels[k];
        st[5 * k + 0] = o.rank, st[5 * k + 1] = o.freedom, st[5 * k + 2] = o.used_qp ? 1.0 : 0.0;
        st[5 * k + 3] = o.residual, st[5 * k + 4] = o.slack;
      }
      if (static_cast<Index>(v.shape(0)) == out.v.size()) {
        Eigen::Map<VectorXd>(v.data(), out.v.size()) = out.v;
      }
      if (static_cast<Index>(slacks.shape(0)) == out.slacks.size()) {
        Eigen::Map<VectorXd>(slacks.data(), out.slacks.size()) = out.slacks;
      }
      status_ = static_cast<int>(out.status), i1_ = out.failed_level, i2_ = out.qp_calls;
      d1_ = out.violation;
      d2_ = taskqp::hard_rows_violation(*problem.hard, out.v);
      return;
    }
    const taskqp::LevelRows& all = *problem.all;
    const taskqp::WeightedOutcome& out = weighted->solve(*problem.hard, all);
    if (out.status == taskqp::QpStatus::kOptimal &&
        static_cast<Index>(v.shape(0)) == out.v.size()) {
      Eigen::Map<VectorXd>(v.data(), out.v.size()) = out.v;
      // ‖diag(w)(A v − b)‖ of each level of the stack (the weighted QP sums them all).
      taskqp::level_residuals(all, out.v, problem.eq.data(), problem.eq.size() - 1,
                              residuals.data());
    }
    status_ = static_cast<int>(out.status), used_qp_ = out.used_qp;
    d1_ = out.violation, d2_ = out.eq_violation;
  }

  nb::tuple last() const {
    if (cascade) return nb::make_tuple(status_, i1_, i2_, d1_, d2_);
    return nb::make_tuple(status_, used_qp_, d1_, d2_);
  }
};

// The goal arrays, joints and budget of an ik() call, checked (the GIL held).
struct IkInput {
  std::vector<taskqp::IkGoal> goals;
  std::vector<int> level_order;
  std::vector<int64_t> joints;
  std::vector<double> low, high;
  taskqp::IkBudget budget;

  IkInput(BoundStep& self, const InIdx& com, const InIdx& levels, const InIdx& frames,
          const In3& targets, const In2& costs, const Flags2& axes, const In2& tolerances,
          const InIdx& order, const InIdx& iq, const In1& lo, const In1& hi,
          int64_t max_iterations, int64_t max_restarts, int64_t stall_iterations, double dt,
          bool line_search) {
    const size_t k = com.shape(0);
    if (levels.shape(0) != k || frames.shape(0) != k || targets.shape(0) != k ||
        targets.shape(1) != 4 || targets.shape(2) != 4 || costs.shape(0) != k ||
        costs.shape(1) != 6 || axes.shape(0) != k || axes.shape(1) != 6 ||
        tolerances.shape(0) != k || tolerances.shape(1) != 2 || lo.shape(0) != iq.shape(0) ||
        hi.shape(0) != iq.shape(0)) {
      throw nb::value_error("taskqp step: IK goal arrays of the wrong size");
    }
    goals.resize(k);
    for (size_t i = 0; i < k; ++i) {
      taskqp::IkGoal& g = goals[i];
      g.com = com.data()[i] != 0;
      g.level = static_cast<int>(levels.data()[i]);
      g.frame = static_cast<int>(frames.data()[i]);
      if (!g.com && (g.frame < 0 || g.frame >= self.step.robot().nframes())) {
        throw nb::value_error("taskqp step: IK goal frame id");
      }
      // targets are C-contiguous 4 x 4 (row-major); Eigen's Matrix4d is column-major.
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) g.target(r, c) = targets.data()[16 * i + 4 * r + c];
      }
      for (int j = 0; j < 6; ++j) g.cost[j] = costs.data()[6 * i + j];
      for (int j = 0; j < 3; ++j) {
        g.p_axes[j] = axes.data()[6 * i + j] != 0;
        g.r_axes[j] = axes.data()[6 * i + 3 + j] != 0;
      }
      g.tol_p = tolerances.data()[2 * i], g.tol_r = tolerances.data()[2 * i + 1];
    }
    level_order.assign(order.data(), order.data() + order.shape(0));
    joints = as_index(iq, self.step.robot().nq(), "q index");
    low.assign(lo.data(), lo.data() + lo.shape(0));
    high.assign(hi.data(), hi.data() + hi.shape(0));
    budget.max_iterations = max_iterations, budget.max_restarts = max_restarts;
    budget.stall_iterations = stall_iterations, budget.dt = dt;
    budget.line_search = line_search;
  }
};

}  // namespace

NB_MODULE(_step, m) {
  m.doc() = "taskqp's one-call step: kinematics, built-in rows, the box and the solve in C++";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.def(
      "seeded_random",
      [](const std::vector<uint32_t>& entropy, const std::vector<uint32_t>& spawn_key,
         int64_t n) {
        if (n < 0) throw nb::value_error("taskqp step: a negative count of numbers");
        taskqp::SeededUniform uniform(entropy, spawn_key);
        VectorXd out(n);
        for (Index i = 0; i < n; ++i) out[i] = uniform.next();
        return out;
      },
      "entropy"_a, "spawn_key"_a, "n"_a,
      "numpy.random.default_rng(SeedSequence(entropy, spawn_key=...)).random(n), from the "
      "words of each (32 bits, least significant first): the IK loop's generator.");

  nb::class_<taskqp::StepRobot>(m, "Robot")
      .def(nb::init<const std::string&, bool>(), "text"_a, "binary_file"_a = false,
           "The model of pin.Model.saveToString() (binary_file: the path of a file of "
           "pin.Model.saveToBinary), with its own data.")
      .def_prop_ro("nq", &taskqp::StepRobot::nq)
      .def_prop_ro("nv", &taskqp::StepRobot::nv)
      .def_prop_ro("nframes", &taskqp::StepRobot::nframes)
      .def(
          "kinematics",
          [](taskqp::StepRobot& r, const Q& q, bool com) {
            if (q.size() != r.nq()) throw nb::value_error("taskqp step: q of the wrong size");
            r.kinematics(q, com);
          },
          "q"_a, "com"_a = false,
          "Joint Jacobians and frame placements at q (and the CoM with its Jacobian).")
      .def(
          "frame_placement",
          [](const taskqp::StepRobot& r, int fid) {
            if (fid < 0 || fid >= r.nframes()) throw nb::index_error("frame id");
            return r.frame_placement(fid);
          },
          "frame_id"_a, "data.oMf[frame_id] as a 4 x 4 matrix (after kinematics).")
      .def("joint_jacobian", &taskqp::StepRobot::joint_jacobian,
           "data.J: every joint's twist at the world origin, world axes (6 x nv).")
      .def("com", &taskqp::StepRobot::com)
      .def("com_jacobian", &taskqp::StepRobot::com_jacobian)
      .def(
          "integrate",
          [](const taskqp::StepRobot& r, const Q& q, const Q& v, double dt) {
            if (q.size() != r.nq() || v.size() != r.nv()) {
              throw nb::value_error("taskqp step: q or v of the wrong size");
            }
            return r.integrate(q, v, dt);
          },
          "q"_a, "v"_a, "dt"_a, "pin.integrate(model, q, v dt).");

  nb::class_<BoundStep>(m, "Step")
      .def(nb::init<const taskqp::StepRobot&, Index>(), "robot"_a, "nv"_a)
      .def(
          "frames",
          [](BoundStep& self, InIdx starts, Flags2 kept, InIdx support, InIdx offsets,
             InIdx minus, InIdx minus_offsets, InIdx frame_ids, InIdx roots, In3 targets,
             In1 scale, In2 ff, Out2 A, Out1 b) {
            const size_t k = starts.shape(0);
            check_rows(self, A, b);
            const int nframes = self.step.robot().nframes();
            if (kept.shape(0) != k || kept.shape(1) != 6 || offsets.shape(0) != k + 1 ||
                minus_offsets.shape(0) != k + 1 || roots.shape(0) != k ||
                frame_ids.shape(0) != k || targets.shape(0) != k || targets.shape(1) != 4 ||
                targets.shape(2) != 4 || scale.shape(0) != k || ff.shape(0) != k ||
                ff.shape(1) != 6) {
              throw nb::value_error("taskqp step: frame arrays of the wrong size");
            }
            std::vector<taskqp::FrameBlock> blocks(k);
            for (size_t i = 0; i < k; ++i) {
              blocks[i].start = starts.data()[i];
              for (int r = 0; r < 6; ++r) {
                if (kept.data()[6 * i + r]) blocks[i].rows.push_back(r);
              }
              if (blocks[i].start < 0 ||
                  blocks[i].start + static_cast<int64_t>(blocks[i].rows.size()) >
                      static_cast<int64_t>(A.shape(0))) {
                throw nb::value_error("taskqp step: a frame block outside its buffer");
              }
              auto columns = [&](const InIdx& flat, const InIdx& off, std::vector<Index>& out) {
                if (off.data()[i] < 0 || off.data()[i + 1] > static_cast<int64_t>(flat.shape(0)) ||
                    off.data()[i] > off.data()[i + 1]) {
                  throw nb::value_error("taskqp step: support offsets");
                }
                for (int64_t s = off.data()[i]; s < off.data()[i + 1]; ++s) {
                  const int64_t col = flat.data()[s];
                  if (col < 0 || col >= self.nv) throw nb::value_error("taskqp step: support column");
                  out.push_back(col);
                }
              };
              columns(support, offsets, blocks[i].support);
              columns(minus, minus_offsets, blocks[i].minus);
            }
            std::vector<int64_t> ids(frame_ids.data(), frame_ids.data() + k);
            std::vector<int64_t> root_ids(roots.data(), roots.data() + k);
            for (size_t i = 0; i < k; ++i) {
              if (ids[i] < 0 || ids[i] >= nframes || root_ids[i] < -1 ||
                  root_ids[i] >= nframes) {
                throw nb::value_error("taskqp step: frame id");
              }
            }
            self.keep3.push_back(targets), self.keep1.push_back(scale), self.keep2.push_back(ff);
            self.keep_out2.push_back(A), self.keep_out1.push_back(b);
            self.step.add_frames(std::move(blocks), std::move(ids), std::move(root_ids),
                                 targets.data(), scale.data(), ff.data(), A.data(), b.data());
          },
          "starts"_a, "kept"_a, "support"_a, "support_offsets"_a, "minus"_a, "minus_offsets"_a,
          "frame_ids"_a, "roots"_a, "targets"_a, "scale"_a, "feedforward"_a, "A"_a, "b"_a,
          "The frame and relative frame tasks: blocks, frames, roots (−1: the world) and "
          "parameter arrays.")
      .def(
          "task",
          [](BoundStep& self, int kind, int64_t start, InIdx rows, InIdx tangent, InIdx config,
             bool constant_jacobian, int64_t own_rows, In1 params, Out2 A, Out1 b) {
            check_rows(self, A, b);
            taskqp::TaskBlock t;
            using K = taskqp::StepTask;
            const int nq = self.step.robot().nq();
            if (kind < 1 || kind > 6) throw nb::value_error("taskqp step: unknown task kind");
            t.kind = static_cast<K>(kind);
            t.start = start;
            t.tangent = as_index(tangent, self.nv, "tangent index");
            t.config = as_index(config, nq, "q index");
            const int64_t own = t.kind == K::kCom        ? 3
                                : t.kind == K::kCoupling ? 1
                                : t.kind == K::kLinear   ? own_rows
                                : t.kind == K::kGradient ? static_cast<int64_t>(self.nv)
                                                         : static_cast<int64_t>(t.tangent.size());
            t.rows = as_index(rows, own, "row of a task");
            t.constant_jacobian = constant_jacobian;
            t.own_rows = own_rows;
            if (t.kind == K::kCoupling && t.config.size() != t.tangent.size()) {
              throw nb::value_error("taskqp step: a coupling's q and v entries differ in number");
            }
            const size_t need = t.kind == K::kCom        ? 4
                                : t.kind == K::kPosture  ? static_cast<size_t>(1 + nq)
                                : t.kind == K::kCoupling ? 2 + t.config.size()
                                : t.kind == K::kLinear   ? static_cast<size_t>(own_rows * (self.nv + 1))
                                : t.kind == K::kGradient ? 1
                                                         : 0;
            if (params.shape(0) < need) throw nb::value_error("taskqp step: task parameters");
            if (start < 0 || start + static_cast<int64_t>(t.rows.size()) > static_cast<int64_t>(A.shape(0))) {
              throw nb::value_error("taskqp step: a task block outside its buffer");
            }
            self.keep1.push_back(params);
            self.keep_out2.push_back(A), self.keep_out1.push_back(b);
            t.params = params.data();
            t.A = A.data(), t.b = b.data();
            self.step.add_task(std::move(t));
          },
          "kind"_a, "start"_a, "rows"_a, "tangent"_a, "config"_a, "constant_jacobian"_a,
          "own_rows"_a, "params"_a, "A"_a, "b"_a,
          "A CoM (1), posture (2), damping (3), joint coupling (4) or linear (5) task's "
          "block and its parameter array.")
      .def(
          "gradient_term",
          [](BoundStep& self, double weight, InIdx iq, InIdx iv, In1 c, In1 center) {
            taskqp::GradientTerm term;
            term.weight = weight;
            term.iq = as_index(iq, self.step.robot().nq(), "q index");
            term.iv = as_index(iv, self.nv, "v index");
            if (term.iq.size() != term.iv.size() || c.shape(0) != term.iq.size() ||
                center.shape(0) != term.iq.size()) {
              throw nb::value_error("taskqp step: joint-limit term arrays of the wrong size");
            }
            term.c.assign(c.data(), c.data() + c.shape(0));
            term.center.assign(center.data(), center.data() + center.shape(0));
            self.step.add_gradient_term(std::move(term));
          },
          "weight"_a, "iq"_a, "iv"_a, "c"_a, "center"_a,
          "A JointLimitCost term of the gradient task added last.")
      .def(
          "gradient_posture_term",
          [](BoundStep& self, double weight, In1 ref, In2 W, bool floating) {
            taskqp::GradientTerm term;
            term.posture = true;
            term.weight = weight;
            if (static_cast<int>(ref.shape(0)) != self.step.robot().nq() ||
                (W.shape(0) != 0 && (static_cast<Index>(W.shape(0)) != self.nv ||
                                     static_cast<Index>(W.shape(1)) != self.nv))) {
              throw nb::value_error("taskqp step: posture term arrays of the wrong size");
            }
            self.keep1.push_back(ref);
            term.ref = ref.data();
            if (W.shape(0)) term.W = taskqp::map_rows(W);
            term.floating = floating;
            self.step.add_gradient_term(std::move(term));
          },
          "weight"_a, "ref"_a, "W"_a, "floating"_a,
          "A PostureCost term of the gradient task added last (W: 0 x 0 for the identity).")
      .def(
          "inequality",
          [](BoundStep& self, int kind, Out2 A, Out1 lower, Out1 upper, In1 params) {
            using K = taskqp::StepInequality;
            if (kind < 1 || kind > 2) throw nb::value_error("taskqp step: unknown inequality kind");
            const size_t m = A.shape(0);
            const size_t need = kind == 1 ? 7 : m * (static_cast<size_t>(self.nv) + 2);
            if (static_cast<Index>(A.shape(1)) != self.nv || lower.shape(0) != m ||
                upper.shape(0) != m || (kind == 1 && m != 3) || params.shape(0) < need) {
              throw nb::value_error("taskqp step: inequality arrays of the wrong size");
            }
            self.keep_out2.push_back(A), self.keep_out1.push_back(lower);
            self.keep_out1.push_back(upper), self.keep1.push_back(params);
            self.step.add_inequality(taskqp::InequalityBlock{
                static_cast<K>(kind), static_cast<Index>(m), A.data(), lower.data(),
                upper.data(), params.data()});
          },
          "kind"_a, "A"_a, "lower"_a, "upper"_a, "params"_a,
          "A CoM box (1) or linear (2) inequality task's rows, written into the views given "
          "(a level's Ai, li, ui or the hard C, l, u).")
      .def(
          "limit",
          [](BoundStep& self, int kind, int64_t index, In1 a, In1 v_prev, InIdx iq, InIdx iv,
             In1 q_min, In1 q_max, double gain) {
            taskqp::LimitPart p;
            const int nq = self.step.robot().nq();
            if (kind < 0 || kind > 2) throw nb::value_error("taskqp step: unknown limit kind");
            p.kind = static_cast<taskqp::StepLimit>(kind);
            p.index = index;
            if (p.kind != taskqp::StepLimit::kConfiguration &&
                static_cast<Index>(a.shape(0)) != self.nv) {
              throw nb::value_error("taskqp step: limit array of the wrong size");
            }
            if (p.kind == taskqp::StepLimit::kAcceleration &&
                static_cast<Index>(v_prev.shape(0)) != self.nv) {
              throw nb::value_error("taskqp step: previous velocity of the wrong size");
            }
            p.a = a.data(), p.v_prev = v_prev.data();
            self.keep1.push_back(a), self.keep1.push_back(v_prev);
            p.iq = as_index(iq, nq, "q index"), p.iv = as_index(iv, self.nv, "v index");
            if (p.iq.size() != p.iv.size() || q_min.shape(0) != p.iq.size() ||
                q_max.shape(0) != p.iq.size()) {
              throw nb::value_error("taskqp step: configuration limit arrays of the wrong size");
            }
            p.q_min.assign(q_min.data(), q_min.data() + q_min.shape(0));
            p.q_max.assign(q_max.data(), q_max.data() + q_max.shape(0));
            p.gain = gain;
            self.step.add_limit(std::move(p));
          },
          "kind"_a, "index"_a, "a"_a, "v_prev"_a, "iq"_a, "iv"_a, "q_min"_a, "q_max"_a,
          "gain"_a, "A velocity (0), acceleration (1) or configuration (2) limit, in order.")
      .def(
          "outputs",
          [](BoundStep& self, Out1 lb, Out1 ub, OutIdx lw, OutIdx uw, OutFlag clipped) {
            if (static_cast<Index>(lb.shape(0)) != self.nv ||
                static_cast<Index>(ub.shape(0)) != self.nv ||
                static_cast<Index>(lw.shape(0)) != self.nv ||
                static_cast<Index>(uw.shape(0)) != self.nv ||
                static_cast<Index>(clipped.shape(0)) != self.nv) {
              throw nb::value_error("taskqp step: output buffers of the wrong size");
            }
            self.lb = lb, self.ub = ub;
            self.lower_winner = lw, self.upper_winner = uw, self.clipped = clipped;
            self.step.set_outputs(taskqp::StepOutputs{lb.data(), ub.data(), lw.data(), uw.data(),
                                                      clipped.data()});
            self.outputs = true;
          },
          "lb"_a, "ub"_a, "lower_winner"_a, "upper_winner"_a, "clipped"_a,
          "The layout's box the step writes, and the box's sources.")
      .def(
          "cascade",
          [](BoundStep& self, double eps, double lam2, double mu, double feasibility_tolerance,
             double tolerance, bool fast_path, bool equilibrate_equalities, In1 lb, In1 ub,
             In2 E, In1 d, In2 C, In1 l, In1 u, In2 A, In1 b, In1 w, InIdx eq, In2 Ai, In1 li,
             In1 ui, In1 ci, InIdx in, Out1 v, Out2 stats, Out1 slacks) {
            taskqp::CascadeSettings s;
            s.eps = eps, s.lam2 = lam2, s.mu = mu, s.feasibility_tolerance = feasibility_tolerance;
            s.tolerance = tolerance, s.fast_path = fast_path;
            s.equilibrate_equalities = equilibrate_equalities;
            self.problem.bind("taskqp step", lb, ub, E, d, C, l, u, A, b, w, eq, Ai, li, ui, ci,
                              in);
            if (static_cast<Index>(v.shape(0)) != self.nv || stats.shape(1) != 5 ||
                slacks.shape(0) != C.shape(0) + Ai.shape(0)) {
              throw nb::value_error("taskqp step: output buffers of the wrong size");
            }
            self.v = v, self.stats = stats, self.slacks = slacks;
            self.weighted.reset();
            self.cascade = taskqp::make_cascade(s);
          },
          "eps"_a, "lam2"_a, "mu"_a, "feasibility_tolerance"_a, "tolerance"_a, "fast_path"_a,
          "equilibrate_equalities"_a, "lb"_a, "ub"_a, "E"_a, "d"_a, "C"_a, "l"_a, "u"_a, "A"_a, "b"_a, "w"_a,
          "eq_offsets"_a, "Ai"_a, "li"_a, "ui"_a, "ci"_a, "in_offsets"_a, "v"_a, "stats"_a,
          "slacks"_a, "Solve with the cascade (settings and buffers as the kernel's Cascade).")
      .def(
          "weighted",
          [](BoundStep& self, double damping, double tolerance, bool fast_path, In1 lb, In1 ub,
             In2 E, In1 d, In2 C, In1 l, In1 u, In2 A, In1 b, In1 w, InIdx eq, In2 Ai, In1 li,
             In1 ui, In1 ci, InIdx in, Out1 v, Out1 residuals) {
            self.problem.bind("taskqp step", lb, ub, E, d, C, l, u, A, b, w, eq, Ai, li, ui, ci,
                              in);
            const std::vector<int64_t>& off = self.problem.eq;
            if (static_cast<Index>(v.shape(0)) != self.nv || residuals.shape(0) + 1 != off.size() ||
                off.front() != 0 || off.back() != static_cast<int64_t>(A.shape(0))) {
              throw nb::value_error("taskqp step: output buffers or offsets of the wrong size");
            }
            self.v = v, self.residuals = residuals;
            self.cascade.reset();
            self.weighted = taskqp::make_weighted(damping, tolerance, fast_path);
          },
          "damping"_a, "tolerance"_a, "fast_path"_a, "lb"_a, "ub"_a, "E"_a, "d"_a, "C"_a, "l"_a,
          "u"_a, "A"_a, "b"_a, "w"_a, "eq_offsets"_a, "Ai"_a, "li"_a, "ui"_a, "ci"_a,
          "in_offsets"_a, "v"_a, "residuals"_a,
          "Solve with the weighted QP (settings and buffers as the kernel's Weighted).")
      .def("prepare", &BoundStep::prepare, "q"_a, "dt"_a,
           "Kinematics, the built-in rows and the box at q (GIL released); False if a row "
           "is not finite.")
      .def("solve", &BoundStep::solve, "Solve on the buffers (GIL released): the kernel's tuple.")
      .def(
          "ik",
          [](BoundStep& self, InIdx com, InIdx levels, InIdx frames, In3 targets, In2 costs,
             Flags2 axes, In2 tolerances, InIdx order, InIdx iq, In1 lo, In1 hi, In2 draws,
             const Q& q0, int64_t max_iterations, int64_t max_restarts,
             int64_t stall_iterations, double dt, bool line_search, bool check_violation) {
            const IkInput in(self, com, levels, frames, targets, costs, axes, tolerances, order,
                             iq, lo, hi, max_iterations, max_restarts, stall_iterations, dt,
                             line_search);
            if (draws.shape(0) && static_cast<Index>(draws.shape(1)) != self.step.robot().nq()) {
              throw nb::value_error("taskqp step: restart draws of the wrong width");
            }
            const Eigen::MatrixXd restart_draws = taskqp::map_rows(draws);
            const taskqp::IkDraw draw = [&](int64_t k) -> VectorXd {
              return restart_draws.row(k).transpose();
            };
            return self.ik(in.goals, in.level_order, in.joints, in.low, in.high,
                           restart_draws.rows(), draw, q0, in.budget, check_violation);
          },
          "com"_a, "levels"_a, "frames"_a, "targets"_a, "costs"_a, "axes"_a, "tolerances"_a,
          "level_order"_a, "iq"_a, "lo"_a, "hi"_a, "draws"_a, "q0"_a, "max_iterations"_a,
          "max_restarts"_a, "stall_iterations"_a, "dt"_a, "line_search"_a, "check_violation"_a,
          "taskqp.ik.solve's loop in C++ (GIL released): (done, q, reason, iterations, "
          "restarts, success, errors); done False when only the Python loop can answer (a "
          "start outside the bounds lo, hi of the joints iq, or a step it cannot finish).")
      .def(
          "ik_seeded",
          [](BoundStep& self, InIdx com, InIdx levels, InIdx frames, In3 targets, In2 costs,
             Flags2 axes, In2 tolerances, InIdx order, InIdx iq, In1 lo, In1 hi,
             const std::vector<uint32_t>& entropy, const std::vector<uint32_t>& spawn_key,
             int64_t draws, double spread, const Q& q0, int64_t max_iterations,
             int64_t max_restarts, int64_t stall_iterations, double dt, bool line_search,
             bool check_violation) {
            const IkInput in(self, com, levels, frames, targets, costs, axes, tolerances, order,
                             iq, lo, hi, max_iterations, max_restarts, stall_iterations, dt,
                             line_search);
            if (draws < 0) throw nb::value_error("taskqp step: a negative count of draws");
            taskqp::SeededUniform uniform(entropy, spawn_key);
            const VectorXd q_ref = q0;
            // Asked in order, restart k after k - 1: the stream is read as NumPy reads it.
            const taskqp::IkDraw draw = [&](int64_t) -> VectorXd {
              return taskqp::restart_start(q_ref, in.joints, in.low, in.high, spread, uniform);
            };
            return self.ik(in.goals, in.level_order, in.joints, in.low, in.high, draws, draw, q0,
                           in.budget, check_violation);
          },
          "com"_a, "levels"_a, "frames"_a, "targets"_a, "costs"_a, "axes"_a, "tolerances"_a,
          "level_order"_a, "iq"_a, "lo"_a, "hi"_a, "entropy"_a, "spawn_key"_a, "draws"_a,
          "spread"_a, "q0"_a, "max_iterations"_a, "max_restarts"_a, "stall_iterations"_a, "dt"_a,
          "line_search"_a, "check_violation"_a,
          "ik() with its restart starts drawn in C++ as they are needed, from "
          "numpy.random.default_rng(SeedSequence(entropy, spawn_key=...)) (the words of "
          "each, 32 bits, least significant first), as the default sampler draws them.")
      .def("run", &BoundStep::run, "q"_a, "dt"_a,
           "prepare() then solve() in one call: (rows finite, the solve's tuple or None).");

  // The position-level projection (step/projection_bindings.cpp).
  void bind_projection(nb::module_ & m);
  bind_projection(m);
}
