#include "storage/db/auth.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "tests/db/db_env.h"

namespace ambulo::storage::db {
namespace {

using testing::DbTest;
using AuthTest = DbTest;

// Number of rows, over every table of the schema, whose text form contains `needle`.
std::int64_t RowsContaining(Connection& conn, const std::string& needle) {
  auto tables =
      conn.Query("SELECT quote_ident(tablename) FROM pg_tables WHERE schemaname = 'public'");
  EXPECT_TRUE(tables.ok());
  std::int64_t hits = 0;
  for (int i = 0; i < tables->rows(); ++i) {
    // Table names come from the catalog, quoted by quote_ident; the needle is a parameter.
    auto r = conn.Query("SELECT count(*) FROM " + tables->GetString(i, 0) +
                            " t WHERE strpos(t::text, $1::text) > 0",
                        Params().Text(needle));
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    if (r.ok()) hits += r->GetInt64(0, 0);
  }
  return hits;
}

TEST(Tokens, AreRandomHexAndHashWithSha256) {
  auto a = GenerateToken();
  auto b = GenerateToken();
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->size(), 64u);
  EXPECT_NE(*a, *b);
  EXPECT_EQ(a->find_first_not_of("0123456789abcdef"), std::string::npos);
  // FIPS 180-2 test vector.
  EXPECT_EQ(ToHex(Sha256("abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST_F(AuthTest, CreatedDeviceAuthenticatesWithItsToken) {
  auto creds = CreateDevice(
      *conn_,
      {.patient_id = "P0001", .device_id = "D0001", .study_id = "S1", .timezone = "Europe/Berlin"});
  ASSERT_TRUE(creds.ok()) << creds.status().ToString();
  EXPECT_EQ(creds->device_id, "D0001");
  auto id = AuthenticateDevice(*conn_, creds->token);
  ASSERT_TRUE(id.ok()) << id.status().ToString();
  EXPECT_EQ(id->device_id, "D0001");
  EXPECT_EQ(id->patient_id, "P0001");

  auto enrolled = conn_->Query(
      "SELECT p.timezone FROM patients p JOIN study_patients s USING (patient_id) "
      "WHERE s.study_id = 'S1'");
  ASSERT_TRUE(enrolled.ok());
  ASSERT_EQ(enrolled->rows(), 1);
  EXPECT_EQ(enrolled->GetString(0, 0), "Europe/Berlin");

  std::string wrong = creds->token;
  wrong[0] = wrong[0] == 'a' ? 'b' : 'a';
  EXPECT_EQ(AuthenticateDevice(*conn_, wrong).status().code(),
            motion::StatusCode::kUnauthenticated);
  EXPECT_EQ(AuthenticateDevice(*conn_, "not a token").status().code(),
            motion::StatusCode::kUnauthenticated);
}

TEST_F(AuthTest, PlainTokenIsNowhereInTheDatabase) {
  auto device = CreateDevice(*conn_, {.patient_id = "P0002"});
  auto user = CreateUser(*conn_, "dr who", Role::kClinician, {"S1"});
  ASSERT_TRUE(device.ok() && user.ok());
  EXPECT_EQ(device->device_id.size(), 13u);  // generated "D" + 12 hex
  for (const std::string& token : {device->token, user->token}) {
    EXPECT_EQ(RowsContaining(*conn_, token), 0);
    EXPECT_EQ(RowsContaining(*conn_, ToHex(token)), 0);          // nor its bytes as bytea
    EXPECT_EQ(RowsContaining(*conn_, ToHex(Sha256(token))), 1);  // only its hash, once
  }
}

TEST_F(AuthTest, DuplicateDeviceIdIsAlreadyExistsAndRevokedDeviceIsRejected) {
  auto first = CreateDevice(*conn_, {.patient_id = "P1", .device_id = "D1"});
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(CreateDevice(*conn_, {.patient_id = "P2", .device_id = "D1"}).status().code(),
            motion::StatusCode::kAlreadyExists);
  EXPECT_FALSE(conn_->InTransaction());
  // The failed attempt left no patient P2 behind.
  auto p2 = conn_->Query("SELECT count(*) FROM patients WHERE patient_id = 'P2'");
  ASSERT_TRUE(p2.ok());
  EXPECT_EQ(p2->GetInt64(0, 0), 0);

  ASSERT_TRUE(RevokeDevice(*conn_, "D1").ok());
  EXPECT_EQ(AuthenticateDevice(*conn_, first->token).status().code(),
            motion::StatusCode::kUnauthenticated);
  EXPECT_EQ(RevokeDevice(*conn_, "nope").code(), motion::StatusCode::kNotFound);
  EXPECT_EQ(CreateDevice(*conn_, {.patient_id = ""}).status().code(),
            motion::StatusCode::kInvalidArgument);
}

TEST_F(AuthTest, UsersAuthenticateWithRoleAndStudies) {
  auto u = CreateUser(*conn_, "alice", Role::kResearcher, {"S2", "S1"});
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  auto id = AuthenticateUser(*conn_, u->token);
  ASSERT_TRUE(id.ok());
  EXPECT_EQ(id->user_id, u->user_id);
  EXPECT_EQ(id->name, "alice");
  EXPECT_EQ(id->role, Role::kResearcher);
  EXPECT_EQ(id->studies, (std::vector<std::string>{"S1", "S2"}));
  EXPECT_EQ(ParseRole(RoleName(Role::kClinician)), Role::kClinician);
  EXPECT_FALSE(ParseRole("root").has_value());
}

TEST_F(AuthTest, EnsureAdminTokenCreatesA0600FileOnceThenAuthenticates) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("ambulo_admin_" + std::to_string(::getpid()) + "_" +
       ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::remove_all(dir);
  const auto file = dir / "sub" / "admin.token";
  auto first = EnsureAdminToken(*conn_, file);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_EQ(first->role, Role::kAdmin);
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);

  auto second = EnsureAdminToken(*conn_, file);
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_EQ(second->user_id, first->user_id);
  auto users = conn_->Query("SELECT count(*) FROM users");
  ASSERT_TRUE(users.ok());
  EXPECT_EQ(users->GetInt64(0, 0), 1);

  { std::ofstream(file, std::ios::trunc) << std::string(64, 'a') << "\n"; }
  EXPECT_EQ(EnsureAdminToken(*conn_, file).status().code(), motion::StatusCode::kUnauthenticated);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ambulo::storage::db
