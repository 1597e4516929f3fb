#include "collision/broad_phase.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace taskqp {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

BroadPhase::BroadPhase(std::vector<int64_t> first, std::vector<int64_t> second,
                       std::vector<int64_t> slot_of, Points centres_joint, Eigen::VectorXd radii)
    : first_(std::move(first)),
      second_(std::move(second)),
      slot_of_(std::move(slot_of)),
      centres_joint_(std::move(centres_joint)),
      radii_(std::move(radii)) {
  n_robot_ = static_cast<Index>(slot_of_.size());
  const Index shapes = radii_.size();
  if (first_.size() != second_.size() || centres_joint_.rows() != n_robot_ || shapes < n_robot_) {
    throw std::invalid_argument("BroadPhase: inconsistent sizes");
  }
  const Index np = pairs();
  pair_radius_.resize(np);
  obstacle_pairs_.resize(static_cast<size_t>(shapes - n_robot_));
  for (Index p = 0; p < np; ++p) {
    const int64_t a = first_[p], b = second_[p];
    if (a < 0 || a >= n_robot_ || b < 0 || b >= shapes) {
      throw std::invalid_argument("BroadPhase: a pair names an unknown shape");
    }
    pair_radius_(p) = radii_(a) + radii_(b);
    if (b >= n_robot_) obstacle_pairs_[static_cast<size_t>(b - n_robot_)].push_back(p);
  }
  for (int64_t s : slot_of_) {
    if (s < 0) throw std::invalid_argument("BroadPhase: negative joint slot");
  }
  centres_.setZero(shapes, 3);
  motion_.setZero(shapes);
  pair_motion_.setZero(np);
  budget_.setConstant(np, -kInf);
}

void BroadPhase::set_obstacle(Index k, const Eigen::Vector3d& centre, double radius) {
  if (k < 0 || k >= static_cast<Index>(obstacle_pairs_.size())) {
    throw std::out_of_range("BroadPhase: no such obstacle");
  }
  const Index shape = n_robot_ + k;
  centres_.row(shape) = centre.transpose();
  radii_(shape) = radius;
  for (Index p : obstacle_pairs_[static_cast<size_t>(k)]) {
    pair_radius_(p) = radii_(first_[p]) + radius;
    budget_(p) = -kInf;  // moved: what was known of its pairs no longer holds
  }
}

void BroadPhase::place(const double* placements, Index joints) {
  std::vector<double> turn(static_cast<size_t>(joints), 0.0);
  std::vector<Eigen::Matrix3d> rotations(static_cast<size_t>(joints));
  for (Index j = 0; j < joints; ++j) {
    const Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> H(placements + 16 * j);
    rotations[j] = H.topLeftCorner<3, 3>();
    if (placed_) {
      // ‖R' − R‖₂ = √(3 − tr RᵀR') (eq-broad-motion); tr RᵀR' = Σ R ∘ R'.
      const double trace = rotations_[j].cwiseProduct(rotations[j]).sum();
      turn[j] = std::sqrt(std::max(3.0 - trace, 0.0));
    }
  }
  for (Index g = 0; g < n_robot_; ++g) {
    const Index j = slot_of_[g];
    if (j >= joints) throw std::out_of_range("BroadPhase: joint slot past the placements");
    const Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> H(placements + 16 * j);
    const Eigen::Vector3d c =
        H.topLeftCorner<3, 3>() * centres_joint_.row(g).transpose() + H.topRightCorner<3, 1>();
    if (placed_) {
      motion_(g) += (c - centres_.row(g).transpose()).norm() + radii_(g) * turn[j];
    }
    centres_.row(g) = c.transpose();
  }
  if (placed_) {
    for (Index p = 0; p < pairs(); ++p) pair_motion_(p) = motion_(first_[p]) + motion_(second_[p]);
  }
  rotations_ = std::move(rotations);
  placed_ = true;
}

void BroadPhase::raise_budget(Index lo, Index hi, const Eigen::VectorXd& bound) {
  if (lo < 0 || hi > pairs() || hi - lo != bound.size()) {
    throw std::out_of_range("BroadPhase: raise_budget range");
  }
  for (Index p = lo; p < hi; ++p) {
    budget_(p) = std::max(budget_(p), bound(p - lo) + pair_motion_(p));
  }
}

double BroadPhase::ball_bound(Index p) const {
  // eq-broad-ball (−inf for a half-space: its radius is +inf)
  return (centres_.row(first_[p]) - centres_.row(second_[p])).norm() - pair_radius_(p);
}

std::vector<int64_t> BroadPhase::candidates(double limit) {
  std::vector<int64_t> out;
  for (Index p = 0; p < pairs(); ++p) {
    if (!(budget_(p) - pair_motion_(p) < limit)) continue;  // eq-broad-motion rules it out
    const double bound = ball_bound(p);
    budget_(p) = bound + pair_motion_(p);
    if (bound < limit) out.push_back(p);
  }
  return out;
}

void BroadPhase::remember(const std::vector<int64_t>& pairs_now,
                          const Eigen::VectorXd& distances) {
  if (static_cast<Index>(pairs_now.size()) != distances.size()) {
    throw std::invalid_argument("BroadPhase: one distance per pair");
  }
  for (size_t i = 0; i < pairs_now.size(); ++i) {
    const int64_t p = pairs_now[i];
    if (p < 0 || p >= pairs()) throw std::out_of_range("BroadPhase: no such pair");
    budget_(p) = distances(static_cast<Index>(i)) + pair_motion_(p);
  }
}

Eigen::VectorXd BroadPhase::lower_bounds() const {
  Eigen::VectorXd out(pairs());
  for (Index p = 0; p < pairs(); ++p) {
    out(p) = std::max(ball_bound(p), budget_(p) - pair_motion_(p));
  }
  return out;
}

}  // namespace taskqp
