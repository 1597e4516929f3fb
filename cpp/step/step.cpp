#include "step/step.hpp"

#include "step/robot_impl.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace taskqp {

namespace {

using RowMatrix4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

StepRobot::StepRobot(const StepRobot& other)
    : impl_(std::make_unique<Impl>(other.impl_->shared)) {}
StepRobot::~StepRobot() = default;

int StepRobot::nq() const { return impl_->model.nq; }
int StepRobot::nv() const { return impl_->model.nv; }
int StepRobot::nframes() const { return impl_->model.nframes; }

void StepRobot::kinematics(const Eigen::Ref<const Eigen::VectorXd>& q, bool com) {
  // What taskqp.Configuration does through pin's Python module, in the same order.
  Impl& r = *impl_;
  r.q = q;
  pinocchio::computeJointJacobians(r.model, r.data, r.q);
  pinocchio::updateFramePlacements(r.model, r.data);
  if (com) pinocchio::jacobianCenterOfMass(r.model, r.data, r.q, false);
}

Eigen::Matrix4d StepRobot::frame_placement(int frame) const {
  return impl_->data.oMf[static_cast<size_t>(frame)].toHomogeneousMatrix();
}
Eigen::MatrixXd StepRobot::joint_jacobian() const { return impl_->data.J; }
Eigen::Vector3d StepRobot::com() const { return impl_->data.com[0]; }
Eigen::MatrixXd StepRobot::com_jacobian() const { return impl_->data.Jcom; }

Eigen::VectorXd StepRobot::integrate(const Eigen::Ref<const Eigen::VectorXd>& q,
                                     const Eigen::Ref<const Eigen::VectorXd>& v,
                                     double dt) const {
  const Eigen::VectorXd q0 = q, dq = v * dt;
  Eigen::VectorXd out(impl_->model.nq);
  pinocchio::integrate(impl_->model, q0, dq, out);
  return out;
}

void Step::add_frames(std::vector<FrameBlock> blocks, std::vector<int64_t> frame_ids,
                      std::vector<int64_t> roots, const double* targets, const double* scale,
                      const double* ff, double* A, double* b) {
  FrameGroup g;
  for (const FrameBlock& blk : blocks) {
    for (size_t i = 0; i < blk.rows.size(); ++i) g.written.push_back(blk.start + static_cast<Index>(i));
  }
  g.rows = std::make_unique<FrameRows>(std::move(blocks), nv_);
  g.ids = std::move(frame_ids);
  g.roots = std::move(roots);
  g.relative = std::any_of(g.roots.begin(), g.roots.end(), [](int64_t r) { return r >= 0; });
  g.placements.assign(16 * g.ids.size(), 0.0);
  g.composed.assign(16 * g.ids.size(), 0.0);
  g.targets = targets, g.scale = scale, g.ff = ff, g.A = A, g.b = b;
  frames_.push_back(std::move(g));
}

void Step::frame_rows(FrameGroup& g) {
  const StepRobot::Impl& r = robot_->impl();
  for (size_t k = 0; k < g.ids.size(); ++k) {
    Eigen::Map<RowMatrix4>(g.placements.data() + 16 * k) =
        r.data.oMf[static_cast<size_t>(g.ids[k])].toHomogeneousMatrix();
  }
  const double* targets = g.targets;
  if (g.relative) {
    // e = log6(T_target⁻¹ T_root⁻¹ T_frame): a world target T_root T_target.
    for (size_t k = 0; k < g.ids.size(); ++k) {
      Eigen::Map<RowMatrix4> out(g.composed.data() + 16 * k);
      const Eigen::Map<const RowMatrix4> target(g.targets + 16 * k);
      if (g.roots[k] < 0) {
        out = target;
      } else {
        const pinocchio::SE3& root = r.data.oMf[static_cast<size_t>(g.roots[k])];
        const pinocchio::SE3 T(target.topLeftCorner<3, 3>(), target.topRightCorner<3, 1>());
        out = (root * T).toHomogeneousMatrix();
      }
    }
    targets = g.composed.data();
  }
  g.rows->fill(r.data.J, g.placements.data(), targets, g.scale, g.ff, g.A, g.b);
}

bool Step::prepare(const Eigen::Ref<const Eigen::VectorXd>& q, double dt) {
  robot_->kinematics(q, needs_com_);
  for (FrameGroup& g : frames_) {
    if (g.rows->size()) frame_rows(g);
  }
  for (const TaskBlock& t : tasks_) {
    switch (t.kind) {
      case StepTask::kCom: com_rows(t); break;
      case StepTask::kPosture: posture_rows(t, q); break;
      case StepTask::kDamping: damping_rows(t); break;
      case StepTask::kCoupling: coupling_rows(t, q); break;
      case StepTask::kLinear: linear_rows(t); break;
      case StepTask::kGradient: gradient_rows(t); break;
    }
  }
  const bool inequalities = inequality_rows();
  if (!limits_.empty()) box(q, dt);
  return inequalities && finite_rows();
}

bool Step::inequality_rows() {
  const StepRobot::Impl& r = robot_->impl();
  bool ok = true;
  for (const InequalityBlock& blk : inequalities_) {
    if (blk.kind == StepInequality::kComBox) {
      // tasks/com_box.py: Jcom v within gain/dt (box − c) on the finite sides.
      const double k = blk.params[0];
      for (Index i = 0; i < 3; ++i) {
        for (Index j = 0; j < nv_; ++j) blk.A[i * nv_ + j] = r.data.Jcom(i, j);
        const double c = r.data.com[0](i), lo = blk.params[1 + i], hi = blk.params[4 + i];
        blk.lower[i] = std::isfinite(lo) ? k * (lo - c) : -kInf;
        blk.upper[i] = std::isfinite(hi) ? k * (hi - c) : kInf;
      }
    } else {
      const double* A = blk.params;
      std::copy(A, A + blk.rows * nv_, blk.A);
      std::copy(A + blk.rows * nv_, A + blk.rows * (nv_ + 1), blk.lower);
      std::copy(A + blk.rows * (nv_ + 1), A + blk.rows * (nv_ + 2), blk.upper);
    }
    for (Index i = 0; i < blk.rows; ++i) {
      ok = ok && blk.lower[i] <= blk.upper[i];  // false for NaN too
      for (Index j = 0; j < nv_; ++j) ok = ok && std::isfinite(blk.A[i * nv_ + j]);
    }
  }
  return ok;
}

void Step::com_rows(const TaskBlock& t) {
  const StepRobot::Impl& r = robot_->impl();
  const double scale = t.params[0];
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const Index k = t.rows[i];
    const Index row = t.start + static_cast<Index>(i);
    double* a = t.A + row * nv_;
    for (Index j = 0; j < nv_; ++j) a[j] = r.data.Jcom(k, j);
    // b = −(gain/dt) (c − c*), as the Python layout's multiply(e, gain).
    t.b[row] = (r.data.com[0](k) - t.params[1 + k]) * scale;
  }
}

void Step::posture_rows(const TaskBlock& t, const Eigen::Ref<const Eigen::VectorXd>& q) {
  const StepRobot::Impl& r = robot_->impl();
  const double scale = t.params[0];
  target_ = Eigen::Map<const Eigen::VectorXd>(t.params + 1, r.model.nq);
  e_.resize(nv_);
  pinocchio::difference(r.model, target_, r.q, e_);  // q ⊖ q*
  if (!t.constant_jacobian) {
    dd_.setZero(nv_, nv_);
    pinocchio::dDifference(r.model, target_, r.q, dd_, pinocchio::ARG1);
  }
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const Index s = t.tangent[static_cast<size_t>(t.rows[i])];
    const Index row = t.start + static_cast<Index>(i);
    double* a = t.A + row * nv_;
    if (t.constant_jacobian) {
      std::fill(a, a + nv_, 0.0);
      a[s] = 1.0;
    } else {
      for (Index j = 0; j < nv_; ++j) a[j] = dd_(s, j);
    }
    t.b[row] = e_(s) * scale;
  }
}

void Step::damping_rows(const TaskBlock& t) {
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const Index row = t.start + static_cast<Index>(i);
    double* a = t.A + row * nv_;
    std::fill(a, a + nv_, 0.0);
    a[t.tangent[static_cast<size_t>(t.rows[i])]] = 1.0;
    t.b[row] = 0.0;  // (−gain/dt) · 0: the Python rows are −0.0 · 0 = 0 too
  }
}

void Step::coupling_rows(const TaskBlock& t, const Eigen::Ref<const Eigen::VectorXd>& q) {
  // One row: e = Σ rⱼ qⱼ − offset, J = rⱼ in each joint's column (tasks/joint_coupling.py).
  const double scale = t.params[0];
  double e = 0.0;
  for (size_t j = 0; j < t.config.size(); ++j) e += t.params[2 + j] * q(t.config[j]);
  e -= t.params[1];
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const Index row = t.start + static_cast<Index>(i);
    double* a = t.A + row * nv_;
    std::fill(a, a + nv_, 0.0);
    for (size_t j = 0; j < t.tangent.size(); ++j) a[t.tangent[j]] = t.params[2 + j];
    t.b[row] = e * scale;
  }
}

void Step::linear_rows(const TaskBlock& t) {
  // Constant rows A v ≈ b (tasks/linear.py): copied from the parameter array.
  const double* A = t.params;
  const double* b = t.params + t.own_rows * nv_;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const Index row = t.start + static_cast<Index>(i);
    std::copy(A + t.rows[i] * nv_, A + (t.rows[i] + 1) * nv_, t.A + row * nv_);
    t.b[row] = b[t.rows[i]];
  }
}

void Step::gradient_rows(const TaskBlock& t) {
  // tasks/gradient.py: b = −α Σ w ∇H(q) on the kept rows of I v ≈ b, the terms summed
  // in order from zero as combined_gradient() does.
  const StepRobot::Impl& r = robot_->impl();
  total_.setZero(nv_);
  for (const GradientTerm& term : t.terms) {
    if (!term.posture) {
      for (size_t i = 0; i < term.iq.size(); ++i) {
        const double g = 2.0 * term.c[i] * (r.q(term.iq[i]) - term.center[i]);
        total_(term.iv[i]) += term.weight * g;
      }
      continue;
    }
    target_ = Eigen::Map<const Eigen::VectorXd>(term.ref, r.model.nq);
    e_.resize(nv_);
    pinocchio::difference(r.model, target_, r.q, e_);  // q ⊖ q_ref
    g_ = term.W.size() ? Eigen::VectorXd(term.W * e_) : e_;
    if (term.floating) {
      dd_.setZero(nv_, nv_);
      pinocchio::dDifference(r.model, target_, r.q, dd_, pinocchio::ARG1);
      g_ = dd_.transpose() * Eigen::VectorXd(g_);
    }
    total_ += term.weight * g_;
  }
  const double alpha = t.params[0];
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const Index row = t.start + static_cast<Index>(i);
    double* a = t.A + row * nv_;
    std::fill(a, a + nv_, 0.0);
    a[t.rows[i]] = 1.0;
    t.b[row] = -alpha * total_(t.rows[i]);
  }
}

void Step::box(const Eigen::Ref<const Eigen::VectorXd>& q, double dt) {
  // taskqp/limits/box.py: each limit's box in precedence order, clipped into the box
  // built so far; the sources as its _replay works them out.
  double* lower = out_.lb;
  double* upper = out_.ub;
  lo_.resize(nv_), hi_.resize(nv_);
  std::fill(out_.lower_winner, out_.lower_winner + nv_, -1);
  std::fill(out_.upper_winner, out_.upper_winner + nv_, -1);
  std::fill(out_.clipped, out_.clipped + nv_, 0);
  bool first = true;
  for (const LimitPart& p : limits_) {
    switch (p.kind) {
      case StepLimit::kVelocity:
        for (Index j = 0; j < nv_; ++j) lo_(j) = -p.a[j], hi_(j) = p.a[j];
        break;
      case StepLimit::kAcceleration:
        for (Index j = 0; j < nv_; ++j) {
          const double step = p.a[j] * dt;
          lo_(j) = p.v_prev[j] - step, hi_(j) = p.v_prev[j] + step;
        }
        break;
      case StepLimit::kConfiguration: {
        lo_.setConstant(-kInf), hi_.setConstant(kInf);
        const double scale = p.gain / dt;
        for (size_t i = 0; i < p.iq.size(); ++i) {
          const double qi = q(p.iq[i]);
          lo_(p.iv[i]) = scale * (p.q_min[i] - qi);
          hi_(p.iv[i]) = scale * (p.q_max[i] - qi);
        }
        break;
      }
    }
    if (first) {
      for (Index j = 0; j < nv_; ++j) {
        lower[j] = lo_(j), upper[j] = hi_(j);
        if (lo_(j) > -kInf) out_.lower_winner[j] = p.index;
        if (hi_(j) < kInf) out_.upper_winner[j] = p.index;
      }
      first = false;
      continue;
    }
    for (Index j = 0; j < nv_; ++j) {
      const double L = lower[j], U = upper[j];
      if (hi_(j) < L || lo_(j) > U) out_.clipped[j] = 1;
      const double nl = std::min(std::max(lo_(j), L), U);
      const double nu = std::min(std::max(hi_(j), L), U);
      if (nl > L) out_.lower_winner[j] = p.index;
      if (nu < U) out_.upper_winner[j] = p.index;
      lower[j] = nl, upper[j] = nu;
    }
  }
}

bool Step::finite_rows() const {
  auto finite_row = [&](const double* A, const double* b, Index row) {
    if (!std::isfinite(b[row])) return false;
    const double* a = A + row * nv_;
    for (Index j = 0; j < nv_; ++j) {
      if (!std::isfinite(a[j])) return false;
    }
    return true;
  };
  for (const FrameGroup& g : frames_) {
    for (Index row : g.written) {
      if (!finite_row(g.A, g.b, row)) return false;
    }
  }
  for (const TaskBlock& t : tasks_) {
    for (size_t i = 0; i < t.rows.size(); ++i) {
      if (!finite_row(t.A, t.b, t.start + static_cast<Index>(i))) return false;
    }
  }
  return true;
}

}  // namespace taskqp
