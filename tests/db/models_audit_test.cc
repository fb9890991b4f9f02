#include <gtest/gtest.h>

#include "storage/db/audit.h"
#include "storage/db/auth.h"
#include "storage/db/models.h"
#include "tests/db/db_env.h"

namespace ambulo::storage::db {
namespace {

using testing::DbTest;
using ModelsTest = DbTest;
using AuditTest = DbTest;

TEST_F(ModelsTest, ActivationKeepsOneActivePerKindAndPatientOverridesGlobal) {
  ASSERT_TRUE(EnsurePatient(*conn_, "P1").ok());
  const std::string payload("\x00\x01\xff model", 9);
  auto v1 = StoreModel(*conn_, {.kind = "activity",
                                .version = "v1",
                                .payload = payload,
                                .training_report_json = R"({"accuracy": 0.9})"});
  auto v2 = StoreModel(*conn_, {.kind = "activity", .version = "v2", .payload = "two"});
  auto p1 = StoreModel(
      *conn_, {.kind = "activity", .version = "v1", .payload = "mine", .patient_id = "P1"});
  ASSERT_TRUE(v1.ok() && v2.ok() && p1.ok()) << v1.status().ToString();
  EXPECT_EQ(
      StoreModel(*conn_, {.kind = "activity", .version = "v1", .payload = "x"}).status().code(),
      motion::StatusCode::kAlreadyExists);
  EXPECT_EQ(CurrentModel(*conn_, "activity").status().code(), motion::StatusCode::kNotFound);

  ASSERT_TRUE(ActivateModel(*conn_, *v1).ok());
  auto cur = CurrentModel(*conn_, "activity", "P1");
  ASSERT_TRUE(cur.ok());
  EXPECT_EQ(cur->model_id, *v1);  // no patient model active yet: the global one
  EXPECT_EQ(cur->payload, payload);
  EXPECT_EQ(cur->training_report_json, R"({"accuracy": 0.9})");

  ASSERT_TRUE(ActivateModel(*conn_, *v2).ok());
  ASSERT_TRUE(ActivateModel(*conn_, *p1).ok());
  auto global = CurrentModel(*conn_, "activity");
  auto mine = CurrentModel(*conn_, "activity", "P1");
  auto other = CurrentModel(*conn_, "activity", "P2");
  ASSERT_TRUE(global.ok() && mine.ok() && other.ok());
  EXPECT_EQ(global->model_id, *v2);
  EXPECT_EQ(mine->model_id, *p1);
  EXPECT_EQ(mine->patient_id, "P1");
  EXPECT_EQ(other->model_id, *v2);
  auto old = GetModel(*conn_, *v1);
  ASSERT_TRUE(old.ok());
  EXPECT_FALSE(old->active);
  EXPECT_EQ(old->created_at.back(), 'Z');
  EXPECT_EQ(GetModel(*conn_, 424242).status().code(), motion::StatusCode::kNotFound);
  EXPECT_EQ(ActivateModel(*conn_, 424242).code(), motion::StatusCode::kNotFound);
}

TEST_F(AuditTest, RecordsEntriesWithOptionalPatient) {
  ASSERT_TRUE(RecordAudit(*conn_, "user:1", "device.create", "P1", R"({"device": "D1"})").ok());
  ASSERT_TRUE(RecordAudit(*conn_, "system", "migrate", "").ok());
  EXPECT_EQ(RecordAudit(*conn_, "", "x", "").code(), motion::StatusCode::kInvalidArgument);
  EXPECT_EQ(RecordAudit(*conn_, "a", "b", "", "{bad").code(), motion::StatusCode::kInvalidArgument);
  auto r = conn_->Query(
      "SELECT actor, action, COALESCE(patient_id, '-'), detail->>'device' "
      "FROM audit_log ORDER BY audit_id");
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->rows(), 2);
  EXPECT_EQ(r->GetString(0, 2), "P1");
  EXPECT_EQ(r->GetString(0, 3), "D1");
  EXPECT_EQ(r->GetString(1, 2), "-");
}

}  // namespace
}  // namespace ambulo::storage::db
