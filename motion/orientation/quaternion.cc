#include "motion/orientation/quaternion.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ambulo::motion::orientation {

Eigen::Quaterniond QuatFromRotationVector(const Eigen::Vector3d& rv) {
  const double angle = rv.norm();
  if (angle < 1e-12) {
    // Second-order series keeps the step exact to rounding for tiny angles.
    Eigen::Quaterniond q(1.0, 0.5 * rv.x(), 0.5 * rv.y(), 0.5 * rv.z());
    return q.normalized();
  }
  const double s = std::sin(0.5 * angle) / angle;
  return {std::cos(0.5 * angle), s * rv.x(), s * rv.y(), s * rv.z()};
}

Eigen::Vector3d RotationVectorFromQuat(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;
  const double angle = 2.0 * std::atan2(s, q.w());
  return v * (angle / s);
}

Eigen::Quaterniond IntegrateBodyRate(const Eigen::Quaterniond& q, const Eigen::Vector3d& omega,
                                     double dt) {
  return (q * QuatFromRotationVector(omega * dt)).normalized();
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = a.normalized() * b.normalized().conjugate();
  const double w = std::clamp(std::abs(d.w()), 0.0, 1.0);
  return 2.0 * std::acos(w);
}

Eigen::Quaterniond QuatAboutZ(double angle) {
  return {std::cos(0.5 * angle), 0.0, 0.0, std::sin(0.5 * angle)};
}

double Yaw(const Eigen::Quaterniond& q) {
  const Eigen::Vector3d x = q * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

Eigen::Quaterniond QuatFromTwoVectors(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  return Eigen::Quaterniond::FromTwoVectors(from, to);
}

double WrapAngle(double a) {
  constexpr double kPi = std::numbers::pi;
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0) a += 2.0 * kPi;
  return a - kPi;
}

}  // namespace ambulo::motion::orientation
