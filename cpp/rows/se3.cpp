#include "rows/se3.hpp"

#include <algorithm>
#include <cmath>

namespace taskqp {

namespace {

Matrix3 skew(const Vector3& w) {
  Matrix3 S;
  S << 0.0, -w(2), w(1), w(2), 0.0, -w(0), -w(1), w(0), 0.0;
  return S;
}

// β(θ) = 1/θ² − cot(θ/2)/(2θ), the [ω]×² coefficient of both V⁻¹ and the inverse
// right Jacobian of SO(3); and β'(θ)/θ. Their closed forms cancel badly for small
// θ, where the series take over (both multiply terms of order θ² or θ³, so the
// switch point only needs to keep the division finite).
double beta(double theta) {
  if (theta < 1e-3) return 1.0 / 12.0 + theta * theta / 720.0;
  const double half = 0.5 * theta;
  return 1.0 / (theta * theta) - std::cos(half) / (2.0 * theta * std::sin(half));
}

double beta_prime_over_theta(double theta) {
  if (theta < 1e-3) return 1.0 / 360.0 + theta * theta / 7560.0;
  const double half = 0.5 * theta;
  const double s = std::sin(half);
  const double t2 = theta * theta;
  return -2.0 / (t2 * t2) + 1.0 / (4.0 * t2 * s * s) + std::cos(half) / (2.0 * t2 * theta * s);
}

}  // namespace

// θ from atan2(sin θ, cos θ) with sin θ = ‖vee(R − Rᵀ)‖/2: accurate near 0 and π.
// Away from π the axis is vee(R − Rᵀ)/‖·‖; near π that vector vanishes and the
// axis comes from the symmetric part, (R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ,
// its sign from vee(R − Rᵀ).
Vector3 log3(const Matrix3& R) {
  const Vector3 w(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double c = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  const double s = 0.5 * w.norm();
  const double theta = std::atan2(s, c);
  if (theta < 1e-6) return 0.5 * (1.0 + theta * theta / 6.0) * w;  // θ/sin θ ≈ 1 + θ²/6
  if (c > -0.8) return (theta / (2.0 * s)) * w;
  const Matrix3 B = 0.5 * (R + R.transpose()) - c * Matrix3::Identity();
  Eigen::Index i = 0;
  B.diagonal().maxCoeff(&i);
  Vector3 u = B.col(i) / std::sqrt(B(i, i) * (1.0 - c));
  if (u.dot(w) < 0.0) u = -u;
  return theta * u.normalized();
}

// v = V(ω)⁻¹ p with V⁻¹ = I − ½[ω]× + β(θ)[ω]×².
Vector6 log6(const Matrix3& R, const Vector3& p) {
  const Vector3 omega = log3(R);
  const double theta = omega.norm();
  const Vector3 wp = omega.cross(p);
  Vector6 out;
  out.head<3>() = p - 0.5 * wp + beta(theta) * omega.cross(wp);
  out.tail<3>() = omega;
  return out;
}

// With M exp6(δ) = (R exp3(δω), p + R δv) to first order:
//   ω' = ω + Jr⁻¹(ω) δω,  v' = V⁻¹(ω) (p + R δv) + D δω',
// and V⁻¹(ω) R = Jr⁻¹(ω) = I + ½[ω]× + β(θ)[ω]×², so
//   Jlog6 = [ Jr⁻¹   D Jr⁻¹ ;  0   Jr⁻¹ ],
//   D = ∂(V⁻¹(ω) p)/∂ω = ½[p]× + β (ω·p I + ω pᵀ − 2 p ωᵀ) + (β'/θ) (ω × (ω × p)) ωᵀ.
Matrix6 jlog6(const Vector6& log, const Vector3& p) {
  const Vector3 omega = log.tail<3>();
  const double theta = omega.norm();
  const double b = beta(theta);
  const Matrix3 W = skew(omega);
  const Matrix3 Jr_inv = Matrix3::Identity() + 0.5 * W + b * W * W;
  const Matrix3 D = 0.5 * skew(p) +
                    b * (omega.dot(p) * Matrix3::Identity() + omega * p.transpose() -
                         2.0 * p * omega.transpose()) +
                    beta_prime_over_theta(theta) * omega.cross(omega.cross(p)) *
                        omega.transpose();
  Matrix6 J = Matrix6::Zero();
  J.topLeftCorner<3, 3>() = Jr_inv;
  J.topRightCorner<3, 3>() = D * Jr_inv;
  J.bottomRightCorner<3, 3>() = Jr_inv;
  return J;
}

}  // namespace taskqp
