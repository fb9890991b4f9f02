// A project-managed PostgreSQL 15 cluster in a local data directory.
//
// Used by `ambulo up` (a persistent cluster under the stack's data directory) and by the test
// harness (a throwaway cluster in a temporary directory). Runs Debian's initdb/pg_ctl from
// /usr/lib/postgresql/15/bin (override with AMBULO_PG_BIN); as root, through `runuser -u postgres`
// because initdb refuses to run as root. Listens on 127.0.0.1 only, with the Unix socket in the
// data directory's parent, so it never touches the system cluster.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "motion/core/status.h"

namespace ambulo::storage::db {

struct PgClusterOptions {
  std::filesystem::path root;  // holds data/, server.log and the socket
  int port = 0;                // 0 = pick a free port
  bool durable = true;         // false: fsync=off etc. (tests only)
  std::string superuser = "postgres";
};

class PgCluster {
 public:
  explicit PgCluster(PgClusterOptions options);
  ~PgCluster();  // does not stop the server; call Stop()
  PgCluster(const PgCluster&) = delete;
  PgCluster& operator=(const PgCluster&) = delete;

  // Runs initdb if root/data does not exist yet. Idempotent.
  motion::Status Init();
  // Starts the server (waits until it accepts connections). If it is already running, reads its
  // port from postmaster.pid and returns OK.
  motion::Status Start();
  // Fast shutdown; `immediate` skips the checkpoint (tests).
  motion::Status Stop(bool immediate = false);
  bool IsRunning() const;

  int port() const { return port_; }
  // libpq connection string for `database` as the superuser, over TCP on 127.0.0.1.
  std::string ConnInfo(const std::string& database = "postgres") const;
  // Creates `database` if it does not exist.
  motion::Status EnsureDatabase(const std::string& database);

 private:
  PgClusterOptions options_;
  int port_ = 0;
};

// A throwaway cluster in a fresh temporary directory, started in the constructor and removed in
// the destructor. For tests; `ok()` tells whether it came up and `error()` why not.
class ThrowawayPostgres {
 public:
  ThrowawayPostgres();
  ~ThrowawayPostgres();
  bool ok() const { return status_.ok(); }
  const motion::Status& status() const { return status_; }
  std::string ConnInfo(const std::string& database = "postgres") const;
  PgCluster& cluster() { return *cluster_; }

 private:
  std::filesystem::path dir_;
  std::unique_ptr<PgCluster> cluster_;
  motion::Status status_;
};

// A free TCP port on 127.0.0.1 (bind to port 0, read it back, close). Racy by nature; callers
// retry on "address in use".
int PickFreePort();

}  // namespace ambulo::storage::db
