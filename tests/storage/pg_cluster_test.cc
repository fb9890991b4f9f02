#include "storage/db/pg_cluster.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>

namespace ambulo::storage::db {
namespace {

TEST(ThrowawayPostgres, StartsAndAcceptsQueries) {
  ThrowawayPostgres pg;
  ASSERT_TRUE(pg.ok()) << pg.status().ToString();
  ASSERT_TRUE(pg.cluster().EnsureDatabase("ambulo_test").ok());
  PGconn* conn = PQconnectdb(pg.ConnInfo("ambulo_test").c_str());
  ASSERT_EQ(PQstatus(conn), CONNECTION_OK) << PQerrorMessage(conn);
  PGresult* r = PQexec(conn, "SELECT 40 + 2");
  ASSERT_EQ(PQresultStatus(r), PGRES_TUPLES_OK);
  EXPECT_STREQ(PQgetvalue(r, 0, 0), "42");
  PQclear(r);
  PQfinish(conn);
  EXPECT_TRUE(pg.cluster().IsRunning());
}

}  // namespace
}  // namespace ambulo::storage::db
