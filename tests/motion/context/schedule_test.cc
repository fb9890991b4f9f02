#include <gtest/gtest.h>

#include <vector>

#include "motion/context/schedule.h"

namespace ambulo::motion::context {
namespace {

TEST(SensorProfile, DefaultIsTable25) {
  SensorRequirementProfile p = DefaultSensorProfile();
  ASSERT_TRUE(ValidateProfile(p).ok());
  EXPECT_EQ(p.required.at("bus"), (std::vector<std::string>{"waist"}));
  EXPECT_EQ(p.required.at("outdoors").size(), 4u);
  EXPECT_EQ(p.required.at("gym"), (std::vector<std::string>{"right_knee", "right_ankle"}));
  EXPECT_EQ(p.required.at("school"), p.required.at("class"));
  p.required["lab"].push_back("left_foot");
  EXPECT_EQ(ValidateProfile(p).code(), StatusCode::kInvalidArgument);
}

TEST(ActivationSchedule, FollowsTheTimelineAndKeepsEverythingOnWhenUnknown) {
  SensorRequirementProfile p = DefaultSensorProfile();
  std::vector<ContextSpan> timeline = {{0, 3600, "home"}, {3600, 4000, "bus"}, {4000, 4600, "car"},
                                       {4600, 5000, "unknown"}};
  auto s = BuildActivationSchedule(timeline, p);
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(s->size(), 3u);  // bus and car need the same sensor: merged
  EXPECT_EQ((*s)[0].sensors, (std::vector<std::string>{"right_knee", "waist", "right_wrist"}));
  EXPECT_EQ((*s)[1].start_s, 3600);
  EXPECT_EQ((*s)[1].end_s, 4600);
  EXPECT_EQ((*s)[1].sensors, (std::vector<std::string>{"waist"}));
  EXPECT_EQ((*s)[2].sensors.size(), 4u);
  std::vector<ContextSpan> overlapping = {{0, 100, "home"}, {50, 200, "lab"}};
  EXPECT_EQ(BuildActivationSchedule(overlapping, p).status().code(), StatusCode::kInvalidArgument);
}

TEST(Energy, ContextDrivenScheduleOutlastsContinuousAndMatchesTheModel) {
  SensorRequirementProfile p = DefaultSensorProfile();
  // 8 h at home, 8 h in the lab: right_ankle is off at home, right_knee and waist in the lab.
  std::vector<ContextSpan> day = {{0, 8 * 3600.0, "home"}, {8 * 3600.0, 16 * 3600.0, "lab"}};
  auto s = BuildActivationSchedule(day, p);
  ASSERT_TRUE(s.ok());
  PowerModel pm;
  auto r = CompareEnergy(*s, p, pm);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->system_hours_continuous, pm.battery_mwh / pm.active_mw);
  // right_wrist is needed everywhere: it limits the system to the continuous figure.
  for (const SensorEnergy& e : r->sensors) {
    if (e.sensor == "right_wrist") {
      EXPECT_DOUBLE_EQ(e.duty, 1.0);
    }
    if (e.sensor == "right_ankle") {
      EXPECT_DOUBLE_EQ(e.duty, 0.5);
      EXPECT_EQ(e.wake_ups, 1);
      const double pw = 0.5 * pm.active_mw + 0.5 * pm.off_mw + pm.wake_energy_mj / (16 * 3600.0);
      EXPECT_NEAR(e.hours_scheduled, pm.battery_mwh / pw, 1e-9);
      EXPECT_GT(e.hours_scheduled, 1.9 * e.hours_continuous);
    }
  }
  EXPECT_DOUBLE_EQ(r->system_hours_scheduled, r->system_hours_continuous);
  EXPECT_EQ(CompareEnergy({}, p, pm).status().code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace ambulo::motion::context
