#include "storage/db/connection.h"

#include <bit>
#include <cstring>
#include <utility>

namespace ambulo::storage::db {
namespace {

using motion::Status;
using motion::StatusCode;
using motion::StatusOr;

void PutBE32(std::string& out, std::uint32_t v) {
  char b[4] = {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
               static_cast<char>(v)};
  out.append(b, 4);
}

void PutBE64(std::string& out, std::uint64_t v) {
  PutBE32(out, static_cast<std::uint32_t>(v >> 32));
  PutBE32(out, static_cast<std::uint32_t>(v));
}

std::uint64_t GetBE(const char* p, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

// Binary array: ndim, has_null, elem oid, then (dim, lower bound), then (len, bytes) per element.
std::string ArrayHeader(Oid elem, std::size_t n) {
  std::string out;
  PutBE32(out, 1);
  PutBE32(out, 0);
  PutBE32(out, elem);
  PutBE32(out, static_cast<std::uint32_t>(n));
  PutBE32(out, 1);
  return out;
}

StatusCode CodeForSqlState(std::string_view state) {
  if (state == "23505") return StatusCode::kAlreadyExists;
  if (state == "23503" || state == "23514" || state == "23502") {
    return StatusCode::kFailedPrecondition;
  }
  // Serialization failure, deadlock, or a statement inside an already failed transaction.
  if (state == "40001" || state == "40P01" || state == "25P02") return StatusCode::kAborted;
  if (state.substr(0, 2) == "22") return StatusCode::kInvalidArgument;
  if (state.substr(0, 2) == "08" || state == "57P01" || state == "57P02" || state == "57P03") {
    return StatusCode::kUnavailable;
  }
  return StatusCode::kInternal;
}

std::string TrimMessage(const char* m) {
  std::string s = m ? m : "";
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Params

Params& Params::Add(Oid type, std::string bytes, int format) {
  types_.push_back(type);
  values_.push_back(std::move(bytes));
  nulls_.push_back(false);
  formats_.push_back(format);
  Rebuild();
  return *this;
}

void Params::Rebuild() {
  lengths_.resize(values_.size());
  pointers_.resize(values_.size());
  for (std::size_t i = 0; i < values_.size(); ++i) {
    lengths_[i] = static_cast<int>(values_[i].size());
    pointers_[i] = nulls_[i] ? nullptr : values_[i].data();
  }
}

Params& Params::Text(std::string_view value) { return Add(0, std::string(value), 0); }
Params& Params::Json(std::string_view json_text) {
  return Add(kOidJsonb, std::string(json_text), 0);
}
Params& Params::Timestamptz(std::string_view rfc3339) {
  return Add(kOidTimestamptz, std::string(rfc3339), 0);
}
Params& Params::Bytea(std::string_view bytes) { return Add(kOidBytea, std::string(bytes), 1); }

Params& Params::Int8(std::int64_t value) {
  std::string b;
  PutBE64(b, static_cast<std::uint64_t>(value));
  return Add(kOidInt8, std::move(b), 1);
}

Params& Params::Int4(std::int32_t value) {
  std::string b;
  PutBE32(b, static_cast<std::uint32_t>(value));
  return Add(kOidInt4, std::move(b), 1);
}

Params& Params::Float8(double value) {
  std::string b;
  PutBE64(b, std::bit_cast<std::uint64_t>(value));
  return Add(kOidFloat8, std::move(b), 1);
}

Params& Params::Bool(bool value) { return Add(kOidBool, std::string(1, value ? 1 : 0), 1); }

Params& Params::Null() {
  types_.push_back(0);
  values_.emplace_back();
  nulls_.push_back(true);
  formats_.push_back(0);
  Rebuild();
  return *this;
}

Params& Params::Int8Array(const std::vector<std::int64_t>& values) {
  std::string b = ArrayHeader(kOidInt8, values.size());
  b.reserve(b.size() + values.size() * 12);
  for (std::int64_t v : values) {
    PutBE32(b, 8);
    PutBE64(b, static_cast<std::uint64_t>(v));
  }
  return Add(kOidInt8Array, std::move(b), 1);
}

Params& Params::Int4Array(const std::vector<std::int32_t>& values) {
  std::string b = ArrayHeader(kOidInt4, values.size());
  b.reserve(b.size() + values.size() * 8);
  for (std::int32_t v : values) {
    PutBE32(b, 4);
    PutBE32(b, static_cast<std::uint32_t>(v));
  }
  return Add(kOidInt4Array, std::move(b), 1);
}

Params& Params::Float8Array(const std::vector<double>& values) {
  std::string b = ArrayHeader(kOidFloat8, values.size());
  b.reserve(b.size() + values.size() * 12);
  for (double v : values) {
    PutBE32(b, 8);
    PutBE64(b, std::bit_cast<std::uint64_t>(v));
  }
  return Add(kOidFloat8Array, std::move(b), 1);
}

Params& Params::TextArray(const std::vector<std::string>& values) {
  std::string b = ArrayHeader(kOidText, values.size());
  for (const std::string& v : values) {
    PutBE32(b, static_cast<std::uint32_t>(v.size()));
    b.append(v);
  }
  return Add(kOidTextArray, std::move(b), 1);
}

Params& Params::ByteaArray(const std::vector<std::string_view>& values) {
  std::size_t total = 0;
  for (std::string_view v : values) total += v.size() + 4;
  std::string b = ArrayHeader(kOidBytea, values.size());
  b.reserve(b.size() + total);
  for (std::string_view v : values) {
    PutBE32(b, static_cast<std::uint32_t>(v.size()));
    b.append(v);
  }
  return Add(kOidByteaArray, std::move(b), 1);
}

// ---------------------------------------------------------------------------------------------
// Result

std::int64_t Result::affected() const {
  if (!result_) return 0;
  const char* s = PQcmdTuples(result_.get());
  return (s && *s) ? std::stoll(s) : 0;
}

bool Result::IsNull(int row, int col) const { return PQgetisnull(result_.get(), row, col) != 0; }

std::string_view Result::Raw(int row, int col) const {
  return {PQgetvalue(result_.get(), row, col),
          static_cast<std::size_t>(PQgetlength(result_.get(), row, col))};
}

std::string Result::GetString(int row, int col) const { return std::string(Raw(row, col)); }

std::int64_t Result::GetInt64(int row, int col) const {
  if (IsNull(row, col)) return 0;
  std::string_view raw = Raw(row, col);
  if (PQfformat(result_.get(), col) == 0) return std::stoll(std::string(raw));
  const std::uint64_t u = GetBE(raw.data(), static_cast<int>(raw.size()));
  switch (raw.size()) {
    case 2:
      return static_cast<std::int16_t>(u);
    case 4:
      return static_cast<std::int32_t>(u);
    default:
      return static_cast<std::int64_t>(u);
  }
}

double Result::GetDouble(int row, int col) const {
  if (IsNull(row, col)) return 0.0;
  std::string_view raw = Raw(row, col);
  if (PQfformat(result_.get(), col) == 0) return std::stod(std::string(raw));
  if (raw.size() == 4) {
    return std::bit_cast<float>(static_cast<std::uint32_t>(GetBE(raw.data(), 4)));
  }
  return std::bit_cast<double>(GetBE(raw.data(), 8));
}

bool Result::GetBool(int row, int col) const {
  if (IsNull(row, col)) return false;
  std::string_view raw = Raw(row, col);
  if (PQfformat(result_.get(), col) == 0) return raw == "t";
  return !raw.empty() && raw[0] != 0;
}

std::string Result::GetBytes(int row, int col) const {
  if (IsNull(row, col)) return {};
  if (PQfformat(result_.get(), col) != 0) return GetString(row, col);
  std::size_t len = 0;
  unsigned char* bytes = PQunescapeBytea(
      reinterpret_cast<const unsigned char*>(PQgetvalue(result_.get(), row, col)), &len);
  if (bytes == nullptr) return {};
  std::string out(reinterpret_cast<const char*>(bytes), len);
  PQfreemem(bytes);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Connection

Status StatusFromResult(PGconn* conn, const PGresult* result) {
  if (result == nullptr) {
    return {StatusCode::kUnavailable, "postgres: " + TrimMessage(PQerrorMessage(conn))};
  }
  switch (PQresultStatus(result)) {
    case PGRES_COMMAND_OK:
    case PGRES_TUPLES_OK:
    case PGRES_COPY_IN:
    case PGRES_COPY_OUT:
    case PGRES_EMPTY_QUERY:
      return Status::Ok();
    default:
      break;
  }
  const char* state = PQresultErrorField(result, PG_DIAG_SQLSTATE);
  std::string message = TrimMessage(PQresultErrorMessage(result));
  if (state == nullptr) {
    // No SQLSTATE: libpq-side failure (usually the connection went away).
    const bool broken = conn == nullptr || PQstatus(conn) != CONNECTION_OK;
    return {broken ? StatusCode::kUnavailable : StatusCode::kInternal, "postgres: " + message};
  }
  return {CodeForSqlState(state), std::string("[") + state + "] " + message};
}

StatusOr<std::unique_ptr<Connection>> Connection::Open(const std::string& conninfo) {
  PGconn* conn = PQconnectdb(conninfo.c_str());
  if (conn == nullptr) return Status(StatusCode::kUnavailable, "postgres: out of memory");
  if (PQstatus(conn) != CONNECTION_OK) {
    Status s(StatusCode::kUnavailable,
             "cannot connect to postgres: " + TrimMessage(PQerrorMessage(conn)));
    PQfinish(conn);
    return s;
  }
  // Keep server notices (e.g. "relation already exists, skipping") off stderr.
  PQsetNoticeProcessor(
      conn, [](void*, const char*) {}, nullptr);
  return std::unique_ptr<Connection>(new Connection(conn));
}

Connection::~Connection() {
  if (conn_ != nullptr) PQfinish(conn_);
}

Status Connection::Exec(std::string_view sql) {
  Result r(PQexec(conn_, std::string(sql).c_str()));
  return StatusFromResult(conn_, r.get());
}

StatusOr<Result> Connection::Query(std::string_view sql, const Params& params,
                                   ResultFormat format) {
  Result r(PQexecParams(conn_, std::string(sql).c_str(), params.size(), params.types(),
                        params.values(), params.lengths(), params.formats(),
                        static_cast<int>(format)));
  AMBULO_RETURN_IF_ERROR(StatusFromResult(conn_, r.get()));
  return r;
}

StatusOr<Result> Connection::Prepared(const std::string& name, std::string_view sql,
                                      const Params& params, ResultFormat format) {
  if (!prepared_.contains(name)) {
    Result p(
        PQprepare(conn_, name.c_str(), std::string(sql).c_str(), params.size(), params.types()));
    AMBULO_RETURN_IF_ERROR(StatusFromResult(conn_, p.get()));
    prepared_.insert(name);
  }
  Result r(PQexecPrepared(conn_, name.c_str(), params.size(), params.values(), params.lengths(),
                          params.formats(), static_cast<int>(format)));
  AMBULO_RETURN_IF_ERROR(StatusFromResult(conn_, r.get()));
  return r;
}

bool Connection::IsBroken() const { return conn_ == nullptr || PQstatus(conn_) != CONNECTION_OK; }

bool Connection::InTransaction() const {
  const PGTransactionStatusType s = PQtransactionStatus(conn_);
  return s == PQTRANS_INTRANS || s == PQTRANS_INERROR || s == PQTRANS_ACTIVE;
}

// ---------------------------------------------------------------------------------------------
// Transaction

StatusOr<Transaction> Transaction::Begin(Connection& conn, std::string_view isolation) {
  if (conn.InTransaction()) return Transaction(&conn, /*nested=*/true);
  std::string sql = "BEGIN";
  if (!isolation.empty()) sql += " " + std::string(isolation);
  AMBULO_RETURN_IF_ERROR(conn.Exec(sql));
  return Transaction(&conn, /*nested=*/false);
}

Transaction::Transaction(Transaction&& other) noexcept
    : conn_(other.conn_), nested_(other.nested_), done_(other.done_) {
  other.done_ = true;
}

Transaction::~Transaction() {
  if (!done_ && !nested_) (void)conn_->Exec("ROLLBACK");
}

Status Transaction::Commit() {
  if (done_) return motion::FailedPrecondition("transaction already finished");
  done_ = true;
  if (nested_) return Status::Ok();
  // COMMIT of a failed transaction reports success but rolls back; catch that.
  if (PQtransactionStatus(conn_->raw()) == PQTRANS_INERROR) {
    (void)conn_->Exec("ROLLBACK");
    return {StatusCode::kAborted, "transaction was aborted by an earlier error"};
  }
  return conn_->Exec("COMMIT");
}

Status Transaction::Rollback() {
  if (done_) return Status::Ok();
  done_ = true;
  if (nested_) return Status::Ok();
  return conn_->Exec("ROLLBACK");
}

}  // namespace ambulo::storage::db
