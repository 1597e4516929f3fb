// The collision task's rows: the velocity damper of every pair inside the influence
// distance (docs/theory, eq-damper and eq-damper-rate).
//
//     ḋ = nᵀ (J₂(p₂) − J₁(p₁)) v ≥ −ξ (d − dₛ)/(dᵢ − dₛ)
//
// With Pinocchio's world-axes Jacobian J^W (twists at the world origin), the point
// p of a shape moves at J_v v + (J_ω v) × p, so nᵀ J(p) = [n; p × n]ᵀ J^W. Since
// p₂ − p₁ = d n is parallel to n, p₁ × n = p₂ × n: both sides share w = [n; p₁ × n],
// and a pair's row is wᵀ J^W on the columns that move the second shape only, minus
// those that move the first only (support_difference: +1, −1 or 0 per column).
//
// The compiled twin of damper_rows() in taskqp/collision/damper_rows.py (the
// reference the tests hold it to).
#pragma once

#include <Eigen/Dense>

#include <cstdint>

namespace taskqp {

struct DamperRows {
  using Points = Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>;
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  Points normals;  // m x 3: unit normals from the first shape to the second
  Points points;   // m x 3: nearest points on the first shapes (world, m)
  Eigen::Ref<const Eigen::MatrixXd> J_world;          // 6 x nv
  Eigen::Ref<const RowMatrix> support_difference;     // pairs x nv
  const int64_t* pairs;                               // m pair indices
  const double* distances;                            // m signed distances (m)
};

// Writes rows 0..m−1 of A (row-major, nv columns) and their lower sides; the
// damper's gain xi (m/s), safety ds and influence di distances (m).
void damper_rows(const DamperRows& in, double ds, double di, double xi, double* A,
                 double* lower);

}  // namespace taskqp
