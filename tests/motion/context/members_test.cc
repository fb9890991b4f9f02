#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "motion/context/members.h"
#include "motion/context/trees.h"
#include "motion/context/types.h"

namespace ambulo::motion::context {
namespace {

TEST(CircularTimeDistance, WrapsAroundMidnight) {
  EXPECT_DOUBLE_EQ(CircularTimeDistanceS(23 * 3600 + 59 * 60, 60), 120.0);
  EXPECT_DOUBLE_EQ(CircularTimeDistanceS(60, 23 * 3600 + 59 * 60), 120.0);
  EXPECT_DOUBLE_EQ(CircularTimeDistanceS(0, 12 * 3600), 12 * 3600.0);
  EXPECT_DOUBLE_EQ(CircularTimeDistanceS(3600, 3600), 0.0);
  EXPECT_DOUBLE_EQ(CircularTimeDistanceS(3600 + kSecondsPerDay, 3600), 0.0);
}

TEST(CircularTimeDistance, IsSymmetricAndBounded) {
  for (double a = 0; a < kSecondsPerDay; a += 3517) {
    for (double b = 0; b < kSecondsPerDay; b += 4099) {
      const double d = CircularTimeDistanceS(a, b);
      EXPECT_DOUBLE_EQ(d, CircularTimeDistanceS(b, a));
      EXPECT_GE(d, 0.0);
      EXPECT_LE(d, kSecondsPerDay / 2);
    }
  }
}

TEST(CircularDayDistance, SundayIsNextToMonday) {
  EXPECT_EQ(CircularDayDistance(6, 0), 1);
  EXPECT_EQ(CircularDayDistance(0, 3), 3);
  EXPECT_EQ(CircularDayDistance(0, 4), 3);
  EXPECT_EQ(CircularDayDistance(2, 2), 0);
}

TEST(TimeKnn, MidnightNeighboursVoteTogether) {
  std::vector<TimeOfDay> t = {{23.9 * 3600, -1}, {0.1 * 3600, -1}, {12 * 3600, -1}};
  std::vector<int> y = {0, 0, 1};
  TimeKnnParams p;
  p.k = 2;
  auto m = TrainTimeKnn(t, y, 2, p);
  ASSERT_TRUE(m.ok());
  ContextWindow w;
  w.time = TimeOfDay{0.0, -1};
  MemberOutput o = PredictTimeKnn(*m, w);
  ASSERT_FALSE(o.abstained);
  EXPECT_EQ(o.Vote(), 0);
  EXPECT_GT(o.Confidence(), 0.95);
  ContextWindow none;
  EXPECT_TRUE(PredictTimeKnn(*m, none).abstained);
}

TEST(TimeKnn, DayOfWeekSeparatesDaysOnTheWeekCircle) {
  // Same hour, class 0 on Mondays, class 1 on Saturdays.
  std::vector<TimeOfDay> t = {{9 * 3600, 0}, {9 * 3600 + 60, 0}, {9 * 3600, 5}, {9 * 3600 + 60, 5}};
  std::vector<int> y = {0, 0, 1, 1};
  TimeKnnParams p;
  p.k = 2;
  p.use_day_of_week = true;
  auto m = TrainTimeKnn(t, y, 2, p);
  ASSERT_TRUE(m.ok());
  ContextWindow w;
  w.time = TimeOfDay{9 * 3600 + 30, 4};  // Friday: one day from Saturday, three from Monday
  EXPECT_EQ(PredictTimeKnn(*m, w).Vote(), 1);
  w.time = TimeOfDay{9 * 3600 + 30, 1};  // Tuesday: next to Monday
  EXPECT_EQ(PredictTimeKnn(*m, w).Vote(), 0);
}

TEST(WifiDistance, SorensenMatchesHandComputedValue) {
  std::vector<float> a = {1, 0, 3};
  std::vector<float> b = {2, 2, 0};
  // Σ|a−b| = 1 + 2 + 3 = 6; Σ(a+b) = 8.
  EXPECT_DOUBLE_EQ(FingerprintDistance(a, b, WifiDistance::kSorensen), 6.0 / 8.0);
  EXPECT_DOUBLE_EQ(FingerprintDistance(a, b, WifiDistance::kManhattan), 6.0);
  EXPECT_DOUBLE_EQ(FingerprintDistance(a, b, WifiDistance::kEuclidean), std::sqrt(14.0));
  EXPECT_DOUBLE_EQ(FingerprintDistance(a, a, WifiDistance::kSorensen), 0.0);
  std::vector<float> zero = {0, 0, 0};
  EXPECT_DOUBLE_EQ(FingerprintDistance(zero, zero, WifiDistance::kSorensen), 0.0);
}

TEST(WifiRepresentation, PowedIsZeroAtFloorAndOneAtZeroDbm) {
  WifiKnnParams p;  // floor −100, β = e
  EXPECT_FLOAT_EQ(RepresentRssi(-100, p), 0.0f);
  EXPECT_FLOAT_EQ(RepresentRssi(-120, p), 0.0f);  // below the floor clamps
  EXPECT_FLOAT_EQ(RepresentRssi(0, p), 1.0f);
  EXPECT_NEAR(RepresentRssi(-50, p), std::pow(0.5, std::exp(1.0)), 1e-6);
  p.representation = WifiRepresentation::kRaw;
  EXPECT_FLOAT_EQ(RepresentRssi(-60, p), 40.0f);
}

TEST(AggregateScans, AveragesScansAndRejectsDuplicatesWithinAScan) {
  std::vector<WifiObservation> obs = {{0.0, "aa:aa:aa:aa:aa:01", -40},
                                      {0.0, "aa:aa:aa:aa:aa:02", -80},
                                      {5.0, "aa:aa:aa:aa:aa:01", -50}};
  auto scan = AggregateScans(obs);
  ASSERT_TRUE(scan.ok()) << scan.status().ToString();
  ASSERT_EQ(scan->size(), 2u);
  EXPECT_EQ((*scan)[0].bssid, "aa:aa:aa:aa:aa:01");
  EXPECT_FLOAT_EQ((*scan)[0].rssi_dbm, -45.0f);
  EXPECT_FLOAT_EQ((*scan)[1].rssi_dbm, -80.0f);

  obs.push_back({5.0, "aa:aa:aa:aa:aa:01", -52});
  auto dup = AggregateScans(obs);
  ASSERT_FALSE(dup.ok());
  EXPECT_EQ(dup.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(dup.status().message().find("duplicate BSSID aa:aa:aa:aa:aa:01"), std::string::npos);

  std::vector<WifiObservation> nan = {{0.0, "aa:aa:aa:aa:aa:01", std::nanf("")}};
  EXPECT_EQ(AggregateScans(nan).status().code(), StatusCode::kInvalidArgument);
  auto empty = AggregateScans({});
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->empty());
}

TEST(WifiKnn, IgnoresUnseenAccessPointsAndAbstainsWithoutKnownOnes) {
  std::vector<WifiScan> scans = {{{"ap1", -40}, {"ap2", -80}}, {{"ap1", -42}},
                                 {{"ap3", -45}, {"ap2", -60}}, {{"ap3", -47}}};
  std::vector<int> y = {0, 0, 1, 1};
  WifiKnnParams p;
  p.k = 1;
  auto m = TrainWifiKnn(scans, y, 2, p);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->bssids, (std::vector<std::string>{"ap1", "ap2", "ap3"}));
  ContextWindow w;
  w.wifi = WifiScan{{"ap3", -46}, {"new-ap", -30}};  // churn: a new AP appears
  MemberOutput o = PredictWifiKnn(*m, w);
  ASSERT_FALSE(o.abstained);
  EXPECT_EQ(o.Vote(), 1);
  w.wifi = WifiScan{{"new-ap", -30}};
  o = PredictWifiKnn(*m, w);
  EXPECT_TRUE(o.abstained);
  EXPECT_EQ(o.reason, "no known access point");
  w.wifi = WifiScan{};
  o = PredictWifiKnn(*m, w);
  EXPECT_TRUE(o.abstained);
  EXPECT_EQ(o.reason, "empty Wi-Fi scan");
}

TEST(WifiKnn, RejectsEmptyScansAndDuplicateBssids) {
  std::vector<WifiScan> empty = {{}, {}};
  auto m = TrainWifiKnn(empty, std::vector<int>{0, 1}, 2, {});
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kFailedPrecondition);
  std::vector<WifiScan> dup = {{{"ap1", -40}, {"ap1", -41}}};
  auto d = TrainWifiKnn(dup, std::vector<int>{0}, 1, {});
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(d.status().message().find("duplicate BSSID ap1"), std::string::npos);
}

TEST(Samme, LearnsAThreeClassProblemThatNoSingleStumpSolves) {
  // Class by interval of x0 (3 bands) and x1 noise: one stump cannot separate three classes.
  SplitMix64 rng(3);
  TrainingSet set;
  set.num_features = 2;
  set.num_classes = 3;
  for (int i = 0; i < 300; ++i) {
    const float x0 = static_cast<float>(rng.Uniform01() * 3);
    set.x.push_back(x0);
    set.x.push_back(static_cast<float>(rng.Uniform01()));
    set.y.push_back(static_cast<int>(x0));
  }
  BoostParams p;
  p.rounds = 40;
  p.tree.max_depth = 1;
  auto m = FitSamme(set, p, 1);
  ASSERT_TRUE(m.ok());
  int correct = 0;
  for (std::size_t i = 0; i < set.size(); ++i) {
    std::vector<double> post = m->Posterior(set.row(i));
    correct += static_cast<int>(std::max_element(post.begin(), post.end()) - post.begin()) == set.y[i];
  }
  EXPECT_GE(correct, 290);
  EXPECT_GT(m->trees.size(), 1u);
}

TEST(AudioBoost, ModelTrainedOnOtherFeatureNamesIsAFailedPrecondition) {
  std::vector<std::string> names = {"peak_freq_hz", "peak_energy", "avg_power", "total_energy"};
  std::vector<float> rows = {100, 1, 1, 10, 500, 5, 5, 50, 110, 1.1f, 1, 11, 520, 5.2f, 5, 52};
  auto m = TrainAudioBoost(names, rows, std::vector<int>{0, 1, 0, 1}, 2, {}, 1);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  auto cols = AudioColumns(*m, {"mfcc0_mean", "mfcc0_std"});
  ASSERT_FALSE(cols.ok());
  EXPECT_EQ(cols.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(cols.status().message().find("peak_freq_hz"), std::string::npos);
  // Same names in another order (and an extra column) map by name.
  auto ok = AudioColumns(*m, {"extra", "total_energy", "avg_power", "peak_energy", "peak_freq_hz"});
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(*ok, (std::vector<int>{4, 3, 2, 1}));
  ContextWindow w;
  w.audio = std::vector<float>{0, 50, 5, 5, 500};
  EXPECT_EQ(PredictAudioBoost(*m, *ok, w).Vote(), 1);
  w.audio = std::vector<float>{0, 50, std::nanf(""), 5, 500};
  EXPECT_TRUE(PredictAudioBoost(*m, *ok, w).abstained);
  std::vector<float> bad = rows;
  bad[2] = std::nanf("");
  EXPECT_EQ(TrainAudioBoost(names, bad, std::vector<int>{0, 1, 0, 1}, 2, {}, 1).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ambulo::motion::context
