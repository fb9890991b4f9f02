// One throwaway PostgreSQL cluster per test binary (a gtest Environment), plus fresh databases
// per test: an empty one (for migration tests) or a copy of a migrated template (fast).
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "storage/db/connection.h"
#include "storage/db/pg_cluster.h"

namespace ambulo::storage::db::testing {

class DbEnvironment : public ::testing::Environment {
 public:
  void SetUp() override;
  void TearDown() override;
  static DbEnvironment* Get();

  bool ok() const { return pg_ && pg_->ok(); }
  std::string error() const;
  // A new, empty database (not migrated); returns its conninfo.
  std::string EmptyDatabase();
  // A new database copied from the migrated template; returns its conninfo.
  std::string MigratedDatabase();
  std::string ConnInfo(const std::string& database) const { return pg_->ConnInfo(database); }

 private:
  std::string NewDatabase(const std::string& template_db);
  std::unique_ptr<ThrowawayPostgres> pg_;
  std::string setup_error_;
  int counter_ = 0;
};

// Fixture: a migrated database and an open connection to it.
class DbTest : public ::testing::Test {
 protected:
  void SetUp() override;
  std::string conninfo_;
  std::unique_ptr<Connection> conn_;
};

// Opens a connection or fails the test.
std::unique_ptr<Connection> MustConnect(const std::string& conninfo);

}  // namespace ambulo::storage::db::testing
