#include "step/projection.hpp"

#include "step/robot_impl.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <set>

namespace taskqp {

namespace {

using RowMatrix4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;

// The constants of taskqp/problem/projection.py, with the same meaning.
constexpr double kBoundSlack = 1e-15;    // _BOUND_SLACK
constexpr double kAtBound = 1e-12;       // _AT_BOUND
constexpr int kHalvings = 2;             // _HALVINGS
constexpr double kReuseRate = 0.1;       // _REUSE_RATE
constexpr double kGramCondition = 1e8;   // _GRAM_CONDITION

// δq = −J⁺ r (MinimumNorm): Jᵀ (J Jᵀ)⁻¹ by Cholesky when λ_min(J Jᵀ) exceeds
// max(eps², trace/1e8) (then the truncation keeps every singular value), else the
// truncated SVD.
class MinimumNorm {
 public:
  MinimumNorm(const MatrixXd& J, double eps) : J_(J) {
    const Index m = J.rows(), n = J.cols();
    if (m > 0 && m <= n) {
      const MatrixXd G = J * J.transpose();
      const double threshold = std::max(eps * eps, G.trace() / kGramCondition);
      const MatrixXd shifted = G - threshold * MatrixXd::Identity(m, m);
      if (Eigen::LLT<MatrixXd>(shifted).info() == Eigen::Success) {
        llt_.compute(G);
        gram_ = llt_.info() == Eigen::Success;
      }
    }
    if (!gram_) {
      Eigen::JacobiSVD<MatrixXd> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
      const VectorXd& S = svd.singularValues();
      pinv_.setZero(n, m);
      for (Index k = 0; k < S.size(); ++k) {
        if (S(k) > eps) pinv_ += svd.matrixV().col(k) * (svd.matrixU().col(k).transpose() / S(k));
      }
    }
  }
  VectorXd operator()(const VectorXd& r) const {
    if (gram_) return -(J_.transpose() * llt_.solve(r));
    return -(pinv_ * r);
  }
  const MatrixXd& J() const { return J_; }

 private:
  MatrixXd J_;
  bool gram_ = false;
  Eigen::LLT<MatrixXd> llt_;
  MatrixXd pinv_;
};

// One Jacobian's corrections within lo ≤ δq ≤ hi (_BoundedStep): the minimum-norm
// answer when it fits, else the box's least squares min ½‖J δq + r‖² + ½ μ‖δq‖².
class BoundedStep {
 public:
  BoundedStep(const MatrixXd& J, double eps)
      : minimum_norm_(J, eps), mu_(std::max(eps * eps, 1e-12)) {}

  // False if the box QP failed.
  bool operator()(const VectorXd& r, const VectorXd& lo, const VectorXd& hi, VectorXd& dq) {
    dq = minimum_norm_(r);
    bool outside = false;
    for (Index i = 0; i < dq.size(); ++i) {
      outside = outside || dq(i) < lo(i) - kBoundSlack || dq(i) > hi(i) + kBoundSlack;
    }
    if (!outside) return true;
    const MatrixXd& J = minimum_norm_.J();
    const Index n = J.cols();
    const VectorXd lb = lo.cwiseMin(0.0), ub = hi.cwiseMax(0.0);  // 0 stays feasible
    if (H_.size() == 0) {
      H_ = J.transpose() * J;
      H_.diagonal().array() += mu_;
    }
    const VectorXd g = J.transpose() * r;
    VectorXd x(n);
    if (box_qp(H_.data(), g.data(), lb.data(), ub.data(), n, x.data()) != 0) return false;
    dq = x.cwiseMax(lb).cwiseMin(ub);  // the solver's rounding
    for (Index i = 0; i < n; ++i) {
      if ((dq(i) <= lb(i) + kAtBound && std::isfinite(lb(i))) ||
          (dq(i) >= ub(i) - kAtBound && std::isfinite(ub(i)))) {
        limited.insert(i);
      }
    }
    return true;
  }

  std::set<int64_t> limited;

 private:
  MinimumNorm minimum_norm_;
  double mu_;
  MatrixXd H_;
};

}  // namespace

Projection::Projection(const StepRobot& robot, std::vector<FrameBlock> frames,
                       std::vector<int64_t> frame_ids, std::vector<ComBlock> coms,
                       std::vector<std::array<Index, 3>> segments, Index m)
    : robot_(std::make_unique<StepRobot>(robot)),
      frame_ids_(std::move(frame_ids)),
      coms_(std::move(coms)),
      segments_(std::move(segments)),
      m_(m),
      nv_(robot.nv()) {
  const size_t k = frame_ids_.size();
  frame_rows_ = std::make_unique<FrameRows>(std::move(frames), nv_);
  placements_.assign(16 * k, 0.0);
  scale_.assign(k, -1.0);  // b = −e: gain 1, no feed-forward
  ff_.assign(6 * k, 0.0);
  b_.assign(static_cast<size_t>(m_), 0.0);
  A_.setZero(m_, nv_);
}

Projection::~Projection() = default;

void Projection::evaluate(const VectorXd& q, VectorXd& r, double& pos, double& rot,
                          bool jacobian) {
  StepRobot::Impl& R = robot_->impl();
  R.q = q;
  // Without the Jacobian (the check of a step, which most steps pass): the placements
  // and the CoM alone, a forward pass each instead of the Jacobians' passes.
  if (jacobian) {
    pinocchio::computeJointJacobians(R.model, R.data, R.q);
  } else {
    pinocchio::forwardKinematics(R.model, R.data, R.q);
  }
  for (int64_t fid : frame_ids_) {
    pinocchio::updateFramePlacement(R.model, R.data, static_cast<pinocchio::FrameIndex>(fid));
  }
  if (!coms_.empty()) {
    if (jacobian) {
      pinocchio::jacobianCenterOfMass(R.model, R.data, R.q, false);
    } else {
      pinocchio::centerOfMass(R.model, R.data, R.q, false);
    }
  }
  r.resize(m_);
  if (!frame_ids_.empty()) {
    for (size_t i = 0; i < frame_ids_.size(); ++i) {
      Eigen::Map<RowMatrix4>(placements_.data() + 16 * i) =
          R.data.oMf[static_cast<size_t>(frame_ids_[i])].toHomogeneousMatrix();
    }
    if (jacobian) {
      frame_rows_->fill(R.data.J, placements_.data(), frame_targets_, scale_.data(),
                        ff_.data(), A_.data(), b_.data());
    } else {
      frame_rows_->fill_b(placements_.data(), frame_targets_, scale_.data(), ff_.data(),
                          b_.data());
    }
  }
  for (size_t c = 0; c < coms_.size(); ++c) {
    const ComBlock& blk = coms_[c];
    for (size_t i = 0; i < blk.rows.size(); ++i) {
      const Index row = blk.start + static_cast<Index>(i);
      const int k = blk.rows[i];
      if (jacobian) A_.row(row) = R.data.Jcom.row(k);
      b_[static_cast<size_t>(row)] = -(R.data.com[0](k) - com_targets_[3 * c + k]);
    }
  }
  for (Index i = 0; i < m_; ++i) r(i) = -b_[static_cast<size_t>(i)];
  if (row_target_ != nullptr) r -= Eigen::Map<const VectorXd>(row_target_, m_);
  double p = 0.0, o = 0.0;
  for (const auto& s : segments_) {
    p = std::max(p, r.segment(s[0], s[1] - s[0]).squaredNorm());
    o = std::max(o, r.segment(s[1], s[2] - s[1]).squaredNorm());
  }
  pos = std::sqrt(p), rot = std::sqrt(o);
}

ProjectionOutcome Projection::correct(const Eigen::Ref<const VectorXd>& q0,
                                      const Eigen::Ref<const VectorXd>& v, double dt,
                                      const double* lower, const double* upper,
                                      const double* frame_targets, const double* com_targets,
                                      const double* row_target,
                                      const ProjectionSettings& settings, double* v_out) {
  frame_targets_ = frame_targets, com_targets_ = com_targets, row_target_ = row_target;
  const pinocchio::Model& model = robot_->impl().model;
  const VectorXd q_start = q0;
  VectorXd q(model.nq), step_v = v * dt;
  pinocchio::integrate(model, q_start, step_v, q);
  ProjectionOutcome out;
  VectorXd r;
  double pos = 0.0, rot = 0.0;
  evaluate(q, r, pos, rot, false);
  out.initial_position = out.position = pos;
  out.initial_orientation = out.orientation = rot;
  const double tol = settings.tolerance;
  if (std::max(pos, rot) <= tol) return out;  // the usual step: nothing more to pay
  evaluate(q, r, pos, rot, true);  // the Jacobian the first correction starts from
  VectorXd lo(nv_), hi(nv_);
  for (Index j = 0; j < nv_; ++j) lo(j) = (lower[j] - v(j)) * dt, hi(j) = (upper[j] - v(j)) * dt;
  VectorXd moved = VectorXd::Zero(nv_), dq, trial(model.nq), r_new;
  std::unique_ptr<BoundedStep> step;
  std::set<int64_t> limited;
  while (std::max(pos, rot) > tol && out.iterations < settings.max_iterations) {
    if (!step) step = std::make_unique<BoundedStep>(MatrixXd(A_), settings.eps);
    if (!(*step)(r, lo - moved, hi - moved, dq)) {
      out.failed = true;
      return out;
    }
    bool better = false;
    double pos_new = 0.0, rot_new = 0.0;
    for (int h = 0; h <= kHalvings; ++h) {
      pinocchio::integrate(model, q, dq, trial);
      evaluate(trial, r_new, pos_new, rot_new, true);
      if (std::max(pos_new, rot_new) < std::max(pos, rot)) {
        better = true;
        break;
      }
      dq *= 0.5;
    }
    if (!better) break;  // no step helped: stay
    limited.insert(step->limited.begin(), step->limited.end());
    if (std::max(pos_new, rot_new) > kReuseRate * std::max(pos, rot)) step.reset();
    moved += dq;
    q = trial, r = r_new, pos = pos_new, rot = rot_new;
    ++out.iterations;
  }
  out.position = pos, out.orientation = rot;
  out.converged = std::max(pos, rot) <= tol;
  out.limited.assign(limited.begin(), limited.end());
  if (out.iterations) {
    VectorXd dv(nv_);
    pinocchio::difference(model, q_start, q, dv);
    Eigen::Map<VectorXd>(v_out, nv_) = dv / dt;
  }
  return out;
}

}  // namespace taskqp
