#include "motion/signal/rotation.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace ambulo::motion::signal {

Eigen::Vector3d LogMap(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;  // first order; exact enough at this size
  const double angle = 2.0 * std::atan2(s, q.w());
  return v * (angle / s);
}

Eigen::Quaterniond ExpMap(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle < 1e-12) {
    Eigen::Quaterniond q(1.0, 0.5 * r.x(), 0.5 * r.y(), 0.5 * r.z());
    return q.normalized();
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, r / angle));
}

std::vector<Eigen::Vector3d> BodyRates(std::span<const double> t,
                                       std::span<const Eigen::Quaterniond> q) {
  const std::size_t n = q.size();
  std::vector<Eigen::Vector3d> w(n, Eigen::Vector3d::Zero());
  if (n < 2 || t.size() != n) return w;
  std::vector<Eigen::Vector3d> inc(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double dt = t[i + 1] - t[i];
    inc[i] = dt > 0 ? Eigen::Vector3d(LogMap(q[i].conjugate() * q[i + 1]) / dt)
                    : Eigen::Vector3d::Zero();
  }
  w[0] = inc[0];
  w[n - 1] = inc[n - 2];
  for (std::size_t i = 1; i + 1 < n; ++i) w[i] = 0.5 * (inc[i - 1] + inc[i]);
  return w;
}

void MakeContinuous(std::vector<Eigen::Quaterniond>& q) {
  for (std::size_t i = 1; i < q.size(); ++i) {
    if (q[i].coeffs().dot(q[i - 1].coeffs()) < 0) q[i].coeffs() = -q[i].coeffs();
  }
}

StatusOr<std::vector<Eigen::Quaterniond>> SmoothQuaternions(
    std::span<const double> t, std::span<const Eigen::Quaterniond> q_in, const SmoothingParams& p) {
  std::vector<Eigen::Quaterniond> q(q_in.begin(), q_in.end());
  if (t.size() != q.size()) return InvalidArgument("quaternion smoothing: length mismatch");
  MakeContinuous(q);
  if (p.method == SmoothingMethod::kNone) return q;
  std::vector<double> c(q.size());
  std::vector<std::vector<double>> smoothed(4);
  for (int k = 0; k < 4; ++k) {
    for (std::size_t i = 0; i < q.size(); ++i) c[i] = q[i].coeffs()[k];
    AMBULO_ASSIGN_OR_RETURN(smoothed[static_cast<std::size_t>(k)], Smooth(t, c, p));
  }
  for (std::size_t i = 0; i < q.size(); ++i) {
    Eigen::Quaterniond s;
    for (int k = 0; k < 4; ++k) s.coeffs()[k] = smoothed[static_cast<std::size_t>(k)][i];
    const double norm = s.norm();
    q[i] = norm > 1e-9 ? Eigen::Quaterniond(s.coeffs() / norm) : q[i];
  }
  return q;
}

Eigen::Quaterniond AverageQuaternions(std::span<const Eigen::Quaterniond> q,
                                      std::span<const double> weights) {
  if (q.empty()) return Eigen::Quaterniond::Identity();
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  const Eigen::Vector4d ref = q[0].coeffs();
  for (std::size_t i = 0; i < q.size(); ++i) {
    Eigen::Vector4d v = q[i].normalized().coeffs();
    if (v.dot(ref) < 0) v = -v;
    const double w = weights.empty() ? 1.0 : weights[i];
    m += w * v * v.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(m);
  Eigen::Vector4d best = es.eigenvectors().col(3);  // eigenvalues ascend
  if (best[3] < 0) best = -best;                      // coeffs() order is x, y, z, w
  Eigen::Quaterniond out;
  out.coeffs() = best.normalized();
  return out;
}

double RotationAngle(const Eigen::Quaterniond& q) {
  return std::min(LogMap(q).norm(), 3.141592653589793);
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return RotationAngle(a.conjugate() * b);
}

}  // namespace ambulo::motion::signal
