// Binary COPY writer: streams rows into `COPY table (cols) FROM STDIN (FORMAT binary)`.
//
// Encodes the PGCOPY binary format (11-byte signature, flags, header extension, then per row an
// int16 field count and per field an int32 length + big-endian value; -1 = NULL; int16 -1
// trailer). Values are exact: float4/float8 travel as their IEEE bit patterns, bytea as is.
// The writer buffers about `flush_bytes` and then hands the buffer to libpq, so memory stays
// bounded for any number of rows.
//
// Usage:
//   AMBULO_ASSIGN_OR_RETURN(auto copy, CopyWriter::Start(conn, "COPY imu_rows (t, ax) FROM STDIN "
//                                                             "(FORMAT binary)"));
//   copy.BeginRow(2).Float8(t).Float4(ax);
//   AMBULO_ASSIGN_OR_RETURN(std::int64_t rows, copy.Finish());
// Thread-safety: as the Connection (one thread at a time).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "motion/core/status.h"
#include "storage/db/connection.h"

namespace ambulo::storage::db {

// Microseconds between 1970-01-01 and PostgreSQL's epoch 2000-01-01 (timestamptz base).
inline constexpr std::int64_t kPgEpochOffsetMicros = 946684800LL * 1000000LL;

// Pure encoder of the binary COPY stream (no connection); used by CopyWriter and in tests.
class CopyEncoder {
 public:
  CopyEncoder();  // writes the header
  CopyEncoder& BeginRow(std::int16_t num_fields);
  CopyEncoder& Int2(std::int16_t v);
  CopyEncoder& Int4(std::int32_t v);
  CopyEncoder& Int8(std::int64_t v);
  CopyEncoder& Float4(float v);
  CopyEncoder& Float8(double v);
  CopyEncoder& Bool(bool v);
  CopyEncoder& Text(std::string_view v);
  CopyEncoder& Bytea(std::string_view v);
  // Microseconds since the Unix epoch (UTC).
  CopyEncoder& TimestamptzMicros(std::int64_t unix_micros);
  CopyEncoder& Null();
  // Appends the trailer; call once, after the last row.
  void Finish();

  std::string& buffer() { return buffer_; }
  std::int64_t rows() const { return rows_; }

 private:
  std::string buffer_;
  std::int64_t rows_ = 0;
};

class CopyWriter {
 public:
  // Sends `copy_sql` (must be `COPY ... FROM STDIN (FORMAT binary)`) and enters COPY mode.
  static motion::StatusOr<CopyWriter> Start(Connection& conn, std::string_view copy_sql,
                                            std::size_t flush_bytes = 1 << 20);
  CopyWriter(CopyWriter&& other) noexcept;
  CopyWriter(const CopyWriter&) = delete;
  CopyWriter& operator=(const CopyWriter&) = delete;
  CopyWriter& operator=(CopyWriter&&) = delete;
  // Aborts the COPY (PQputCopyEnd with an error) if Finish was not called.
  ~CopyWriter();

  CopyWriter& BeginRow(std::int16_t num_fields);
  CopyWriter& Int2(std::int16_t v) {
    enc_.Int2(v);
    return *this;
  }
  CopyWriter& Int4(std::int32_t v) {
    enc_.Int4(v);
    return *this;
  }
  CopyWriter& Int8(std::int64_t v) {
    enc_.Int8(v);
    return *this;
  }
  CopyWriter& Float4(float v) {
    enc_.Float4(v);
    return *this;
  }
  CopyWriter& Float8(double v) {
    enc_.Float8(v);
    return *this;
  }
  CopyWriter& Bool(bool v) {
    enc_.Bool(v);
    return *this;
  }
  CopyWriter& Text(std::string_view v) {
    enc_.Text(v);
    return *this;
  }
  CopyWriter& Bytea(std::string_view v) {
    enc_.Bytea(v);
    return *this;
  }
  CopyWriter& TimestamptzMicros(std::int64_t unix_micros) {
    enc_.TimestamptzMicros(unix_micros);
    return *this;
  }
  CopyWriter& Null() {
    enc_.Null();
    return *this;
  }

  // Sends the rest and the trailer, ends COPY and returns the number of rows the server stored.
  // Errors (including those of earlier flushes) are reported here.
  motion::StatusOr<std::int64_t> Finish();

 private:
  CopyWriter(Connection* conn, std::size_t flush_bytes) : conn_(conn), flush_bytes_(flush_bytes) {}
  void MaybeFlush();
  Connection* conn_;
  std::size_t flush_bytes_;
  CopyEncoder enc_;
  bool active_ = true;
  bool failed_ = false;
  std::string error_;
};

}  // namespace ambulo::storage::db
