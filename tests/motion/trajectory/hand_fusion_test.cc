// Hand-tracker fusion (thesis ch. 5) on the chapter-5 simulator with exact ground truth: clock
// offset recovery, registration, interpolation, both fusion modes, and the bad-input statuses.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "motion/sim/hand_sim.h"
#include "motion/trajectory/hand_fusion.h"

namespace ambulo::motion::trajectory {
namespace {

using sim::DrawShape;
using sim::HandSimParams;
using sim::HandSimulation;

HandSimulation Simulate(DrawShape shape, bool fast, double blocked, std::uint64_t seed = 3) {
  HandSimParams p;
  p.seed = seed;
  p.shape = shape;
  p.fast = fast;
  p.blocked_fraction = blocked;
  auto s = sim::SimulateHandSession(p);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s).value();
}

FusionOptions OptionsFor(const HandSimulation& s, FusionMode mode) {
  FusionOptions o;
  o.mode = mode;
  o.training_start_s = s.training_start_s;
  o.training_end_s = s.training_end_s;
  o.training_pattern = s.training_pattern;
  return o;
}

// RMS distance to the true position over the task, and RMS distance to the ideal shape.
struct Errors {
  double trajectory_rmse_m = 0.0;
  double pattern_rmse_m = 0.0;
};
Errors TaskErrors(const HandSimulation& s, const std::vector<double>& t,
                  const std::vector<Eigen::Vector3d>& p) {
  double a = 0, b = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < s.task_start_s || t[i] > s.task_end_s) continue;
    a += (p[i] - s.truth_m[i]).squaredNorm();
    const double d = DistanceToPattern(p[i], s.pattern);
    b += d * d;
    ++n;
  }
  return {std::sqrt(a / static_cast<double>(n)), std::sqrt(b / static_cast<double>(n))};
}

TEST(HandSimulator, IsDeterministicAndBlockingChangesOnlyTheTracker) {
  const HandSimulation a = Simulate(DrawShape::kSquare, false, 0.0);
  const HandSimulation b = Simulate(DrawShape::kSquare, false, 0.0);
  const HandSimulation c = Simulate(DrawShape::kSquare, false, 0.4);
  EXPECT_EQ(a.session, b.session);
  EXPECT_EQ(a.session.imus, c.session.imus);
  ASSERT_EQ(a.session.hand.size(), c.session.hand.size());
  EXPECT_NEAR(c.blocked_fraction, 0.4, 1e-9);
  std::size_t zero_a = 0, zero_c = 0;
  for (std::size_t i = 0; i < a.session.hand.size(); ++i) {
    zero_a += a.session.hand[i].confidence == 0.0f;
    zero_c += c.session.hand[i].confidence == 0.0f;
  }
  EXPECT_EQ(zero_a, 0u);
  EXPECT_GT(zero_c, a.session.hand.size() / 5);
  EXPECT_TRUE(ValidateSession(a.session).ok());
}

TEST(ClockSync, RecoversTheTrackerOffsetFromTheTaps) {
  for (double offset : {-3.2, 0.0, 0.37, 5.5}) {
    HandSimParams p;
    p.seed = 5;
    p.clock_offset_s = offset;
    const HandSimulation s = sim::SimulateHandSession(p).value();
    auto f = FuseHand(s.session.imus[0], s.session.hand, OptionsFor(s, FusionMode::kKalman));
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_NEAR(f->sync.offset_s, offset, 0.004) << offset;
    EXPECT_GT(f->sync.start_correlation, 0.8);
    EXPECT_GT(f->sync.end_correlation, 0.8);
  }
}

TEST(Registration, MapsTheImuWorldOntoTheTrackerFrame) {
  const HandSimulation s = Simulate(DrawShape::kSquare, false, 0.0);
  auto f = FuseHand(s.session.imus[0], s.session.hand, OptionsFor(s, FusionMode::kKalman));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  // IMU world z (up) must map onto tracker y (up).
  EXPECT_GT((f->registration.rotation * Eigen::Vector3d::UnitZ()).y(), 0.995);
  EXPECT_LT(f->registration.residual_rms_m, 0.01);
  // The IMU's origin is the hand's position at the first sample.
  EXPECT_LT((f->imu_in_tracker_m[0] - s.truth_m[0]).norm(), 0.01);
}

TEST(InterpolateTracker, IsLinearAndZeroAcrossGaps) {
  std::vector<HandSample> hand = {{0.0, {0, 0, 0}, 1.0f}, {0.1, {0.1f, 0, 0}, 0.5f},
                                  {1.0, {1.0f, 0, 0}, 1.0f}};
  const std::vector<double> t = {0.5 + 0.05, 0.5 + 0.1, 0.5 + 0.5, 0.5 + 2.0, 0.4};
  const TrackerOnImu r = InterpolateTracker(hand, 0.5, t, 0.25);
  EXPECT_NEAR(r.position_m[0].x(), 0.05, 1e-6);
  EXPECT_FLOAT_EQ(r.confidence[0], 0.5f);  // the smaller neighbour
  EXPECT_NEAR(r.position_m[1].x(), 0.1, 1e-6);
  EXPECT_FLOAT_EQ(r.confidence[2], 0.0f);  // inside the 0.9 s gap
  EXPECT_FLOAT_EQ(r.confidence[3], 0.0f);  // after the record
  EXPECT_FLOAT_EQ(r.confidence[4], 0.0f);  // before it
}

TEST(HandFusion, KalmanBeatsTrackerAloneAndImuAloneOnFastSquares) {
  const HandSimulation s = Simulate(DrawShape::kSquare, true, 0.4);
  auto k = FuseHand(s.session.imus[0], s.session.hand, OptionsFor(s, FusionMode::kKalman));
  ASSERT_TRUE(k.ok()) << k.status().ToString();
  const Errors ek = TaskErrors(s, k->t, k->position_m);
  const Errors ei = TaskErrors(s, k->t, k->imu_in_tracker_m);
  const Errors el = TaskErrors(s, k->t, TrackerOnly(k->tracker, 0.1));
  std::fprintf(stderr, "fast square 40%%: kalman %.4f / %.4f, imu %.4f, tracker %.4f m\n",
               ek.trajectory_rmse_m, ek.pattern_rmse_m, ei.trajectory_rmse_m,
               el.trajectory_rmse_m);
  EXPECT_LT(ek.trajectory_rmse_m, 0.02);  // issue 6 goal at 40 % blocking
  EXPECT_LT(ek.trajectory_rmse_m, el.trajectory_rmse_m);
  EXPECT_LT(ek.trajectory_rmse_m, ei.trajectory_rmse_m);
  EXPECT_GT(k->rejected_glitches, 0u);
}

TEST(HandFusion, EstimatesTheTrackerJitterFromTheTrainingSegment) {
  HandSimParams p;
  p.seed = 13;
  p.tracker_jitter_m = 0.004;
  p.blocked_fraction = 0.4;
  const HandSimulation s = sim::SimulateHandSession(p).value();
  auto f = FuseHand(s.session.imus[0], s.session.hand, OptionsFor(s, FusionMode::kKalman));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_GT(f->tracker_sigma_m, 0.003);
  EXPECT_LT(f->tracker_sigma_m, 0.006);
  EXPECT_LT(TaskErrors(s, f->t, f->position_m).trajectory_rmse_m, 0.01);
}

TEST(HandFusion, ThesisModeFindsAnAlphaAndUsesTheImuWhenBlocked) {
  const HandSimulation s = Simulate(DrawShape::kTriangle, false, 0.3);
  auto f = FuseHand(s.session.imus[0], s.session.hand, OptionsFor(s, FusionMode::kThesis));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_GE(f->alpha, 0.0);
  EXPECT_LE(f->alpha, 1.0);
  for (std::size_t i = 0; i < f->t.size(); ++i) {
    if (f->tracker.confidence[i] <= 0.1f) {
      ASSERT_EQ(f->position_m[i], f->imu_in_tracker_m[i]) << i;  // Eq. 5.2
    }
  }
  // Blending in the tracker where it is usable must beat the IMU alone.
  const Errors e = TaskErrors(s, f->t, f->position_m);
  const Errors ei = TaskErrors(s, f->t, f->imu_in_tracker_m);
  EXPECT_LT(e.pattern_rmse_m, ei.pattern_rmse_m);
  EXPECT_LT(e.trajectory_rmse_m, ei.trajectory_rmse_m);
}

TEST(HandFusion, TrackerThatNeverOverlapsIsAFailedPrecondition) {
  HandSimulation s = Simulate(DrawShape::kSquare, false, 0.0);
  for (HandSample& h : s.session.hand) h.t += 1000.0;
  auto f = FuseHand(s.session.imus[0], s.session.hand, OptionsFor(s, FusionMode::kKalman));
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(f.status().message().find("never overlaps"), std::string::npos) << f.status().ToString();
}

TEST(HandFusion, NoConfidentTrackerFramesIsAFailedPrecondition) {
  HandSimulation s = Simulate(DrawShape::kSquare, false, 0.0);
  for (HandSample& h : s.session.hand) h.confidence = 0.05f;
  auto f = FuseHand(s.session.imus[0], s.session.hand, OptionsFor(s, FusionMode::kKalman));
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kFailedPrecondition);
}

TEST(HandFusion, BadTrackerRowsAreInvalidArguments) {
  HandSimulation s = Simulate(DrawShape::kSquare, false, 0.0);
  std::vector<HandSample> hand = s.session.hand;
  hand[10].confidence = 1.5f;
  auto f = FuseHand(s.session.imus[0], hand, OptionsFor(s, FusionMode::kKalman));
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
  hand = s.session.hand;
  std::swap(hand[10].t, hand[11].t);
  f = FuseHand(s.session.imus[0], hand, OptionsFor(s, FusionMode::kKalman));
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
  f = FuseHand(s.session.imus[0], {}, OptionsFor(s, FusionMode::kKalman));
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
}

TEST(HandFusion, GapInTheImuRecordIsRejected) {
  HandSimulation s = Simulate(DrawShape::kSquare, false, 0.0);
  ImuStream imu = s.session.imus[0];
  for (std::size_t i = 5000; i < imu.t.size(); ++i) imu.t[i] += 1.0;
  auto f = FuseHand(imu, s.session.hand, OptionsFor(s, FusionMode::kKalman));
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kFailedPrecondition);
}

TEST(Patterns, DistanceToSquareAndTriangle) {
  const auto sq = SquarePattern(0.2, 0.12, Eigen::Vector3d::UnitY());
  EXPECT_NEAR(DistanceToPattern(Eigen::Vector3d(0.1, 0.12, 0.0), sq), 0.0, 1e-12);
  EXPECT_NEAR(DistanceToPattern(Eigen::Vector3d(0.0, 0.12, 0.0), sq), 0.1, 1e-12);
  EXPECT_NEAR(DistanceToPattern(Eigen::Vector3d(0.1, 0.15, 0.0), sq), 0.03, 1e-12);
  const auto tri = TrianglePattern(0.2, 0.0, Eigen::Vector3d::UnitY());
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR((tri[i] - tri[(i + 1) % 3]).norm(), 0.2, 1e-12);
}

}  // namespace
}  // namespace ambulo::motion::trajectory
