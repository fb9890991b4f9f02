// Small quaternion helpers shared by the orientation and trajectory code.
//
// Conventions (session-format.md): Hamilton product, scalar first, unit norm. An orientation
// quaternion q maps sensor-frame vectors into the world frame: v_world = q ⊗ v_sensor ⊗ q*.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ambulo::motion::orientation {

// Rotation by the rotation vector `rv` (axis × angle in rad); exact for any angle.
Eigen::Quaterniond QuatFromRotationVector(const Eigen::Vector3d& rv);

// Rotation vector (axis × angle, angle in [0, π]) of q; the inverse of QuatFromRotationVector.
Eigen::Vector3d RotationVectorFromQuat(const Eigen::Quaterniond& q);

// One strapdown step: q ⊗ Exp(ω·dt), with ω the body-frame angular rate (rad/s) held constant
// over dt (s). The result is normalised.
Eigen::Quaterniond IntegrateBodyRate(const Eigen::Quaterniond& q, const Eigen::Vector3d& omega,
                                     double dt);

// Total rotation angle (rad, in [0, π]) of a ⊗ b*: BROAD's "total error" between an estimate a
// and a reference b (Laidig et al. 2021, Data 6(7):72).
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Rotation about the world z axis by `angle` rad (counter-clockwise seen from above).
Eigen::Quaterniond QuatAboutZ(double angle);

// Heading (rad) of the rotation's world-frame x axis image: atan2 of its (y, x) components.
double Yaw(const Eigen::Quaterniond& q);

// The smallest rotation that takes the direction of `from` onto the direction of `to` (both
// non-zero). For antiparallel vectors it picks a rotation of π about an axis orthogonal to `from`.
Eigen::Quaterniond QuatFromTwoVectors(const Eigen::Vector3d& from, const Eigen::Vector3d& to);

// Wraps an angle to (-π, π].
double WrapAngle(double a);

}  // namespace ambulo::motion::orientation
