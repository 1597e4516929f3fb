#include "collision/coal_scene.hpp"

#include <coal/shape/convex.h>
#include <coal/shape/geometric_shapes.h>

#include <stdexcept>
#include <utility>

#include "collision/damper_rows.hpp"

namespace taskqp {

namespace {

coal::Transform3s transform_of(const Eigen::Matrix4d& H) {
  return coal::Transform3s(H.topLeftCorner<3, 3>(), H.topRightCorner<3, 1>());
}

void need(const ShapeSpec& spec, size_t count) {
  if (spec.params.size() != count) throw std::invalid_argument("CoalScene: shape parameters");
}

std::shared_ptr<coal::CollisionGeometry> make_shape(const ShapeSpec& spec) {
  const std::vector<double>& p = spec.params;
  switch (spec.kind) {
    case 0: {
      need(spec, 1);
      auto points = std::make_shared<std::vector<coal::Vec3s>>();
      for (Eigen::Index i = 0; i < spec.points.rows(); ++i) {
        points->push_back(spec.points.row(i).transpose());
      }
      if (points->size() < 4) throw std::invalid_argument("CoalScene: a hull needs 4 points");
      const unsigned int n = static_cast<unsigned int>(points->size());
      // The hull of a hull's vertices is that hull (qhull, as coal builds it in Python).
      return std::shared_ptr<coal::CollisionGeometry>(
          coal::ConvexBase::convexHull(points, n, p[0] != 0.0, "Qt"));
    }
    case 1:
      need(spec, 1);
      return std::make_shared<coal::Sphere>(p[0]);
    case 2:
      need(spec, 3);
      return std::make_shared<coal::Box>(2.0 * p[0], 2.0 * p[1], 2.0 * p[2]);
    case 3:
      need(spec, 2);
      return std::make_shared<coal::Capsule>(p[0], 2.0 * p[1]);
    case 4:
      need(spec, 2);
      return std::make_shared<coal::Cylinder>(p[0], 2.0 * p[1]);
    case 5:
      need(spec, 4);
      return std::make_shared<coal::Halfspace>(coal::Vec3s(p[0], p[1], p[2]), p[3]);
    default:
      throw std::invalid_argument("CoalScene: unknown shape kind");
  }
}

}  // namespace

CoalScene::CoalScene(const std::vector<ShapeSpec>& shapes, std::vector<int64_t> slot_of,
                     const std::vector<Eigen::Matrix4d>& local, std::vector<int64_t> first,
                     std::vector<int64_t> second, Points centres_joint, Eigen::VectorXd radii,
                     double gjk_tolerance, int epa_max_iterations)
    : broad_(std::move(first), std::move(second), std::move(slot_of), std::move(centres_joint),
             std::move(radii)) {
  if (local.size() != broad_.slot_of().size() || shapes.size() < local.size()) {
    throw std::invalid_argument("CoalScene: one local placement per robot shape");
  }
  for (const ShapeSpec& spec : shapes) {
    shapes_.push_back(make_shape(spec));
    shapes_.back()->computeLocalAABB();
  }
  for (const Eigen::Matrix4d& H : local) local_.push_back(transform_of(H));
  world_.assign(shapes_.size(), coal::Transform3s::Identity());
  const Index np = broad_.pairs();
  queries_.reserve(static_cast<size_t>(np));
  for (Index p = 0; p < np; ++p) {
    queries_.emplace_back(shapes_[broad_.first()[p]].get(), shapes_[broad_.second()[p]].get());
  }
  coal::DistanceRequest request;
  request.enable_signed_distance = true;
  request.gjk_tolerance = gjk_tolerance;
  request.epa_max_iterations = static_cast<size_t>(epa_max_iterations);
  request.gjk_initial_guess = coal::GJKInitialGuess::CachedGuess;
  requests_.assign(static_cast<size_t>(np), request);
  results_.resize(static_cast<size_t>(np));
}

void CoalScene::set_obstacle(Index k, const Eigen::Matrix4d& pose, const Eigen::Vector3d& centre,
                             double radius) {
  const Index shape = static_cast<Index>(local_.size()) + k;
  if (k < 0 || shape >= static_cast<Index>(shapes_.size())) {
    throw std::out_of_range("CoalScene: no such obstacle");
  }
  world_[shape] = transform_of(pose);
  broad_.set_obstacle(k, centre, radius);
}

void CoalScene::place(const double* placements, Index joints) {
  broad_.place(placements, joints);
  const std::vector<int64_t>& slot_of = broad_.slot_of();
  for (size_t g = 0; g < local_.size(); ++g) {
    const Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> H(placements + 16 * slot_of[g]);
    world_[g] = transform_of(H) * local_[g];  // the shape in the world: joint ∘ local
  }
}

Eigen::VectorXd CoalScene::distances(const std::vector<int64_t>& pairs_now) {
  Eigen::VectorXd out(static_cast<Index>(pairs_now.size()));
  for (size_t i = 0; i < pairs_now.size(); ++i) {
    const int64_t p = pairs_now[i];
    if (p < 0 || p >= pairs()) throw std::out_of_range("CoalScene: no such pair");
    coal::DistanceResult& result = results_[p];
    result.clear();
    out(static_cast<Index>(i)) =
        queries_[p](world_[broad_.first()[p]], world_[broad_.second()[p]], requests_[p], result);
    requests_[p].updateGuess(result);  // the next step starts GJK where this one ended
  }
  broad_.remember(pairs_now, out);
  return out;
}

void CoalScene::witness(Index k, double& distance, Eigen::Vector3d& p1, Eigen::Vector3d& p2,
                        Eigen::Vector3d& normal) const {
  if (k < 0 || k >= pairs()) throw std::out_of_range("CoalScene: no such pair");
  const coal::DistanceResult& result = results_[k];
  distance = result.min_distance;
  p1 = result.nearest_points[0];
  p2 = result.nearest_points[1];
  normal = result.normal;
}

void CoalScene::damper_rows(const std::vector<int64_t>& pairs_now,
                            const Eigen::Ref<const Eigen::MatrixXd>& J_world,
                            const Eigen::Ref<const RowMatrix>& support_difference, double ds,
                            double di, double xi, double* A, double* lower) const {
  const Index m = static_cast<Index>(pairs_now.size());
  Points normals(m, 3), points(m, 3);
  Eigen::VectorXd distances(m);
  for (Index i = 0; i < m; ++i) {
    const coal::DistanceResult& result = results_[pairs_now[i]];
    normals.row(i) = result.normal.transpose();
    points.row(i) = result.nearest_points[0].transpose();
    distances(i) = result.min_distance;
  }
  const DamperRows in{normals, points, J_world, support_difference, pairs_now.data(),
                      distances.data()};
  taskqp::damper_rows(in, ds, di, xi, A, lower);
}

}  // namespace taskqp
