#include "storage/db/auth.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

namespace ambulo::storage::db {
namespace {

using motion::Status;
using motion::StatusCode;
using motion::StatusOr;

Status Unauthenticated(std::string m) { return {StatusCode::kUnauthenticated, std::move(m)}; }

StatusOr<std::string> RandomHex(int bytes) {
  std::string raw(static_cast<std::size_t>(bytes), '\0');
  if (RAND_bytes(reinterpret_cast<unsigned char*>(raw.data()), bytes) != 1) {
    return motion::Internal("RAND_bytes failed");
  }
  return ToHex(raw);
}

bool IsTokenShaped(std::string_view token) {
  if (token.size() != 64) return false;
  return std::all_of(token.begin(), token.end(),
                     [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

StatusOr<std::vector<std::string>> UserStudies(Connection& conn, std::int64_t user_id) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("auth_user_studies",
                              "SELECT study_id FROM user_studies WHERE user_id = $1 ORDER BY 1",
                              Params().Int8(user_id)));
  std::vector<std::string> studies;
  for (int i = 0; i < r.rows(); ++i) studies.push_back(r.GetString(i, 0));
  return studies;
}

StatusOr<std::string> ReadTokenFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return motion::FailedPrecondition("cannot read token file " + path.string());
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  return token;
}

}  // namespace

StatusOr<std::string> GenerateToken() { return RandomHex(32); }

std::string Sha256(std::string_view data) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(data.data(), data.size(), md, &len, EVP_sha256(), nullptr);
  return std::string(reinterpret_cast<const char*>(md), len);
}

std::string ToHex(std::string_view bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(bytes.size() * 2);
  for (char c : bytes) {
    const auto u = static_cast<unsigned char>(c);
    out.push_back(kDigits[u >> 4]);
    out.push_back(kDigits[u & 15]);
  }
  return out;
}

Status EnsurePatient(Connection& conn, std::string_view patient_id, std::string_view timezone,
                     std::string_view pseudonym) {
  if (patient_id.empty()) return motion::InvalidArgument("patient_id is empty");
  std::string pseudo(pseudonym);
  if (pseudo.empty()) {
    AMBULO_ASSIGN_OR_RETURN(std::string hex, RandomHex(6));
    pseudo = "PS-" + hex;
  }
  return conn
      .Prepared("auth_ensure_patient",
                "INSERT INTO patients (patient_id, timezone, pseudonym) "
                "VALUES ($1::text, COALESCE(NULLIF($2::text, ''), 'UTC'), $3::text) "
                "ON CONFLICT (patient_id) DO UPDATE SET timezone = EXCLUDED.timezone "
                "WHERE NULLIF($2::text, '') IS NOT NULL AND patients.timezone <> $2::text",
                Params().Text(patient_id).Text(timezone).Text(pseudo))
      .status();
}

Status EnsureStudy(Connection& conn, std::string_view study_id, std::string_view name) {
  if (study_id.empty()) return motion::InvalidArgument("study_id is empty");
  return conn
      .Prepared("auth_ensure_study",
                "INSERT INTO studies (study_id, name) "
                "VALUES ($1::text, COALESCE(NULLIF($2::text, ''), $1::text)) "
                "ON CONFLICT (study_id) DO NOTHING",
                Params().Text(study_id).Text(name))
      .status();
}

Status EnrollPatient(Connection& conn, std::string_view study_id, std::string_view patient_id) {
  return conn
      .Prepared("auth_enroll_patient",
                "INSERT INTO study_patients (study_id, patient_id) VALUES ($1::text, $2::text) "
                "ON CONFLICT DO NOTHING",
                Params().Text(study_id).Text(patient_id))
      .status();
}

StatusOr<DeviceCredentials> CreateDevice(Connection& conn, const NewDevice& device) {
  if (device.patient_id.empty()) return motion::InvalidArgument("patient_id is empty");
  DeviceCredentials creds;
  creds.patient_id = device.patient_id;
  creds.device_id = device.device_id;
  if (creds.device_id.empty()) {
    AMBULO_ASSIGN_OR_RETURN(std::string hex, RandomHex(6));
    creds.device_id = "D" + hex;
  }
  AMBULO_ASSIGN_OR_RETURN(creds.token, GenerateToken());

  AMBULO_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn));
  AMBULO_RETURN_IF_ERROR(EnsurePatient(conn, device.patient_id, device.timezone));
  if (!device.study_id.empty()) {
    AMBULO_RETURN_IF_ERROR(EnsureStudy(conn, device.study_id));
    AMBULO_RETURN_IF_ERROR(EnrollPatient(conn, device.study_id, device.patient_id));
  }
  Status s =
      conn.Prepared(
              "auth_create_device",
              "INSERT INTO devices (device_id, patient_id, token_hash) "
              "VALUES ($1::text, $2::text, $3)",
              Params().Text(creds.device_id).Text(creds.patient_id).Bytea(Sha256(creds.token)))
          .status();
  if (s.code() == StatusCode::kAlreadyExists) {
    return Status(StatusCode::kAlreadyExists, "device " + creds.device_id + " already exists");
  }
  AMBULO_RETURN_IF_ERROR(s);
  AMBULO_RETURN_IF_ERROR(tx.Commit());
  return creds;
}

StatusOr<DeviceIdentity> AuthenticateDevice(Connection& conn, std::string_view token) {
  if (!IsTokenShaped(token)) return Unauthenticated("malformed device token");
  AMBULO_ASSIGN_OR_RETURN(Result r, conn.Prepared("auth_device",
                                                  "SELECT device_id, patient_id FROM devices "
                                                  "WHERE token_hash = $1 AND revoked_at IS NULL",
                                                  Params().Bytea(Sha256(token))));
  if (r.rows() == 0) return Unauthenticated("unknown or revoked device token");
  return DeviceIdentity{r.GetString(0, 0), r.GetString(0, 1)};
}

Status RevokeDevice(Connection& conn, std::string_view device_id) {
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("auth_revoke_device",
                              "UPDATE devices SET revoked_at = COALESCE(revoked_at, now()) "
                              "WHERE device_id = $1::text",
                              Params().Text(device_id)));
  if (r.affected() == 0) return motion::NotFound("unknown device " + std::string(device_id));
  return Status::Ok();
}

std::string_view RoleName(Role role) {
  switch (role) {
    case Role::kAdmin:
      return "admin";
    case Role::kClinician:
      return "clinician";
    case Role::kResearcher:
      return "researcher";
  }
  return "researcher";
}

std::optional<Role> ParseRole(std::string_view name) {
  if (name == "admin") return Role::kAdmin;
  if (name == "clinician") return Role::kClinician;
  if (name == "researcher") return Role::kResearcher;
  return std::nullopt;
}

StatusOr<UserCredentials> CreateUser(Connection& conn, std::string_view name, Role role,
                                     const std::vector<std::string>& studies) {
  if (name.empty()) return motion::InvalidArgument("user name is empty");
  UserCredentials creds;
  AMBULO_ASSIGN_OR_RETURN(creds.token, GenerateToken());
  AMBULO_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn));
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("auth_create_user",
                              "INSERT INTO users (name, role, token_hash) "
                              "VALUES ($1::text, $2::text, $3) RETURNING user_id",
                              Params().Text(name).Text(RoleName(role)).Bytea(Sha256(creds.token))));
  creds.user_id = r.GetInt64(0, 0);
  for (const std::string& study : studies) {
    AMBULO_RETURN_IF_ERROR(EnsureStudy(conn, study));
    AMBULO_RETURN_IF_ERROR(
        conn.Prepared("auth_user_study",
                      "INSERT INTO user_studies (user_id, study_id) VALUES ($1, $2::text) "
                      "ON CONFLICT DO NOTHING",
                      Params().Int8(creds.user_id).Text(study))
            .status());
  }
  AMBULO_RETURN_IF_ERROR(tx.Commit());
  return creds;
}

StatusOr<UserIdentity> AuthenticateUser(Connection& conn, std::string_view token) {
  if (!IsTokenShaped(token)) return Unauthenticated("malformed user token");
  AMBULO_ASSIGN_OR_RETURN(Result r, conn.Prepared("auth_user",
                                                  "SELECT user_id, name, role FROM users "
                                                  "WHERE token_hash = $1 AND disabled_at IS NULL",
                                                  Params().Bytea(Sha256(token))));
  if (r.rows() == 0) return Unauthenticated("unknown or disabled user token");
  UserIdentity id;
  id.user_id = r.GetInt64(0, 0);
  id.name = r.GetString(0, 1);
  id.role = ParseRole(r.GetString(0, 2)).value_or(Role::kResearcher);
  AMBULO_ASSIGN_OR_RETURN(id.studies, UserStudies(conn, id.user_id));
  return id;
}

Status DisableUser(Connection& conn, std::int64_t user_id) {
  AMBULO_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn));
  AMBULO_ASSIGN_OR_RETURN(
      Result r, conn.Prepared("auth_disable_user",
                              "UPDATE users SET disabled_at = COALESCE(disabled_at, now()) "
                              "WHERE user_id = $1",
                              Params().Int8(user_id)));
  if (r.affected() == 0) return motion::NotFound("unknown user " + std::to_string(user_id));
  AMBULO_RETURN_IF_ERROR(conn.Prepared("auth_notify_changed", "SELECT pg_notify($1::text, $2::text)",
                                       Params().Text(kAuthChangedChannel)
                                           .Text(std::to_string(user_id)))
                             .status());
  return tx.Commit();
}

Status GrantStudy(Connection& conn, std::int64_t user_id, std::string_view study_id) {
  AMBULO_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn));
  AMBULO_RETURN_IF_ERROR(EnsureStudy(conn, study_id));
  Status s = conn.Prepared("auth_user_study",
                           "INSERT INTO user_studies (user_id, study_id) VALUES ($1, $2::text) "
                           "ON CONFLICT DO NOTHING",
                           Params().Int8(user_id).Text(study_id))
                 .status();
  if (s.code() == StatusCode::kFailedPrecondition) {
    return motion::NotFound("unknown user " + std::to_string(user_id));
  }
  AMBULO_RETURN_IF_ERROR(s);
  AMBULO_RETURN_IF_ERROR(conn.Prepared("auth_notify_changed", "SELECT pg_notify($1::text, $2::text)",
                                       Params().Text(kAuthChangedChannel)
                                           .Text(std::to_string(user_id)))
                             .status());
  return tx.Commit();
}

StatusOr<UserIdentity> EnsureAdminToken(Connection& conn, const std::filesystem::path& token_file,
                                        std::string_view name) {
  auto authenticate_file = [&]() -> StatusOr<UserIdentity> {
    // Another process may have just created the file and not yet written it: wait briefly.
    for (int attempt = 0;; ++attempt) {
      AMBULO_ASSIGN_OR_RETURN(std::string token, ReadTokenFile(token_file));
      if (!token.empty() || attempt >= 50) {
        AMBULO_ASSIGN_OR_RETURN(UserIdentity id, AuthenticateUser(conn, token));
        if (id.role != Role::kAdmin) {
          return Status(StatusCode::kPermissionDenied,
                        "token in " + token_file.string() + " is not an admin token");
        }
        return id;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  };
  std::error_code ec;
  if (std::filesystem::exists(token_file, ec)) return authenticate_file();

  if (token_file.has_parent_path())
    std::filesystem::create_directories(token_file.parent_path(), ec);
  AMBULO_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn));
  AMBULO_ASSIGN_OR_RETURN(UserCredentials creds, CreateUser(conn, name, Role::kAdmin));
  const int fd = ::open(token_file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    const int err = errno;
    AMBULO_RETURN_IF_ERROR(tx.Rollback());
    if (err == EEXIST) return authenticate_file();
    return motion::FailedPrecondition("cannot create " + token_file.string() + ": " +
                                      std::strerror(err));
  }
  const std::string line = creds.token + "\n";
  const bool written = ::fchmod(fd, 0600) == 0 &&
                       ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) &&
                       ::fsync(fd) == 0;
  ::close(fd);
  if (!written) {
    std::filesystem::remove(token_file, ec);
    return motion::Internal("cannot write " + token_file.string());
  }
  Status committed = tx.Commit();
  if (!committed.ok()) {
    std::filesystem::remove(token_file, ec);
    return committed;
  }
  return AuthenticateUser(conn, creds.token);
}

}  // namespace ambulo::storage::db
