// The collision scene stepped in C++: the robot's convex shapes and the obstacles
// as coal geometry, the broad phase, coal's signed distances and the damper rows
// (docs/theory, theory-collision: eq-broad-ball, eq-broad-motion, eq-damper,
// eq-damper-rate).
//
// It holds its own coal shapes, built once from the shapes' parameters (a hull
// from its vertices), and places them from the joints' world placements, so a
// control step crosses into Python only to hand over the placements and to get
// the rows. Each pair keeps its last GJK direction and support vertices as the
// next query's starting guess (coal's CachedGuess): between control steps the
// shapes move little, so GJK starts near its answer.
//
// The compiled twin of taskqp/collision/scene.py's queries through pinocchio;
// the tests hold the two to the same distances, witnesses and rows.
#pragma once

#include <coal/collision_data.h>
#include <coal/distance.h>

#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <vector>

#include "collision/broad_phase.hpp"

namespace taskqp {

// One shape: kind 0 a convex hull of `points` (params: keep_triangles), 1 a sphere
// (radius), 2 a box (half sides x, y, z), 3 a capsule (radius, half length), 4 a
// cylinder (radius, half length), 5 a half-space n·x ≤ d (n x, y, z, d); lengths in m.
struct ShapeSpec {
  int kind = 0;
  std::vector<double> params;
  BroadPhase::Points points;
};

class CoalScene {
 public:
  using Index = Eigen::Index;
  using Points = BroadPhase::Points;
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // shapes: the robot's (n_robot = local.size()), then the obstacles'; slot_of,
  // centres_joint and radii as BroadPhase takes them; local: each robot shape's
  // placement in its joint's frame (4 x 4).
  CoalScene(const std::vector<ShapeSpec>& shapes, std::vector<int64_t> slot_of,
            const std::vector<Eigen::Matrix4d>& local, std::vector<int64_t> first,
            std::vector<int64_t> second, Points centres_joint, Eigen::VectorXd radii,
            double gjk_tolerance, int epa_max_iterations);

  // Obstacle k's world pose and bounding ball (its pairs' known bounds are dropped).
  void set_obstacle(Index k, const Eigen::Matrix4d& pose, const Eigen::Vector3d& centre,
                    double radius);
  // The joints' world placements (joints, 4, 4) row-major: shapes and broad phase.
  void place(const double* placements, Index joints);
  void raise_budget(Index lo, Index hi, const Eigen::VectorXd& bound) {
    broad_.raise_budget(lo, hi, bound);
  }
  std::vector<int64_t> candidates(double limit) { return broad_.candidates(limit); }
  Eigen::VectorXd lower_bounds() const { return broad_.lower_bounds(); }
  const Points& centres() const { return broad_.centres(); }

  // Signed distances (m) of `pairs` (±DBL_MAX where coal could not compute one),
  // remembered by the broad phase; their witnesses are kept for witness() and rows().
  Eigen::VectorXd distances(const std::vector<int64_t>& pairs);
  // Pair k's last distance, nearest points (world, m) and unit normal (first to second).
  void witness(Index k, double& distance, Eigen::Vector3d& p1, Eigen::Vector3d& p2,
               Eigen::Vector3d& normal) const;
  // The damper rows of `pairs` (their last distances, eq-damper) into A and lower.
  void damper_rows(const std::vector<int64_t>& pairs, const Eigen::Ref<const Eigen::MatrixXd>& J_world,
                   const Eigen::Ref<const RowMatrix>& support_difference, double ds, double di,
                   double xi, double* A, double* lower) const;

  Index pairs() const { return broad_.pairs(); }

 private:
  BroadPhase broad_;  // also holds the pairs and each robot shape's joint slot
  std::vector<std::shared_ptr<coal::CollisionGeometry>> shapes_;
  std::vector<coal::Transform3s> local_;  // robot shapes, in their joint's frame
  std::vector<coal::Transform3s> world_;  // every shape
  std::vector<coal::ComputeDistance> queries_;  // per pair
  std::vector<coal::DistanceRequest> requests_;
  std::vector<coal::DistanceResult> results_;
};

}  // namespace taskqp
