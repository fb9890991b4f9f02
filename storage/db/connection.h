// One libpq connection with parameterised queries, lazily prepared statements and transactions.
//
// All SQL of the project lives in storage/db; callers outside it use the repositories (ingest.h,
// jobs.h, auth.h, models.h, audit.h) and only pass a Connection& around so that they control the
// transaction boundaries. Values always travel as parameters (PQexecParams / PQexecPrepared),
// never spliced into SQL text.
//
// Error mapping (motion::Status codes, shared with gRPC):
//   connection lost / cannot connect          -> UNAVAILABLE
//   unique_violation (23505)                  -> ALREADY_EXISTS
//   foreign_key_violation (23503), check (23514), not_null (23502) -> FAILED_PRECONDITION
//   data exceptions (22xxx), invalid text representation -> INVALID_ARGUMENT
//   serialization failure / deadlock (40001, 40P01), statement in a failed transaction
//   (25P02)                                                -> ABORTED
//   anything else                                          -> INTERNAL
// The message starts with the SQLSTATE in brackets, e.g. "[23505] duplicate key value ...".
//
// Thread-safety: a Connection is used by one thread at a time (libpq's rule). Share connections
// between threads through a Pool (pool.h).
#pragma once

#include <libpq-fe.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::storage::db {

// PostgreSQL type OIDs used for parameters (pg_type.h is a server header; these never change).
inline constexpr Oid kOidBool = 16;
inline constexpr Oid kOidBytea = 17;
inline constexpr Oid kOidInt8 = 20;
inline constexpr Oid kOidInt2 = 21;
inline constexpr Oid kOidInt4 = 23;
inline constexpr Oid kOidText = 25;
inline constexpr Oid kOidFloat4 = 700;
inline constexpr Oid kOidFloat8 = 701;
inline constexpr Oid kOidTimestamptz = 1184;
inline constexpr Oid kOidJsonb = 3802;
inline constexpr Oid kOidInt8Array = 1016;
inline constexpr Oid kOidInt4Array = 1007;
inline constexpr Oid kOidTextArray = 1009;
inline constexpr Oid kOidByteaArray = 1001;
inline constexpr Oid kOidFloat8Array = 1022;

// Parameters of one statement, $1, $2, ... in the order added. Numbers and bytea are sent in
// binary (exact: float8 bits survive, bytea needs no escaping); text/json as text.
class Params {
 public:
  Params() = default;
  Params& Text(std::string_view value);           // server infers the type (unknown)
  Params& Json(std::string_view json_text);       // jsonb
  Params& Timestamptz(std::string_view rfc3339);  // "2026-12-01T08:00:00Z"
  Params& Bytea(std::string_view bytes);          // binary bytea
  Params& Int8(std::int64_t value);
  Params& Int4(std::int32_t value);
  Params& Float8(double value);
  Params& Bool(bool value);
  Params& Null();
  // One-dimensional arrays in the binary array format (for `unnest($n::int8[])` bulk
  // statements: many rows, one round trip).
  Params& Int8Array(const std::vector<std::int64_t>& values);
  Params& Int4Array(const std::vector<std::int32_t>& values);
  Params& Float8Array(const std::vector<double>& values);
  Params& TextArray(const std::vector<std::string>& values);
  Params& ByteaArray(const std::vector<std::string_view>& values);

  int size() const { return static_cast<int>(values_.size()); }
  // Raw arrays for PQexecParams; valid while this object lives and is not modified.
  const Oid* types() const { return types_.data(); }
  const char* const* values() const { return pointers_.data(); }
  const int* lengths() const { return lengths_.data(); }
  const int* formats() const { return formats_.data(); }

 private:
  Params& Add(Oid type, std::string bytes, int format);
  void Rebuild();
  std::vector<Oid> types_;
  std::vector<std::string> values_;
  std::vector<bool> nulls_;
  std::vector<int> lengths_;
  std::vector<int> formats_;
  std::vector<const char*> pointers_;
};

// Owns a PGresult. Values are read by row and column; accessors understand both text and binary
// result formats for the column types listed above.
class Result {
 public:
  Result() = default;
  explicit Result(PGresult* result) : result_(result, &PQclear) {}
  int rows() const { return result_ ? PQntuples(result_.get()) : 0; }
  int cols() const { return result_ ? PQnfields(result_.get()) : 0; }
  // Number of rows affected by INSERT/UPDATE/DELETE (PQcmdTuples), 0 if none.
  std::int64_t affected() const;
  bool IsNull(int row, int col) const;
  // Raw bytes as delivered (text form for text results).
  std::string_view Raw(int row, int col) const;
  std::string GetString(int row, int col) const;
  std::int64_t GetInt64(int row, int col) const;  // int2/int4/int8 columns
  double GetDouble(int row, int col) const;       // float4/float8 columns (exact in binary mode)
  bool GetBool(int row, int col) const;
  std::string GetBytes(int row, int col) const;  // bytea (hex-decoded for text results)
  PGresult* get() const { return result_.get(); }

 private:
  std::shared_ptr<PGresult> result_;
};

enum class ResultFormat { kText = 0, kBinary = 1 };

class Connection {
 public:
  // Connects (blocking) with a libpq connection string. UNAVAILABLE if the server is unreachable.
  static motion::StatusOr<std::unique_ptr<Connection>> Open(const std::string& conninfo);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Runs SQL without parameters, possibly several statements (DDL, migrations). Discards rows.
  motion::Status Exec(std::string_view sql);
  // One statement with parameters, not prepared (ad-hoc and rarely run statements).
  motion::StatusOr<Result> Query(std::string_view sql, const Params& params = Params(),
                                 ResultFormat format = ResultFormat::kText);
  // Prepares `sql` under `name` on first use on this connection (PQprepare), then executes it
  // (PQexecPrepared). The same name must always carry the same SQL; repositories use their
  // function name as the statement name.
  motion::StatusOr<Result> Prepared(const std::string& name, std::string_view sql,
                                    const Params& params = Params(),
                                    ResultFormat format = ResultFormat::kText);

  // True once libpq reports the connection as bad (the pool then discards it).
  bool IsBroken() const;
  // True inside an open transaction block (BEGIN issued and not yet finished).
  bool InTransaction() const;
  PGconn* raw() const { return conn_; }

 private:
  explicit Connection(PGconn* conn) : conn_(conn) {}
  PGconn* conn_ = nullptr;
  std::unordered_set<std::string> prepared_;
};

// Converts a finished PGresult (or its absence) into a Status, using the mapping above.
motion::Status StatusFromResult(PGconn* conn, const PGresult* result);

// RAII transaction. Begin() issues BEGIN; the destructor issues ROLLBACK unless Commit()
// succeeded. If the connection is already inside a transaction, Begin() returns a nested no-op
// handle (Commit and rollback are left to the outer owner), so repositories that need atomicity
// can open a Transaction unconditionally and still compose into a caller's transaction.
class Transaction {
 public:
  // `isolation` e.g. "ISOLATION LEVEL SERIALIZABLE"; empty = server default (READ COMMITTED).
  static motion::StatusOr<Transaction> Begin(Connection& conn, std::string_view isolation = "");
  Transaction(Transaction&& other) noexcept;
  Transaction& operator=(Transaction&&) = delete;
  Transaction(const Transaction&) = delete;
  ~Transaction();

  motion::Status Commit();
  motion::Status Rollback();
  Connection& conn() { return *conn_; }
  bool nested() const { return nested_; }

 private:
  Transaction(Connection* conn, bool nested) : conn_(conn), nested_(nested) {}
  Connection* conn_;
  bool nested_;
  bool done_ = false;
};

}  // namespace ambulo::storage::db
