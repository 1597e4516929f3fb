// The SE(3) logarithm and its Jacobian, as the frame task's rows need them
// (docs/theory, eq-frame-rows): e = log6(T_target⁻¹ T_frame), A = Jlog6(e) J_local.
//
// Conventions are Pinocchio's: a twist is (v, ω), linear part first; exp6(v, ω)
// = (exp3(ω), V(ω) v) with V the left Jacobian of SO(3); Jlog6 is the derivative
// of log6(M exp6(δ)) in δ at δ = 0 (a perturbation in the frame's own axes).
#pragma once

#include <Eigen/Dense>

namespace taskqp {

using Matrix3 = Eigen::Matrix3d;
using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

// ω = log3(R), |ω| ≤ π (eq-log3).
Vector3 log3(const Matrix3& R);

// (v, ω) = log6(R, p) (eq-log6).
Vector6 log6(const Matrix3& R, const Vector3& p);

// d log6(M exp6(δ)) / dδ at δ = 0, from the log (v, ω) and p (eq-jlog6).
Matrix6 jlog6(const Vector6& log, const Vector3& p);

}  // namespace taskqp
