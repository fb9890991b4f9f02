// Patients, studies, devices and users, with bearer tokens stored hashed.
//
// Tokens are 32 random bytes (OpenSSL RAND_bytes) written as 64 lower-case hex characters. Only
// SHA-256(token) is stored (`token_hash bytea UNIQUE`), so a database dump reveals no usable
// token; authentication hashes the presented token and looks the hash up (an index lookup; the
// comparison is on a hash, so its timing reveals nothing about the token).
//
// Every function takes a Connection& so the caller controls transactions; functions that write
// several rows open a (possibly nested, see Transaction) transaction themselves.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"
#include "storage/db/connection.h"

namespace ambulo::storage::db {

// 32 random bytes as 64 hex characters.
motion::StatusOr<std::string> GenerateToken();
// SHA-256 of `data`, 32 raw bytes.
std::string Sha256(std::string_view data);
// Lower-case hex of `bytes`.
std::string ToHex(std::string_view bytes);

// Creates the patient if missing; updates the timezone if `timezone` is non-empty. The pseudonym
// is set once (a random "PS-xxxxxxxx" unless given).
motion::Status EnsurePatient(Connection& conn, std::string_view patient_id,
                             std::string_view timezone = "", std::string_view pseudonym = "");
// Creates the study if missing (name defaults to the id) and enrolls the patient if given.
motion::Status EnsureStudy(Connection& conn, std::string_view study_id, std::string_view name = "");
motion::Status EnrollPatient(Connection& conn, std::string_view study_id,
                             std::string_view patient_id);

struct NewDevice {
  std::string patient_id = {};  // required; created if missing
  std::string device_id = {};   // empty: generated ("D" + 12 hex)
  std::string study_id = {};    // optional: the patient is enrolled in it (created if missing)
  std::string timezone = {};    // optional: IANA zone of the patient
};

struct DeviceCredentials {
  std::string device_id = {};
  std::string patient_id = {};
  std::string token = {};  // plain; shown once, never stored
};

// INVALID_ARGUMENT for an empty patient id, ALREADY_EXISTS if the device id is taken.
motion::StatusOr<DeviceCredentials> CreateDevice(Connection& conn, const NewDevice& device);

struct DeviceIdentity {
  std::string device_id = {};
  std::string patient_id = {};
};

// UNAUTHENTICATED if the token is unknown or the device was revoked.
motion::StatusOr<DeviceIdentity> AuthenticateDevice(Connection& conn, std::string_view token);
// Sets revoked_at; NOT_FOUND for an unknown device. Idempotent.
motion::Status RevokeDevice(Connection& conn, std::string_view device_id);

enum class Role { kAdmin, kClinician, kResearcher };
std::string_view RoleName(Role role);  // "admin" | "clinician" | "researcher"
std::optional<Role> ParseRole(std::string_view name);

struct UserCredentials {
  std::int64_t user_id = 0;
  std::string token = {};  // plain; shown once
};

// Creates a user with access to `studies` (created if missing).
motion::StatusOr<UserCredentials> CreateUser(Connection& conn, std::string_view name, Role role,
                                             const std::vector<std::string>& studies = {});

struct UserIdentity {
  std::int64_t user_id = 0;
  std::string name = {};
  Role role = Role::kResearcher;
  std::vector<std::string> studies = {};  // sorted
};

// UNAUTHENTICATED if the token is unknown or the user was disabled.
motion::StatusOr<UserIdentity> AuthenticateUser(Connection& conn, std::string_view token);

// Sets disabled_at (idempotent) and sends NOTIFY on kAuthChangedChannel with the user id, so
// processes that cache token lookups drop the user's entries when the transaction commits.
// NOT_FOUND for an unknown user.
inline constexpr std::string_view kAuthChangedChannel = "ambulo_auth_changed";
motion::Status DisableUser(Connection& conn, std::int64_t user_id);

// Gives the user access to the study (created if missing). NOT_FOUND for an unknown user.
motion::Status GrantStudy(Connection& conn, std::int64_t user_id, std::string_view study_id);

// For the gateway's --admin-token-file. If `token_file` does not exist: creates an admin user
// named `name` and writes its plain token (one line) to the file, created with mode 0600
// (O_EXCL, so two processes racing do not both write). If it exists: reads the token and
// authenticates it (UNAUTHENTICATED if it no longer matches a user). Returns the admin identity.
motion::StatusOr<UserIdentity> EnsureAdminToken(Connection& conn,
                                                const std::filesystem::path& token_file,
                                                std::string_view name = "admin");

}  // namespace ambulo::storage::db
