// Real-data test: the DSADS copy in AMBULO_DATA (default ../shared/data from the repository).
#include "clients/activity/dsads_reader.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cmath>
#include <filesystem>

#include "motion/activity/dsads.h"

namespace ambulo::cli::activity {
namespace {

std::filesystem::path DsadsDir() {
  const char* env = std::getenv("AMBULO_DATA");
  const std::filesystem::path root =
      env != nullptr ? std::filesystem::path(env)
                     : std::filesystem::path(AMBULO_SOURCE_DIR) / ".." / "shared" / "data";
  return root / "uci-dsads";
}

TEST(DsadsReader, ReadsOneSubjectIntoLabelledSessions) {
  const std::filesystem::path dir = DsadsDir();
  if (!std::filesystem::exists(dir / "dsads_p1.csv.xz")) {
    GTEST_SKIP() << "DSADS data not found at " << dir << " (set AMBULO_DATA)";
  }
  motion::StatusOr<std::vector<motion::Session>> sessions = ReadDsadsDir(dir, {"p1"});
  ASSERT_TRUE(sessions.ok()) << sessions.status().ToString();
  ASSERT_EQ(sessions->size(), 19u);
  const motion::Session& sitting = (*sessions)[0];
  EXPECT_EQ(sitting.meta.patient_id, "p1");
  ASSERT_EQ(sitting.labels.size(), 1u);
  EXPECT_EQ(sitting.labels[0].activity, "sitting");
  EXPECT_DOUBLE_EQ(sitting.labels[0].end, 150.0);
  ASSERT_EQ(sitting.imus.size(), 5u);
  EXPECT_EQ(sitting.imus[0].sensor_id, "chest");
  EXPECT_EQ(sitting.imus[4].sensor_id, "left_knee");
  EXPECT_EQ(sitting.imus[0].num_frames(), 3750u);  // 30 segments × 125 rows
  EXPECT_DOUBLE_EQ(sitting.imus[0].t[125], 5.0);    // segment 2 starts at 5 s
  EXPECT_TRUE(motion::ValidateSession(sitting).ok());
  // First row of a01/p1/s01.txt: T_xacc = 8.1305; |acc| ≈ g at rest.
  EXPECT_NEAR(sitting.imus[0].frame(0)[0], 8.1305f, 1e-4);
  const float* a = sitting.imus[0].frame(0);
  EXPECT_NEAR(std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), 9.8, 0.3);
  EXPECT_EQ((*sessions)[18].labels[0].activity, "basketball");
  EXPECT_NE(sitting.meta.session_id, (*sessions)[1].meta.session_id);
}

TEST(DsadsReader, RejectsAnUnknownActivityId) {
  const std::string text = "activity,segment,x\n20,1," + std::string("0,", 0) +
                           "1,2,3,4,5,6,7,8,9,1,2,3,4,5,6,7,8,9,1,2,3,4,5,6,7,8,9,1,2,3,4,5,6,7,8,9,1,2,3,4,5,6,7,8,9\n";
  motion::StatusOr<std::vector<motion::Session>> s = ParseDsadsSubject(text, "p9");
  EXPECT_EQ(s.status().code(), motion::StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("unknown activity id 20"), std::string::npos);
}

}  // namespace
}  // namespace ambulo::cli::activity
