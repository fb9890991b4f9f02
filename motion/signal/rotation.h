// Rotation helpers shared by the virtual IMU and the calibrator: SO(3) log map, body rates from
// orientation sequences, hemisphere-consistent quaternion smoothing and the Markley quaternion
// average. Quaternions are Eigen::Quaterniond (Hamilton, scalar w); a rotation R_ab maps
// vectors in frame b into frame a.
#pragma once

#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "motion/core/status.h"
#include "motion/signal/smoothing.h"

namespace ambulo::motion::signal {

// Rotation vector θ·n of R (|θ| ≤ π), accurate near 0 and π.
Eigen::Vector3d LogMap(const Eigen::Quaterniond& q);
Eigen::Quaterniond ExpMap(const Eigen::Vector3d& rotation_vector);

// Body-frame angular rate (rad/s) at every sample of an orientation sequence q_i (body ->
// world): the mean of the two adjacent increments log(q_{i−1}* q_i)/dt and log(q_i* q_{i+1})/dt,
// one-sided at the ends. This is what a gyroscope rigidly attached to the body reads.
std::vector<Eigen::Vector3d> BodyRates(std::span<const double> t,
                                       std::span<const Eigen::Quaterniond> q);

// Flips signs so that successive quaternions lie in the same hemisphere (q_i · q_{i−1} ≥ 0).
void MakeContinuous(std::vector<Eigen::Quaterniond>& q);

// Smooths a quaternion sequence component-wise after MakeContinuous and renormalizes; a fair
// approximation for the small angular spread inside one smoothing window.
StatusOr<std::vector<Eigen::Quaterniond>> SmoothQuaternions(
    std::span<const double> t, std::span<const Eigen::Quaterniond> q, const SmoothingParams& p);

// Weighted average of unit quaternions (Markley, Cheng, Crassidis, Oshman 2007, "Averaging
// quaternions", J. Guid. Control Dyn. 30(4)): the eigenvector of Σ w_i q_i q_iᵀ with the largest
// eigenvalue, sign chosen with w ≥ 0. Inputs are hemisphere-aligned to the first one first (the
// result does not depend on signs; this only makes `spread` meaningful). Empty input -> identity.
Eigen::Quaterniond AverageQuaternions(std::span<const Eigen::Quaterniond> q,
                                      std::span<const double> weights = {});

// Angle of a rotation in radians, in [0, π].
double RotationAngle(const Eigen::Quaterniond& q);
// Angle between two rotations in radians (angle of a* b).
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

}  // namespace ambulo::motion::signal
