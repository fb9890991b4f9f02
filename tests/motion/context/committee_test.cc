#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "motion/context/baseline.h"
#include "motion/context/committee.h"
#include "motion/context/metrics.h"
#include "motion/context/serialize.h"
#include "tests/motion/context/synthetic.h"

namespace ambulo::motion::context {
namespace {

using testing::MakeWorld;
using testing::WorldOptions;

ContextParams SmallParams() {
  ContextParams p;
  p.audio.rounds = 30;
  return p;
}

double Accuracy(const std::vector<ContextDecision>& d, const std::vector<std::string>& truth) {
  int ok = 0;
  for (std::size_t i = 0; i < d.size(); ++i) ok += d[i].context == truth[i];
  return static_cast<double>(ok) / static_cast<double>(d.size());
}

TEST(Committee, ClassifiesTheSyntheticWorldAndWeightsMembersByAccuracy) {
  ContextData train = MakeWorld({.days = 3, .seed = 1});
  ContextData test = MakeWorld({.days = 2, .seed = 2});
  auto model = TrainContextModel(train, SmallParams());
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  EXPECT_EQ(model->classes, (std::vector<std::string>{"gym", "home", "lab"}));
  double sum = 0;
  for (int m = 0; m < kNumMembers; ++m) {
    EXPECT_GT(model->alpha[m], 0.0);
    sum += model->alpha[m];
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  auto d = ClassifyContext(*model, test);
  ASSERT_TRUE(d.ok());
  EXPECT_GT(Accuracy(*d, test.labels), 0.98);
}

TEST(Committee, AbstainingMembersDropOutAndNobodyMeansUnknown) {
  ContextData train = MakeWorld({.days = 3, .seed = 1});
  auto model = TrainContextModel(train, SmallParams());
  ASSERT_TRUE(model.ok());
  ContextData test = MakeWorld({.days = 1, .with_time = false, .with_wifi = false, .seed = 5});
  test.windows[10].audio.reset();  // this window has nothing at all
  auto d = ClassifyContext(*model, test);
  ASSERT_TRUE(d.ok());
  const ContextDecision& only_audio = (*d)[0];
  EXPECT_TRUE(only_audio.members[0].abstained);
  EXPECT_TRUE(only_audio.members[1].abstained);
  EXPECT_FALSE(only_audio.members[2].abstained);
  EXPECT_EQ(only_audio.weights[0], 0.0);
  EXPECT_GT(only_audio.weights[2], 0.0);
  EXPECT_EQ(only_audio.context, "home");
  EXPECT_EQ((*d)[10].context, kUnknownContext);
  EXPECT_EQ((*d)[10].class_index, -1);
  EXPECT_GT(Accuracy(*d, test.labels), 0.9);
}

TEST(Committee, LowConfidenceBecomesUnknown) {
  ContextData train = MakeWorld({.days = 3, .seed = 1});
  ContextParams p = SmallParams();
  p.committee.unknown_below = 1.01;  // nobody can be that confident
  auto model = TrainContextModel(train, p);
  ASSERT_TRUE(model.ok());
  auto d = ClassifyContext(*model, MakeWorld({.days = 1, .seed = 3}));
  ASSERT_TRUE(d.ok());
  for (const ContextDecision& x : *d) EXPECT_EQ(x.context, kUnknownContext);
}

TEST(Committee, StackingAndPosteriorRulesAlsoWork) {
  ContextData train = MakeWorld({.days = 3, .seed = 1});
  ContextData test = MakeWorld({.days = 1, .seed = 9});
  for (CombineRule rule : {CombineRule::kWeightedPosterior, CombineRule::kStacking}) {
    ContextParams p = SmallParams();
    p.committee.rule = rule;
    auto model = TrainContextModel(train, p);
    ASSERT_TRUE(model.ok());
    auto d = ClassifyContext(*model, test);
    ASSERT_TRUE(d.ok());
    EXPECT_GT(Accuracy(*d, test.labels), 0.98) << CombineRuleName(rule);
  }
}

TEST(Smoothing, HmmRemovesAOneWindowFlickerAndHysteresisNeedsTwoWindows) {
  // 10 windows of class 0 with a confident flicker to class 1 at window 4, then class 1 from 7.
  std::vector<std::vector<double>> post(10, {0.8, 0.2});
  post[4] = {0.3, 0.7};
  for (int i = 7; i < 10; ++i) post[i] = {0.1, 0.9};
  std::vector<double> t;
  for (int i = 0; i < 10; ++i) t.push_back(60.0 * i);
  std::vector<bool> voted(10, true);
  CommitteeParams p;
  p.smoothing = Smoothing::kNone;
  SmoothedSequence raw = SmoothPosteriors(post, t, voted, {0.5, 0.5}, p);
  EXPECT_EQ(raw.decisions[4], 1);
  p.smoothing = Smoothing::kHmm;
  p.hmm_mean_dwell_s = 1200;
  SmoothedSequence hmm = SmoothPosteriors(post, t, voted, {0.5, 0.5}, p);
  EXPECT_EQ(hmm.decisions[4], 0);
  EXPECT_EQ(hmm.decisions[8], 1);
  EXPECT_EQ(hmm.decisions[0], 0);
  p.smoothing = Smoothing::kHysteresis;
  p.hysteresis_windows = 2;
  SmoothedSequence hys = SmoothPosteriors(post, t, voted, {0.5, 0.5}, p);
  EXPECT_EQ(hys.decisions[4], 0);  // one window is not enough
  EXPECT_EQ(hys.decisions[7], 0);  // the first window of the real change is held …
  EXPECT_EQ(hys.decisions[8], 1);  // … and the second switches
}

TEST(Smoothing, HmmCarriesContextAcrossWindowsWithoutVotesButNotAcrossLongGaps) {
  std::vector<std::vector<double>> post(5, {0.9, 0.1});
  std::vector<bool> voted = {true, true, false, true, true};
  std::vector<double> t = {0, 60, 120, 180, 240};
  CommitteeParams p;
  p.smoothing = Smoothing::kHmm;
  SmoothedSequence s = SmoothPosteriors(post, t, voted, {0.2, 0.8}, p);
  EXPECT_EQ(s.decisions[2], 0);
  // After a gap longer than reset_gap_s, the silent window falls back to the prior.
  std::vector<double> gap = {0, 60, 60 + 2 * p.reset_gap_s, 3 * p.reset_gap_s + 60,
                             3 * p.reset_gap_s + 120};
  std::vector<std::vector<double>> post2 = post;
  SmoothedSequence g = SmoothPosteriors(post2, gap, {true, true, false, false, false}, {0.2, 0.8}, p);
  EXPECT_EQ(g.decisions[2], 1);
}

TEST(Committee, SmoothingNeverCrossesSequences) {
  ContextData train = MakeWorld({.days = 3, .seed = 1});
  ContextParams p = SmallParams();
  p.committee.smoothing = Smoothing::kHmm;
  auto model = TrainContextModel(train, p);
  ASSERT_TRUE(model.ok());
  auto d = ClassifyContext(*model, MakeWorld({.days = 2, .seed = 4}));
  ASSERT_TRUE(d.ok());
  EXPECT_GT(Accuracy(*d, MakeWorld({.days = 2, .seed = 4}).labels), 0.98);
}

TEST(Committee, PerUserAdaptationMovesWeightToTheMemberThatWorksForThatUser) {
  ContextData train = MakeWorld({.days = 3, .seed = 1});
  auto model = TrainContextModel(train, SmallParams());
  ASSERT_TRUE(model.ok());
  // This user keeps different hours: the time member is wrong for them, the others are not.
  ContextData user = MakeWorld({.days = 1, .seed = 8});
  for (ContextWindow& w : user.windows) w.time->seconds_of_day = std::fmod(w.time->seconds_of_day + 6 * 3600, kSecondsPerDay);
  auto adapted = AdaptCommitteeWeights(*model, user);
  ASSERT_TRUE(adapted.ok());
  const int time = static_cast<int>(MemberKind::kTime);
  const int wifi = static_cast<int>(MemberKind::kWifi);
  EXPECT_LT(adapted->alpha[time], 0.5 * model->alpha[time]);
  EXPECT_GT(adapted->alpha[wifi], model->alpha[wifi]);
}

TEST(Committee, TrainingIsDeterministicAndSerializationRoundTrips) {
  ContextData train = MakeWorld({.days = 2, .seed = 1});
  ContextParams p = SmallParams();
  p.committee.rule = CombineRule::kStacking;
  auto a = TrainContextModel(train, p);
  auto b = TrainContextModel(train, p);
  ASSERT_TRUE(a.ok() && b.ok());
  const std::string bytes = SerializeContextModel(*a);
  EXPECT_EQ(bytes, SerializeContextModel(*b));
  EXPECT_EQ(ContentHash(bytes), ContentHash(SerializeContextModel(*b)));
  auto parsed = ParseContextModel(bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(SerializeContextModel(*parsed), bytes);
  ContextData test = MakeWorld({.days = 1, .seed = 6});
  auto da = ClassifyContext(*a, test);
  auto dp = ClassifyContext(*parsed, test);
  ASSERT_TRUE(da.ok() && dp.ok());
  for (std::size_t i = 0; i < da->size(); ++i) {
    EXPECT_EQ((*da)[i].context, (*dp)[i].context);
    EXPECT_EQ((*da)[i].posterior, (*dp)[i].posterior);
  }
  p.seed = 2;
  auto c = TrainContextModel(train, p);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(SerializeContextModel(*c), bytes);  // the seed reaches the bytes
}

TEST(Serialization, TruncatedOrCorruptBytesAreDataLoss) {
  auto m = TrainContextModel(MakeWorld({.days = 1, .seed = 1}), SmallParams());
  ASSERT_TRUE(m.ok());
  const std::string bytes = SerializeContextModel(*m);
  for (std::size_t cut : {std::size_t{0}, std::size_t{5}, bytes.size() / 2, bytes.size() - 1}) {
    auto p = ParseContextModel(std::string_view(bytes).substr(0, cut));
    ASSERT_FALSE(p.ok());
    EXPECT_EQ(p.status().code(), StatusCode::kDataLoss) << cut;
  }
  std::string wrong_version = bytes;
  wrong_version[6] = 9;
  EXPECT_EQ(ParseContextModel(wrong_version).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(ParseContextModel(bytes + "x").status().code(), StatusCode::kDataLoss);
}

TEST(Committee, BadInputGivesClearStatuses) {
  auto model = TrainContextModel(MakeWorld({.days = 2, .seed = 1}), SmallParams());
  ASSERT_TRUE(model.ok());
  ContextData d = MakeWorld({.days = 1, .seed = 2});
  ContextData missing = d;
  (*missing.windows[3].audio)[2] = std::nanf("");
  auto r = ClassifyContext(*model, missing);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("window 3: audio feature 'avg_power' is missing"),
            std::string::npos);
  ContextData short_row = d;
  short_row.windows[1].audio->pop_back();
  EXPECT_EQ(ClassifyContext(*model, short_row).status().code(), StatusCode::kInvalidArgument);
  ContextData dup = d;
  dup.windows[0].wifi->push_back(dup.windows[0].wifi->front());
  auto rd = ClassifyContext(*model, dup);
  EXPECT_EQ(rd.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(rd.status().message().find("duplicate BSSID"), std::string::npos);
  ContextData renamed = d;
  renamed.audio_names = {"mfcc0_mean", "mfcc0_std", "mfcc1_mean", "mfcc1_std"};
  auto rn = ClassifyContext(*model, renamed);
  EXPECT_EQ(rn.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(rn.status().message().find("peak_freq_hz"), std::string::npos);
  ContextData empty_scans = d;
  for (ContextWindow& w : empty_scans.windows) w.wifi = WifiScan{};
  auto re = ClassifyContext(*model, empty_scans);
  ASSERT_TRUE(re.ok());  // an empty scan is data: the Wi-Fi member abstains
  EXPECT_TRUE((*re)[0].members[static_cast<int>(MemberKind::kWifi)].abstained);
  ContextData nothing;
  nothing.labels = {};
  EXPECT_EQ(TrainContextModel(nothing, SmallParams()).status().code(), StatusCode::kFailedPrecondition);
  ContextParams none = SmallParams();
  none.use = {false, false, false};
  EXPECT_EQ(TrainContextModel(d, none).status().code(), StatusCode::kFailedPrecondition);
}

TEST(Baseline, ForestOnAllFeaturesLearnsTheWorld) {
  ContextData train = MakeWorld({.days = 3, .seed = 1});
  ContextData test = MakeWorld({.days = 1, .seed = 2});
  ForestParams fp;
  fp.trees = 20;
  auto b = TrainBaseline(train, SmallParams(), fp);
  ASSERT_TRUE(b.ok());
  auto pred = PredictBaseline(*b, test);
  ASSERT_TRUE(pred.ok());
  EXPECT_GT(EvaluateClassification(test.labels, *pred).accuracy, 0.98);
}

TEST(Metrics, MacroF1CountsUnknownAsMissedAndIgnoresItAsAClass) {
  std::vector<std::string> truth = {"a", "a", "b", "b"};
  std::vector<std::string> pred = {"a", "unknown", "b", "a"};
  ClassificationReport r = EvaluateClassification(truth, pred);
  EXPECT_DOUBLE_EQ(r.accuracy, 0.5);
  EXPECT_DOUBLE_EQ(r.coverage, 0.75);
  ASSERT_EQ(r.per_class.size(), 2u);
  // a: P = 1/2, R = 1/2 -> F1 = 1/2; b: P = 1, R = 1/2 -> F1 = 2/3.
  EXPECT_DOUBLE_EQ(r.per_class[0].f1, 0.5);
  EXPECT_NEAR(r.per_class[1].f1, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(r.macro_f1, (0.5 + 2.0 / 3.0) / 2, 1e-12);
}

}  // namespace
}  // namespace ambulo::motion::context
