// The collision scene's broad phase: a lower bound of every pair's distance
// without a distance query (docs/theory, "Collision avoidance: the velocity damper").
//
// Two bounds, the larger kept:
//   ball bound      d ≥ ‖c_a − c_b‖ − (r_a + r_b)                        (eq-broad-ball)
//   temporal bound  d ≥ d_known − (m_a + m_b)                             (eq-broad-motion)
// with c, r each shape's bounding ball, d_known a bound known earlier (an exact
// distance or a ball bound) and m a shape's motion since: a point within r of
// the centre moves at most |Δc| + r √(3 − tr RᵀR') per step.
//
// The state is a budget per pair, b = d_known + (m_a + m_b) at the time it was
// known, so the temporal bound is b − (m_a + m_b) now. This is the compiled twin
// of taskqp/collision/broad_phase.py, which stays the readable reference; the tests assert
// that the two agree.
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <vector>

namespace taskqp {

class BroadPhase {
 public:
  using Index = Eigen::Index;
  using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

  // first, second: the pairs' shapes (robot shapes first, obstacles after them);
  // slot_of: each robot shape's joint, as an index into the placements place() gets;
  // centres_joint: each robot shape's ball centre in its joint's frame;
  // radii: every shape's ball radius (an obstacle's until set_obstacle changes it).
  BroadPhase(std::vector<int64_t> first, std::vector<int64_t> second,
             std::vector<int64_t> slot_of, Points centres_joint, Eigen::VectorXd radii);

  // Obstacle k moved (or changed size): its pairs' known bounds no longer hold.
  void set_obstacle(Index k, const Eigen::Vector3d& centre, double radius);
  // The joints' world placements, (joints, 4, 4) row-major: ball centres and motion.
  void place(const double* placements, Index joints);
  // Pairs lo..hi−1 are at least bound(i) apart now (a half-space's exact bound).
  void raise_budget(Index lo, Index hi, const Eigen::VectorXd& bound);
  // Pairs whose bound is below limit (m), those that need a query, in increasing order.
  // Pairs the temporal bound cannot rule out get a ball bound, remembered as known.
  std::vector<int64_t> candidates(double limit);
  // Exact distances of some pairs now.
  void remember(const std::vector<int64_t>& pairs, const Eigen::VectorXd& distances);
  // A lower bound of every pair's distance (m).
  Eigen::VectorXd lower_bounds() const;

  const Points& centres() const { return centres_; }
  Index pairs() const { return static_cast<Index>(first_.size()); }
  const std::vector<int64_t>& first() const { return first_; }
  const std::vector<int64_t>& second() const { return second_; }
  const std::vector<int64_t>& slot_of() const { return slot_of_; }

 private:
  double ball_bound(Index p) const;

  std::vector<int64_t> first_, second_, slot_of_;
  Points centres_joint_;
  Eigen::VectorXd radii_;       // every shape's
  Eigen::VectorXd pair_radius_; // r_a + r_b per pair
  Points centres_;              // every shape's ball centre in the world
  Eigen::VectorXd motion_;      // every shape's accumulated motion (m)
  Eigen::VectorXd pair_motion_; // m_a + m_b per pair
  Eigen::VectorXd budget_;      // per pair: known bound + pair motion then
  std::vector<Eigen::Matrix3d> rotations_;  // each joint's last rotation
  std::vector<std::vector<Index>> obstacle_pairs_;
  Index n_robot_ = 0;
  bool placed_ = false;
};

}  // namespace taskqp
