// Clinical rules (motion/clinical): runs of labels, immobility, falls on synthetic IMU signals
// with a known answer, rehab compliance, stream data quality.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "motion/clinical/compliance.h"
#include "motion/clinical/falls.h"
#include "motion/clinical/immobility.h"
#include "motion/clinical/quality.h"
#include "motion/clinical/runs.h"

namespace ambulo::motion::clinical {
namespace {

TEST(MergeRuns, MergesSameLabelAndSplitsOnChange) {
  std::vector<LabelledInterval> w = {{0, 2, "sitting", 0.8, "home"},
                                     {2, 4, "sitting", 0.6, "home"},
                                     {4, 6, "walking", 0.9, "home"},
                                     {6, 8, "sitting", 1.0, "home"}};
  const auto runs = MergeRuns(w, 1.0);
  ASSERT_EQ(runs.size(), 3u);
  EXPECT_EQ(runs[0].label, "sitting");
  EXPECT_DOUBLE_EQ(runs[0].start_s, 0);
  EXPECT_DOUBLE_EQ(runs[0].end_s, 4);
  EXPECT_NEAR(runs[0].confidence, 0.7, 1e-12);
  EXPECT_EQ(runs[0].intervals, 2);
  EXPECT_EQ(runs[1].label, "walking");
  EXPECT_EQ(runs[2].context, "home");
}

TEST(MergeRuns, OverlappingWindowsCountEachSecondOnce) {
  // 4 s windows every 2 s (50 % overlap).
  std::vector<LabelledInterval> w = {{0, 4, "a", 1, ""}, {2, 6, "a", 1, ""}, {4, 8, "b", 1, ""},
                                     {6, 10, "b", 1, ""}};
  const auto runs = MergeRuns(w, 0.0);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_DOUBLE_EQ(runs[0].end_s, 4);  // clipped where b begins
  EXPECT_DOUBLE_EQ(runs[1].start_s, 4);
  EXPECT_DOUBLE_EQ(runs[1].end_s, 10);
}

TEST(MergeRuns, GapsAndContextSplits) {
  std::vector<LabelledInterval> w = {{0, 2, "a", 1, "home"}, {10, 12, "a", 1, "home"},
                                     {12, 14, "a", 1, "lab"}};
  EXPECT_EQ(MergeRuns(w, 1.0).size(), 2u);                         // the 8 s gap splits
  EXPECT_EQ(MergeRuns(w, 10.0).size(), 1u);                        // tolerated
  EXPECT_EQ(MergeRuns(w, 10.0, /*split_on_context=*/true).size(), 2u);
}

TEST(Immobility, PostureNotActivityMustChange) {
  EXPECT_EQ(PostureOf("sitting_slouch"), Posture::kSitting);
  EXPECT_EQ(PostureOf("typing"), Posture::kSitting);
  EXPECT_EQ(PostureOf("sleeping"), Posture::kLying);
  EXPECT_EQ(PostureOf("walking_fast"), Posture::kMoving);
  EXPECT_EQ(PostureOf("juggling"), Posture::kUnknown);
  // 70 min sitting_straight + 60 min sitting_slouch in the patient room: one 130 min run.
  std::vector<TimelineBout> b = {{0, 4200, "sitting_straight", "patient_room"},
                                 {4200, 7800, "sitting_slouch", "patient_room"},
                                 {7800, 7900, "walking_slow", "patient_room"}};
  const auto ev = DetectImmobility(b);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_DOUBLE_EQ(ev[0].start_s, 0);
  EXPECT_DOUBLE_EQ(ev[0].end_s, 7800);
  EXPECT_DOUBLE_EQ(ev[0].alert_at_s, 7200);
  EXPECT_EQ(ev[0].posture, Posture::kSitting);
  EXPECT_DOUBLE_EQ(LongestStillSeconds(b), 7800);
}

TEST(Immobility, PostureChangeContextAndGapsReset) {
  ImmobilityParams p;
  p.max_still_s = 3600;
  // Standing in between resets the clock.
  std::vector<TimelineBout> b = {{0, 3000, "lying_down", "home"},
                                 {3000, 3100, "standing", "home"},
                                 {3100, 6000, "lying_down", "home"}};
  EXPECT_TRUE(DetectImmobility(b, p).empty());
  // Outside the watched contexts nothing fires.
  std::vector<TimelineBout> lab = {{0, 4000, "sitting_straight", "lab"}};
  EXPECT_TRUE(DetectImmobility(lab, p).empty());
  p.contexts.clear();
  EXPECT_EQ(DetectImmobility(lab, p).size(), 1u);
  // A hole in the record longer than max_gap_s splits the run.
  std::vector<TimelineBout> gap = {{0, 2000, "sitting_straight", "home"},
                                   {2600, 4000, "sitting_straight", "home"}};
  EXPECT_TRUE(DetectImmobility(gap, p).empty());
  p.max_gap_s = 900;
  EXPECT_EQ(DetectImmobility(gap, p).size(), 1u);
}

// A 100 Hz trunk IMU: upright (gravity on +x), walking-like noise, then at t_fall an impact of
// `peak_g`, then lying (gravity on +z) still, or moving again.
ImuStream SyntheticFall(double t_fall, double peak_g, bool lie_still, std::uint64_t seed) {
  ImuStream imu;
  imu.sensor_id = "chest";
  imu.location = "chest";
  imu.rate_hz = 100;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  const double g = kStandardGravity;
  for (int i = 0; i < 3000; ++i) {
    const double t = i / 100.0;
    double a[3] = {g, 0, 0};
    if (t < t_fall) {
      a[0] += 1.5 * std::sin(2 * 3.14159 * 1.8 * t);  // gait
    } else if (t < t_fall + 0.1) {
      a[0] = 0.3 * g;
      a[2] = peak_g * g;  // impact
    } else if (lie_still) {
      a[0] = 0;
      a[2] = g;
    } else {
      a[0] = g + 2.0 * std::sin(2 * 3.14159 * 1.8 * t);  // got up and walks on
    }
    imu.t.push_back(t);
    for (int k = 0; k < 3; ++k) imu.data.push_back(static_cast<float>(a[k] + noise(rng)));
    for (int k = 0; k < 3; ++k) imu.data.push_back(static_cast<float>(noise(rng)));
  }
  return imu;
}

TEST(Falls, ImpactThenLyingStillIsAFall) {
  const auto ev = DetectFalls(SyntheticFall(10.0, 4.0, true, 1));
  ASSERT_TRUE(ev.ok()) << ev.status().ToString();
  ASSERT_EQ(ev->size(), 1u);
  EXPECT_NEAR((*ev)[0].impact_s, 10.0, 0.11);
  EXPECT_GT((*ev)[0].peak_mps2, 3.5 * kStandardGravity);
  EXPECT_NEAR((*ev)[0].tilt_deg, 90.0, 10.0);
  EXPECT_LT((*ev)[0].start_s, 10.0);
  EXPECT_GT((*ev)[0].end_s, 15.0);
}

TEST(Falls, ImpactWithoutPostureChangeOrStillnessIsNot) {
  // Gets up and walks on: no stillness, no lasting tilt.
  EXPECT_TRUE(DetectFalls(SyntheticFall(10.0, 4.0, false, 2))->empty());
  // A small bump below the impact threshold.
  EXPECT_TRUE(DetectFalls(SyntheticFall(10.0, 1.5, true, 3))->empty());
  // Requiring a free-fall phase: the synthetic fall has none (|a| >= 0.3 g only during impact).
  FallParams p;
  p.require_free_fall = true;
  p.free_fall_threshold_mps2 = 0.2 * kStandardGravity;
  EXPECT_TRUE(DetectFalls(SyntheticFall(10.0, 4.0, true, 4), p)->empty());
}

TEST(Falls, BadInputIsAStatus) {
  ImuStream imu = SyntheticFall(10.0, 4.0, true, 5);
  imu.rate_hz = 0;
  EXPECT_EQ(DetectFalls(imu).status().code(), StatusCode::kInvalidArgument);
  FallParams p;
  p.still_window_s = -1;
  EXPECT_EQ(DetectFalls(SyntheticFall(10.0, 4.0, true, 5), p).status().code(),
            StatusCode::kInvalidArgument);
  ImuStream empty;
  empty.rate_hz = 100;
  EXPECT_TRUE(DetectFalls(empty)->empty());
}

TEST(Compliance, DoneVersusPrescribed) {
  const std::vector<Prescription> rx = {{"walking_normal", 30}, {"cycling", 10}, {"bad", 0}};
  const auto r = CheckCompliance(rx, {{"walking_normal", 1500.0}, {"cycling", 900.0}});
  ASSERT_EQ(r.size(), 2u);
  EXPECT_FALSE(r[0].met);
  EXPECT_DOUBLE_EQ(r[0].done_min, 25.0);
  EXPECT_NEAR(r[0].fraction, 25.0 / 30.0, 1e-12);
  EXPECT_TRUE(r[1].met);
  EXPECT_DOUBLE_EQ(CheckCompliance(rx, {})[0].done_min, 0.0);
}

TEST(Quality, RateAndGaps) {
  std::vector<double> t;
  for (int i = 0; i < 1000; ++i) {
    if (i >= 500 && i < 510) continue;  // a 10-frame dropout
    t.push_back(i / 100.0);
  }
  const StreamQuality q = TimestampQuality("imu/x", t, 100.0);
  EXPECT_EQ(q.frames, 990);
  EXPECT_EQ(q.gaps, 1);
  EXPECT_NEAR(q.longest_gap_s, 0.11, 1e-9);
  EXPECT_NEAR(q.effective_rate_hz, 989 / 9.99, 1e-9);
  // Unknown nominal rate: the median interval sets the threshold.
  const StreamQuality w = TimestampQuality("wifi", std::vector<double>{0, 60, 120, 300, 360}, 0, 2.0);
  EXPECT_EQ(w.gaps, 1);
  EXPECT_DOUBLE_EQ(w.longest_gap_s, 180);
  EXPECT_EQ(TimestampQuality("x", std::vector<double>{}, 100).frames, 0);
}

TEST(Quality, SessionStreams) {
  Session s;
  ImuStream imu;
  imu.sensor_id = "w";
  imu.rate_hz = 50;
  imu.t = {0, 0.02, 0.04};
  imu.data.assign(18, 0.f);
  s.imus.push_back(imu);
  s.wifi = {{0, "aa:bb:cc:dd:ee:ff", -50}, {0, "aa:bb:cc:dd:ee:00", -60}, {60, "aa:bb:cc:dd:ee:ff", -55}};
  const auto q = SessionQuality(s);
  ASSERT_EQ(q.size(), 2u);
  EXPECT_EQ(q[0].stream, "imu/w");
  EXPECT_EQ(q[1].stream, "wifi");
  EXPECT_EQ(q[1].frames, 2);  // two scans
}

}  // namespace
}  // namespace ambulo::motion::clinical
