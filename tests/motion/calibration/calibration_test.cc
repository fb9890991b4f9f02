// Opportunistic calibration and rectification (motion/calibration) on synthetic data with a
// known answer: a wrist moving in front of a 30 Hz camera with Kinect-like jitter, an IMU at
// 100 Hz mounted with a known misorientation and a known clock offset.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "motion/calibration/calibration.h"
#include "motion/signal/rotation.h"

namespace ambulo::motion::calibration {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct Scenario {
  Eigen::Quaterniond truth = Eigen::Quaterniond(Eigen::AngleAxisd(40 * kDeg, Eigen::Vector3d(1, -2, 0.5).normalized()));
  double time_offset_s = 0.1;   // IMU time = camera time + offset
  double duration_s = 20.0;
  double jitter_m = 0.004;
  double jitter_deg = 2.0;
  bool rotate = true;           // false: the wrist keeps one orientation (no excitation)
  bool hand_open = true;
  TrackingState tracking = TrackingState::kTracked;
  unsigned seed = 1;
};

// Joint orientation (joint -> camera) and position at true time x; camera frame y up.
Eigen::Quaterniond JointQ(const Scenario& s, double x) {
  if (!s.rotate) return Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  return signal::ExpMap(Eigen::Vector3d(0.9 * std::sin(0.9 * x), 0.7 * std::sin(1.3 * x + 1), 1.1 * std::sin(0.7 * x + 2)));
}
Eigen::Vector3d JointP(double x) {
  return {0.2 * std::sin(1.1 * x), 1.0 + 0.15 * std::sin(1.7 * x + 0.5), 2.0 + 0.1 * std::sin(2.3 * x + 1)};
}
Eigen::Vector3d JointA(double x) {
  return {-0.2 * 1.21 * std::sin(1.1 * x), -0.15 * 2.89 * std::sin(1.7 * x + 0.5), -0.1 * 5.29 * std::sin(2.3 * x + 1)};
}

Session MakeSession(const Scenario& s) {
  Session session;
  session.meta.session_id = "00000000-0000-4000-8000-000000000001";
  session.meta.patient_id = "P1";
  session.meta.has_camera = true;
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  ImuStream imu;
  imu.sensor_id = "right_wrist";
  imu.location = "right_wrist";
  imu.rate_hz = 100;
  const Eigen::Vector3d up(0, 1, 0);
  for (int i = 0; i < static_cast<int>(s.duration_s * 100); ++i) {
    const double tau = i / 100.0;
    const double x = tau - s.time_offset_s;  // true time of this IMU sample
    const Eigen::Quaterniond q = JointQ(s, x);
    const Eigen::Vector3d correct_acc = q.conjugate() * (JointA(x) + kStandardGravity * up);
    const double h = 1e-4;
    const std::vector<double> tt{x - h, x, x + h};
    const std::vector<Eigen::Quaterniond> qq{JointQ(s, x - h), q, JointQ(s, x + h)};
    const Eigen::Vector3d correct_gyro = signal::BodyRates(tt, qq)[1];
    // v_correct = truth ⊗ v_measured ⊗ truth*  =>  v_measured = truth* ⊗ v_correct ⊗ truth
    const Eigen::Vector3d ma = s.truth.conjugate() * correct_acc;
    const Eigen::Vector3d mg = s.truth.conjugate() * correct_gyro;
    imu.t.push_back(tau);
    for (int k = 0; k < 3; ++k) imu.data.push_back(static_cast<float>(ma[k] + 0.02 * n01(rng)));
    for (int k = 0; k < 3; ++k) imu.data.push_back(static_cast<float>(mg[k] + 0.002 * n01(rng)));
  }
  session.meta.sensors.push_back({imu.sensor_id, imu.location, imu.rate_hz, "imu/right_wrist.csv"});
  session.imus.push_back(imu);
  for (int i = 0; i < static_cast<int>(s.duration_s * 30); ++i) {
    const double x = i / 30.0;
    SkeletonSample w;
    w.t = x;
    w.joint = "WristRight";
    const Eigen::Vector3d p = JointP(x) + s.jitter_m * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
    const Eigen::Quaterniond q =
        (JointQ(s, x) * signal::ExpMap(s.jitter_deg * kDeg * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)))).normalized();
    w.position_m = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    w.orientation = {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())};
    w.tracking = s.tracking;
    SkeletonSample thumb = w;
    thumb.joint = "ThumbRight";
    thumb.tracking = TrackingState::kTracked;
    SkeletonSample hand = w;
    hand.joint = "HandRight";
    hand.tracking = TrackingState::kTracked;
    hand.hand_state = s.hand_open ? HandState::kOpen : HandState::kClosed;
    session.skeleton.push_back(w);
    session.skeleton.push_back(thumb);
    session.skeleton.push_back(hand);
  }
  return session;
}

double ErrorDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return signal::AngleBetween(a, b) / kDeg;
}

TEST(SolveWahba, RecoversAKnownRotationFromNoisyPairs) {
  std::mt19937 rng(2);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Eigen::Quaterniond truth(Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.3, 0.4, -0.8).normalized()));
  std::vector<Eigen::Vector3d> r, m;
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector3d v(n01(rng), n01(rng), n01(rng));
    m.push_back(v);
    r.push_back(truth * v + 0.02 * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)));
  }
  auto q = SolveWahba(r, m);
  ASSERT_TRUE(q.ok());
  EXPECT_LT(ErrorDeg(*q, truth), 1.0);
  EXPECT_LT(ResidualDeg(*q, r, m), 3.0);
  // All vectors along one direction: the rotation about it is unobservable.
  std::vector<Eigen::Vector3d> same(10, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(SolveWahba(same, same).status().code(), StatusCode::kFailedPrecondition);
}

TEST(ThesisAverage, ExactWhenTheVectorsArePerpendicularToTheAxis) {
  const Eigen::Quaterniond truth(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()));
  std::vector<Eigen::Vector3d> r, m;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d v(std::cos(0.3 * i), std::sin(0.3 * i), 0);
    m.push_back(v);
    r.push_back(truth * v);
  }
  auto q = ThesisAverage(r, m);
  ASSERT_TRUE(q.ok());
  EXPECT_LT(ErrorDeg(*q, truth), 1e-6);
}

TEST(EstimateFromPairs, RefusesBuffersWithoutTwoDirections) {
  std::vector<Eigen::Vector3d> r, m;
  for (int i = 0; i < 120; ++i) {
    m.push_back(Eigen::Vector3d(0.001 * std::sin(i), 9.8, 0.001 * std::cos(i)));
    r.push_back(m.back());
  }
  CalibrationParams p;
  auto res = EstimateFromPairs(r, m, 60, p);
  ASSERT_EQ(res.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(res.status().message().find("independent directions"), std::string::npos);
  p.estimator = Estimator::kThesis;  // the thesis estimator has no such check
  EXPECT_TRUE(EstimateFromPairs(r, m, 60, p).ok());
  EXPECT_EQ(EstimateFromPairs(r, m, 200, p).status().code(), StatusCode::kFailedPrecondition);
}

TEST(Calibrate, WahbaRecoversMisorientationAndTimeOffsetUnderCameraJitter) {
  const Scenario s;
  const Session session = MakeSession(s);
  auto res = Calibrate(session, "right_wrist", "WristRight", CalibrationParams{});
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  EXPECT_LT(ErrorDeg(res->q, s.truth), 2.0);
  EXPECT_NEAR(res->angle_deg, 40.0, 2.0);
  EXPECT_NEAR(res->time_offset_s, s.time_offset_s, 0.02);
  EXPECT_GE(res->frames_used, 5 * 60);
  EXPECT_EQ(res->verdict, "ok");
  EXPECT_LT(res->residual_deg, 20.0);
}

TEST(Calibrate, ThesisEstimatorRunsSideBySide) {
  Scenario s;
  s.time_offset_s = 0.0;  // the thesis method does not search the offset
  const Session session = MakeSession(s);
  CalibrationParams p;
  p.estimator = Estimator::kThesis;
  auto thesis = Calibrate(session, "right_wrist", "WristRight", p);
  ASSERT_TRUE(thesis.ok()) << thesis.status().ToString();
  EXPECT_EQ(thesis->buffers_used, 1);
  EXPECT_EQ(thesis->frames_used, 60);
  auto wahba = Calibrate(session, "right_wrist", "WristRight", CalibrationParams{});
  ASSERT_TRUE(wahba.ok());
  // The per-sample minimal rotation misses the part about the acceleration direction.
  EXPECT_LT(ErrorDeg(wahba->q, s.truth), ErrorDeg(thesis->q, s.truth));
}

TEST(Calibrate, IdentityWhenTheSensorIsPlacedCorrectly) {
  Scenario s;
  s.truth = Eigen::Quaterniond::Identity();
  auto res = Calibrate(MakeSession(s), "right_wrist", "WristRight", CalibrationParams{});
  ASSERT_TRUE(res.ok());
  EXPECT_LT(res->angle_deg, 2.0);
}

TEST(Calibrate, BadInputGivesAClearStatus) {
  Scenario s;
  s.duration_s = 6.0;
  const Session good = MakeSession(s);
  CalibrationParams p;
  p.mount = Eigen::Quaterniond(1, 0.2, 0, 0);  // not unit
  EXPECT_EQ(Calibrate(good, "right_wrist", "WristRight", p).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(Calibrate(good, "left_wrist", "WristRight", {}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(Calibrate(good, "right_wrist", "Elbow", {}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(Calibrate(good, "right_wrist", "ElbowRight", {}).status().code(), StatusCode::kNotFound);

  Scenario never = s;
  never.tracking = TrackingState::kInferred;
  auto r1 = Calibrate(MakeSession(never), "right_wrist", "WristRight", {});
  EXPECT_EQ(r1.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r1.status().message().find("never tracked"), std::string::npos) << r1.status().message();

  Session shifted = good;
  for (double& t : shifted.imus[0].t) t += 1000.0;
  auto r2 = Calibrate(shifted, "right_wrist", "WristRight", {});
  EXPECT_EQ(r2.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r2.status().message().find("do not overlap"), std::string::npos) << r2.status().message();

  Scenario closed = s;
  closed.hand_open = false;  // a wrist needs an open hand
  auto r3 = Calibrate(MakeSession(closed), "right_wrist", "WristRight", {});
  EXPECT_EQ(r3.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r3.status().message().find("too few good frames"), std::string::npos) << r3.status().message();

  Scenario still = s;
  still.rotate = false;
  still.duration_s = 10.0;
  still.jitter_deg = 0.0;
  still.jitter_m = 0.0;
  auto r4 = Calibrate(MakeSession(still), "right_wrist", "WristRight", {});
  EXPECT_EQ(r4.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r4.status().message().find("independent directions"), std::string::npos) << r4.status().message();

  Session bad_q = good;
  bad_q.skeleton[0].orientation = {0.5f, 0.5f, 0.0f, 0.0f};
  EXPECT_EQ(Calibrate(bad_q, "right_wrist", "WristRight", {}).status().code(), StatusCode::kInvalidArgument);
}

TEST(Rectify, RotatesChannelsAndKeepsTheDeviceQuaternionConsistent) {
  ImuStream imu;
  imu.sensor_id = "s";
  imu.location = "chest";
  imu.layout.has_mag = true;
  imu.layout.has_quat = true;
  const Eigen::Quaterniond dev(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 1, 0).normalized()));
  imu.t = {0.0};
  imu.data = {1, 2, 3, 0.1f, 0.2f, 0.3f, 20, -5, 40,
              static_cast<float>(dev.w()), static_cast<float>(dev.x()), static_cast<float>(dev.y()), static_cast<float>(dev.z())};
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5, Eigen::Vector3d(0, 0.6, 0.8)));
  auto out = Rectify(imu, q);
  ASSERT_TRUE(out.ok());
  const float* f = out->frame(0);
  const Eigen::Vector3d acc(f[0], f[1], f[2]);
  EXPECT_LT((acc - q * Eigen::Vector3d(1, 2, 3)).norm(), 1e-5);
  // The same physical vector in the reference frame before and after.
  const Eigen::Quaterniond dev2(f[9], f[10], f[11], f[12]);
  EXPECT_LT((dev2 * acc - dev * Eigen::Vector3d(1, 2, 3)).norm(), 1e-5);
  const Eigen::Vector3d mag(f[6], f[7], f[8]);
  EXPECT_LT((dev2 * mag - dev * Eigen::Vector3d(20, -5, 40)).norm(), 1e-4);
  // Undoing with q* gives the input back.
  auto back = Rectify(*out, q.conjugate());
  ASSERT_TRUE(back.ok());
  for (std::size_t i = 0; i < imu.data.size(); ++i) EXPECT_NEAR(back->data[i], imu.data[i], 1e-5);
  EXPECT_EQ(Rectify(imu, Eigen::Quaterniond(2, 0, 0, 0)).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ambulo::motion::calibration
