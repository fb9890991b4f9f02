#include "tests/db/db_env.h"

#include "storage/db/migrate.h"

namespace ambulo::storage::db::testing {
namespace {

DbEnvironment* g_env = nullptr;

// Registered before main() runs; gtest owns and deletes it.
[[maybe_unused]] ::testing::Environment* const kRegistered = [] {
  g_env = new DbEnvironment();
  return ::testing::AddGlobalTestEnvironment(g_env);
}();

constexpr const char* kTemplate = "ambulo_template";

}  // namespace

DbEnvironment* DbEnvironment::Get() { return g_env; }

void DbEnvironment::SetUp() {
  pg_ = std::make_unique<ThrowawayPostgres>();
  if (!pg_->ok()) return;
  motion::Status s = pg_->cluster().EnsureDatabase(kTemplate);
  if (s.ok()) s = Migrate(pg_->ConnInfo(kTemplate));
  if (!s.ok()) setup_error_ = "template database: " + s.ToString();
}

void DbEnvironment::TearDown() { pg_.reset(); }

std::string DbEnvironment::error() const {
  if (!pg_) return "environment not set up";
  if (!pg_->ok()) return pg_->status().ToString();
  return setup_error_;
}

std::string DbEnvironment::NewDatabase(const std::string& template_db) {
  const std::string name = "t" + std::to_string(++counter_);
  auto admin = Connection::Open(pg_->ConnInfo("postgres"));
  if (!admin.ok()) return "";
  // Identifiers cannot be parameters; both names are generated here, not user input.
  if (!(*admin)
           ->Exec("CREATE DATABASE " + name + " TEMPLATE " + template_db + " STRATEGY FILE_COPY")
           .ok())
    return "";
  return pg_->ConnInfo(name);
}

std::string DbEnvironment::EmptyDatabase() { return NewDatabase("template0"); }
std::string DbEnvironment::MigratedDatabase() { return NewDatabase(kTemplate); }

std::unique_ptr<Connection> MustConnect(const std::string& conninfo) {
  auto conn = Connection::Open(conninfo);
  EXPECT_TRUE(conn.ok()) << conn.status().ToString();
  return conn.ok() ? std::move(conn).value() : nullptr;
}

void DbTest::SetUp() {
  DbEnvironment* env = DbEnvironment::Get();
  ASSERT_TRUE(env->ok() && env->error().empty()) << "throwaway PostgreSQL: " << env->error();
  conninfo_ = env->MigratedDatabase();
  ASSERT_FALSE(conninfo_.empty());
  conn_ = MustConnect(conninfo_);
  ASSERT_NE(conn_, nullptr);
}

}  // namespace ambulo::storage::db::testing
