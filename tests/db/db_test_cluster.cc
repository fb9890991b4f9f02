// ctest fixture helper: `db_test_cluster start DIR` starts a non-durable PostgreSQL cluster in DIR
// (removing a stale one first) and creates the migrated template database that db_env.h copies
// per test; `db_test_cluster stop DIR` stops it and removes DIR.
#include <cstdio>
#include <filesystem>
#include <string>

#include "storage/db/migrate.h"
#include "storage/db/pg_cluster.h"
#include "tests/db/db_env.h"

namespace {

namespace db = ambulo::storage::db;

int Stop(const std::filesystem::path& dir) {
  std::error_code ec;
  if (std::filesystem::exists(dir / "data" / "PG_VERSION", ec)) {
    db::PgCluster cluster(db::PgClusterOptions{.root = dir, .port = 0, .durable = false});
    if (cluster.IsRunning()) (void)cluster.Stop(/*immediate=*/true);
  }
  std::filesystem::remove_all(dir, ec);
  return 0;
}

int Start(const std::filesystem::path& dir) {
  Stop(dir);
  db::PgCluster cluster(db::PgClusterOptions{.root = dir, .port = 0, .durable = false});
  ambulo::motion::Status s = cluster.Init();
  if (s.ok()) s = cluster.Start();
  if (s.ok()) s = cluster.EnsureDatabase(db::testing::kTemplateDatabase);
  if (s.ok()) s = db::Migrate(cluster.ConnInfo(db::testing::kTemplateDatabase));
  if (!s.ok()) {
    std::fprintf(stderr, "db_test_cluster: %s\n", s.ToString().c_str());
    return 1;
  }
  std::printf("test cluster in %s on port %d\n", dir.c_str(), cluster.port());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: db_test_cluster start|stop DIR\n");
    return 2;
  }
  const std::string mode = argv[1];
  if (mode == "start") return Start(argv[2]);
  if (mode == "stop") return Stop(argv[2]);
  std::fprintf(stderr, "unknown mode %s\n", argv[1]);
  return 2;
}
