#include "storage/db/copy.h"

#include <bit>
#include <utility>

namespace ambulo::storage::db {
namespace {

using motion::Status;
using motion::StatusCode;
using motion::StatusOr;

template <typename U>
void PutBE(std::string& out, U v) {
  char b[sizeof(U)];
  for (std::size_t i = 0; i < sizeof(U); ++i) {
    b[i] = static_cast<char>(v >> (8 * (sizeof(U) - 1 - i)));
  }
  out.append(b, sizeof(U));
}

}  // namespace

CopyEncoder::CopyEncoder() {
  // Signature "PGCOPY\n\377\r\n\0", flags (int32 0), header extension length (int32 0).
  static constexpr char kSignature[] = {'P',  'G',    'C',  'O',  'P', 'Y',
                                        '\n', '\xff', '\r', '\n', '\0'};
  buffer_.append(kSignature, sizeof(kSignature));
  PutBE<std::uint32_t>(buffer_, 0);
  PutBE<std::uint32_t>(buffer_, 0);
}

CopyEncoder& CopyEncoder::BeginRow(std::int16_t num_fields) {
  PutBE(buffer_, static_cast<std::uint16_t>(num_fields));
  ++rows_;
  return *this;
}

CopyEncoder& CopyEncoder::Int2(std::int16_t v) {
  PutBE<std::uint32_t>(buffer_, 2);
  PutBE(buffer_, static_cast<std::uint16_t>(v));
  return *this;
}

CopyEncoder& CopyEncoder::Int4(std::int32_t v) {
  PutBE<std::uint32_t>(buffer_, 4);
  PutBE(buffer_, static_cast<std::uint32_t>(v));
  return *this;
}

CopyEncoder& CopyEncoder::Int8(std::int64_t v) {
  PutBE<std::uint32_t>(buffer_, 8);
  PutBE(buffer_, static_cast<std::uint64_t>(v));
  return *this;
}

CopyEncoder& CopyEncoder::Float4(float v) {
  PutBE<std::uint32_t>(buffer_, 4);
  PutBE(buffer_, std::bit_cast<std::uint32_t>(v));
  return *this;
}

CopyEncoder& CopyEncoder::Float8(double v) {
  PutBE<std::uint32_t>(buffer_, 8);
  PutBE(buffer_, std::bit_cast<std::uint64_t>(v));
  return *this;
}

CopyEncoder& CopyEncoder::Bool(bool v) {
  PutBE<std::uint32_t>(buffer_, 1);
  buffer_.push_back(v ? 1 : 0);
  return *this;
}

CopyEncoder& CopyEncoder::Text(std::string_view v) {
  PutBE(buffer_, static_cast<std::uint32_t>(v.size()));
  buffer_.append(v);
  return *this;
}

CopyEncoder& CopyEncoder::Bytea(std::string_view v) { return Text(v); }

CopyEncoder& CopyEncoder::TimestamptzMicros(std::int64_t unix_micros) {
  return Int8(unix_micros - kPgEpochOffsetMicros);
}

CopyEncoder& CopyEncoder::Null() {
  PutBE<std::uint32_t>(buffer_, 0xffffffffu);
  return *this;
}

void CopyEncoder::Finish() { PutBE<std::uint16_t>(buffer_, 0xffffu); }

StatusOr<CopyWriter> CopyWriter::Start(Connection& conn, std::string_view copy_sql,
                                       std::size_t flush_bytes) {
  Result r(PQexec(conn.raw(), std::string(copy_sql).c_str()));
  AMBULO_RETURN_IF_ERROR(StatusFromResult(conn.raw(), r.get()));
  if (PQresultStatus(r.get()) != PGRES_COPY_IN) {
    return motion::InvalidArgument("not a COPY ... FROM STDIN statement");
  }
  return CopyWriter(&conn, flush_bytes);
}

CopyWriter::CopyWriter(CopyWriter&& other) noexcept
    : conn_(other.conn_),
      flush_bytes_(other.flush_bytes_),
      enc_(std::move(other.enc_)),
      active_(other.active_),
      failed_(other.failed_),
      error_(std::move(other.error_)) {
  other.active_ = false;
}

CopyWriter::~CopyWriter() {
  if (!active_) return;
  PQputCopyEnd(conn_->raw(), "copy abandoned by client");
  while (PGresult* r = PQgetResult(conn_->raw())) PQclear(r);
}

CopyWriter& CopyWriter::BeginRow(std::int16_t num_fields) {
  MaybeFlush();
  enc_.BeginRow(num_fields);
  return *this;
}

void CopyWriter::MaybeFlush() {
  std::string& buf = enc_.buffer();
  if (buf.size() < flush_bytes_) return;
  if (!failed_ && PQputCopyData(conn_->raw(), buf.data(), static_cast<int>(buf.size())) != 1) {
    failed_ = true;
    error_ = PQerrorMessage(conn_->raw());
  }
  buf.clear();
}

StatusOr<std::int64_t> CopyWriter::Finish() {
  if (!active_) return motion::FailedPrecondition("COPY already finished");
  active_ = false;
  enc_.Finish();
  std::string& buf = enc_.buffer();
  PGconn* c = conn_->raw();
  if (!failed_ && PQputCopyData(c, buf.data(), static_cast<int>(buf.size())) != 1) {
    failed_ = true;
    error_ = PQerrorMessage(c);
  }
  buf.clear();
  PQputCopyEnd(c, failed_ ? "client error" : nullptr);
  Status status = Status::Ok();
  std::int64_t rows = 0;
  while (PGresult* raw = PQgetResult(c)) {
    Result r(raw);
    Status s = StatusFromResult(c, raw);
    if (!s.ok() && status.ok()) status = s;
    if (s.ok()) rows += r.affected();
  }
  if (failed_ && status.ok()) status = Status(StatusCode::kUnavailable, "COPY: " + error_);
  if (!status.ok()) return status;
  return rows;
}

}  // namespace ambulo::storage::db
