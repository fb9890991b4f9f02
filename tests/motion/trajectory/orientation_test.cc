// Orientation: quaternion helpers, strapdown integration and the attitude filter on simulated
// data with known ground truth.
#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "motion/orientation/attitude_filter.h"
#include "motion/orientation/estimate.h"
#include "motion/orientation/quaternion.h"
#include "tests/motion/trajectory/sim_imu.h"

namespace ambulo::motion::orientation {
namespace {

using testing::Pose;
using testing::SimNoise;
using testing::SimulateImu;

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(Quaternion, RotationVectorRoundTrip) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d axis(u(rng), u(rng), u(rng));
    axis.normalize();
    const double angle = std::abs(u(rng)) * (std::numbers::pi - 1e-6);
    const Eigen::Vector3d rv = axis * angle;
    const Eigen::Quaterniond q = QuatFromRotationVector(rv);
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
    EXPECT_LT((RotationVectorFromQuat(q) - rv).norm(), 1e-9);
    // Agrees with Eigen's independent angle-axis construction.
    const Eigen::Quaterniond ref(Eigen::AngleAxisd(angle, axis));
    EXPECT_LT(AngleBetween(q, ref), 1e-7);  // acos near 1 limits the resolution
  }
}

TEST(Quaternion, IntegrationMatchesAnalyticConstantRate) {
  const Eigen::Vector3d omega(0.3, -1.2, 2.0);  // rad/s, body frame
  const double dt = 0.005, duration = 3.0;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < static_cast<int>(duration / dt); ++i) q = IntegrateBodyRate(q, omega, dt);
  const Eigen::Quaterniond expected = QuatFromRotationVector(omega * duration);
  EXPECT_LT(AngleBetween(q, expected), 1e-9);
}

TEST(Quaternion, IntegrationOfTimeVaryingRateConverges) {
  // Rotation q(t) = Rz(a t²) ⊗ Rx(b t): body rate is known in closed form, so the strapdown
  // integration must converge to q(T) as dt shrinks (first order in dt).
  const double a = 0.7, b = 1.3, duration = 2.0;
  auto truth = [&](double t) {
    return QuatAboutZ(a * t * t) * Eigen::Quaterniond(Eigen::AngleAxisd(b * t, Eigen::Vector3d::UnitX()));
  };
  auto body_rate = [&](double t) {
    const Eigen::Quaterniond q = truth(t);
    const Eigen::Vector3d w_world(b * (QuatAboutZ(a * t * t) * Eigen::Vector3d::UnitX()).x(),
                                  b * (QuatAboutZ(a * t * t) * Eigen::Vector3d::UnitX()).y(),
                                  2.0 * a * t);
    return Eigen::Vector3d(q.conjugate() * w_world);
  };
  double previous = 1e9;
  for (double dt : {0.01, 0.001}) {
    Eigen::Quaterniond q = truth(0.0);
    const int steps = static_cast<int>(std::round(duration / dt));
    for (int i = 0; i < steps; ++i) q = IntegrateBodyRate(q, body_rate((i + 0.5) * dt), dt);
    const double err = AngleBetween(q, truth(duration));
    EXPECT_LT(err, previous / 5.0);
    previous = err;
  }
  EXPECT_LT(previous, 1e-4);
}

TEST(Quaternion, FromAccMagIsEnu) {
  // A sensor rotated by a known orientation measures the rotated gravity and field.
  const Eigen::Quaterniond q = (QuatAboutZ(0.8) *
                                Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())))
                                   .normalized();
  const Eigen::Vector3d acc = q.conjugate() * Eigen::Vector3d(0, 0, kStandardGravity);
  const Eigen::Vector3d mag = q.conjugate() * testing::EarthField();
  EXPECT_LT(AngleBetween(QuatFromAccMag(acc, mag), q), 1e-9);
}

// A sensor that rests 5 s, then tumbles about all axes while swaying by some 20 cm.
Pose Tumbling(double t) {
  const double s = std::max(0.0, t - 5.0);
  const Eigen::Quaterniond q =
      QuatAboutZ(0.9 * std::sin(0.21 * s) + 0.3 * s * 0.1) *
      Eigen::Quaterniond(Eigen::AngleAxisd(0.8 * std::sin(0.37 * s), Eigen::Vector3d::UnitY())) *
      Eigen::Quaterniond(Eigen::AngleAxisd(0.6 * std::sin(0.53 * s), Eigen::Vector3d::UnitX()));
  // The ramp keeps the velocity continuous at the start of the motion (no acceleration impulse).
  const double ramp = s * s / (1.0 + s * s);
  const Eigen::Vector3d p =
      ramp * Eigen::Vector3d(0.2 * std::sin(1.1 * s), 0.15 * std::sin(0.9 * s), 0.1 * std::sin(1.7 * s));
  return Pose{p, q.normalized()};
}

double RmsErrorDeg(const std::vector<Eigen::Quaterniond>& est, const ImuStream& imu,
                   const std::function<Pose(double)>& truth, double from_s) {
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    if (imu.t[i] < from_s) continue;
    const double e = AngleBetween(est[i], truth(imu.t[i]).q);
    sum += e * e;
    ++n;
  }
  return std::sqrt(sum / n) / kDeg;
}

TEST(AttitudeFilter, ConvergesAndBeatsGyroIntegrationWithBiasedGyro) {
  SimNoise noise;
  noise.acc_sigma = 0.05;
  noise.gyro_sigma = 0.005;
  noise.gyro_bias = Eigen::Vector3d(0.4, -0.3, 0.5) * kDeg;
  const ImuStream imu = SimulateImu(Tumbling, 120.0, 100.0, noise, /*mag=*/true);

  OrientationOptions ahrs;
  auto r = EstimateOrientation(imu, ahrs);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->used_mag);
  const double ahrs_err = RmsErrorDeg(r->q, imu, Tumbling, 10.0);

  OrientationOptions gyro;
  gyro.method = OrientationMethod::kGyro;
  auto g = EstimateOrientation(imu, gyro);
  ASSERT_TRUE(g.ok());
  const double gyro_err = RmsErrorDeg(g->q, imu, Tumbling, 10.0);

  EXPECT_LT(ahrs_err, 1.5);
  EXPECT_GT(gyro_err, 10.0);  // 0.7°/s of bias over two minutes
  // The bias was measured in the initial rest.
  EXPECT_LT((r->final_bias - noise.gyro_bias).norm(), 0.15 * kDeg);
}

TEST(AttitudeFilter, RejectsMagneticDisturbance) {
  SimNoise noise;
  noise.acc_sigma = 0.05;
  noise.gyro_sigma = 0.005;
  // A strong extra field (like a nearby magnet) from 45 s to 60 s, shorter than the time after
  // which a consistent new field would be accepted.
  auto field = [](double t) {
    Eigen::Vector3d f = testing::EarthField();
    if (t > 45.0 && t < 60.0) f += Eigen::Vector3d(45.0, -10.0, 20.0);
    return f;
  };
  const ImuStream imu = SimulateImu(Tumbling, 100.0, 100.0, noise, true, field);
  OrientationOptions with;
  OrientationOptions without;
  without.ahrs.mag_disturbance_rejection = false;
  auto a = EstimateOrientation(imu, with);
  auto b = EstimateOrientation(imu, without);
  ASSERT_TRUE(a.ok() && b.ok());
  const double err_with = RmsErrorDeg(a->q, imu, Tumbling, 40.0);
  const double err_without = RmsErrorDeg(b->q, imu, Tumbling, 40.0);
  EXPECT_LT(err_with, 2.0);
  EXPECT_GT(err_without, 2.0 * err_with);
  // The disturbance was flagged inside its window and not long before it.
  std::size_t flagged_inside = 0, flagged_before = 0;
  for (std::size_t i = 0; i < imu.num_frames(); ++i) {
    if (imu.t[i] > 46.0 && imu.t[i] < 59.0) flagged_inside += a->mag_disturbed[i];
    if (imu.t[i] > 10.0 && imu.t[i] < 39.0) flagged_before += a->mag_disturbed[i];
  }
  EXPECT_GT(flagged_inside, 1000u);
  EXPECT_EQ(flagged_before, 0u);
}

TEST(AttitudeFilter, SixAxisKeepsTiltWithoutMagnetometer) {
  SimNoise noise;
  noise.acc_sigma = 0.05;
  noise.gyro_sigma = 0.005;
  noise.gyro_bias = Eigen::Vector3d(0.3, 0.2, -0.2) * kDeg;
  const ImuStream imu = SimulateImu(Tumbling, 90.0, 100.0, noise, false);
  auto r = EstimateOrientation(imu, {});
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->used_mag);
  double worst_tilt = 0.0;
  for (std::size_t i = 0; i < imu.num_frames(); ++i) {
    const Eigen::Vector3d up_est = r->q[i].conjugate() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d up_true = Tumbling(imu.t[i]).q.conjugate() * Eigen::Vector3d::UnitZ();
    worst_tilt = std::max(worst_tilt, std::acos(std::clamp(up_est.dot(up_true), -1.0, 1.0)));
  }
  EXPECT_LT(worst_tilt / kDeg, 2.5);
}

TEST(EstimateOrientation, BadInputGivesStatus) {
  const ImuStream good = SimulateImu(Tumbling, 2.0, 100.0, {}, false);
  ImuStream gap = good;
  for (std::size_t i = 100; i < gap.t.size(); ++i) gap.t[i] += 2.0;
  auto r = EstimateOrientation(gap, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("gap"), std::string::npos);

  ImuStream back = good;
  back.t[50] = back.t[48];
  EXPECT_EQ(EstimateOrientation(back, {}).status().code(), StatusCode::kInvalidArgument);

  ImuStream nan = good;
  nan.data[7 * 6 + 4] = std::nanf("");
  EXPECT_EQ(EstimateOrientation(nan, {}).status().code(), StatusCode::kInvalidArgument);

  OrientationOptions dev;
  dev.method = OrientationMethod::kDevice;
  EXPECT_EQ(EstimateOrientation(good, dev).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_FALSE(ParseOrientationMethod("madgwick").ok());
}

TEST(CompareOrientation, SplitsHeadingAndInclination) {
  std::vector<Eigen::Quaterniond> ref(10, Eigen::Quaterniond::Identity());
  std::vector<Eigen::Quaterniond> est(10, QuatAboutZ(5.0 * kDeg));
  auto e = CompareOrientation(est, ref);
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(e->total_rmse_deg, 5.0, 1e-9);
  EXPECT_NEAR(e->heading_rmse_deg, 5.0, 1e-9);
  EXPECT_NEAR(e->inclination_rmse_deg, 0.0, 1e-6);
  std::vector<Eigen::Quaterniond> tilt(10, Eigen::Quaterniond(Eigen::AngleAxisd(3.0 * kDeg, Eigen::Vector3d::UnitX())));
  std::vector<std::uint8_t> mask(10, 0);
  mask[3] = 1;
  e = CompareOrientation(tilt, ref, mask);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->frames, 1u);
  EXPECT_NEAR(e->inclination_rmse_deg, 3.0, 1e-9);
  EXPECT_NEAR(e->heading_rmse_deg, 0.0, 1e-9);
}

}  // namespace
}  // namespace ambulo::motion::orientation
