#include "gateway/query_auth.h"

#include <libpq-fe.h>
#include <poll.h>

#include <cstdlib>

#include "services/common/log.h"
#include "storage/db/connection.h"

namespace ambulo::gateway {
namespace {

namespace db = storage::db;
using motion::Status;
using motion::StatusCode;

Status Unauthenticated(std::string m) { return {StatusCode::kUnauthenticated, std::move(m)}; }

}  // namespace

UserAuthenticator::UserAuthenticator(db::Pool* pool, UserAuthOptions options)
    : pool_(pool), options_(std::move(options)) {}

UserAuthenticator::~UserAuthenticator() { Stop(); }

void UserAuthenticator::Start() {
  if (options_.conninfo.empty() || options_.ttl_s <= 0.0 || listener_.joinable()) return;
  stop_ = false;
  listener_ = std::thread([this] { Listen(); });
}

void UserAuthenticator::Stop() {
  stop_ = true;
  if (listener_.joinable()) listener_.join();
  listening_ = false;
}

bool UserAuthenticator::CacheEnabled() const { return options_.ttl_s > 0.0 && listening_.load(); }

motion::StatusOr<QueryUser> UserAuthenticator::Authenticate(std::string_view authorization) {
  static constexpr std::string_view kBearer = "Bearer ";
  if (authorization.empty()) {
    return Unauthenticated("missing 'Authorization: Bearer <user token>'");
  }
  if (authorization.size() <= kBearer.size() ||
      !std::equal(kBearer.begin(), kBearer.end(), authorization.begin(),
                  [](char a, char b) { return std::tolower(a) == std::tolower(b); })) {
    return Unauthenticated("Authorization must be 'Bearer <user token>'");
  }
  std::string_view token = authorization.substr(kBearer.size());
  while (!token.empty() && token.front() == ' ') token.remove_prefix(1);
  while (!token.empty() && token.back() == ' ') token.remove_suffix(1);
  const std::string key = db::Sha256(token);
  const auto now = std::chrono::steady_clock::now();
  if (CacheEnabled()) {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = cache_.find(key);
    if (it != cache_.end()) {
      if (it->second.expires > now) return it->second.user;
      cache_.erase(it);
    }
  }
  AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
  ++lookups_;
  auto identity = db::AuthenticateUser(*conn, token);
  if (!identity.ok()) {
    if (identity.status().code() == StatusCode::kUnauthenticated &&
        db::AuthenticateDevice(*conn, token).ok()) {
      return Status(StatusCode::kPermissionDenied,
                    "a device token cannot read the query API; use a user token");
    }
    return identity.status();
  }
  QueryUser user;
  user.user_id = identity->user_id;
  user.name = identity->name;
  user.role = identity->role;
  user.studies.insert(identity->studies.begin(), identity->studies.end());
  if (CacheEnabled()) {
    std::lock_guard<std::mutex> lock(mu_);
    if (cache_.size() >= 10000) cache_.clear();  // bounded; refills on demand
    cache_[key] = Entry{user, now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(options_.ttl_s))};
  }
  return user;
}

void UserAuthenticator::Invalidate(std::int64_t user_id) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = cache_.begin(); it != cache_.end();) {
    it = it->second.user.user_id == user_id ? cache_.erase(it) : std::next(it);
  }
}

void UserAuthenticator::InvalidateAll() {
  std::lock_guard<std::mutex> lock(mu_);
  cache_.clear();
}

std::size_t UserAuthenticator::cache_size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return cache_.size();
}

void UserAuthenticator::Listen() {
  while (!stop_) {
    auto conn = db::Connection::Open(options_.conninfo);
    Status st = conn.ok() ? (*conn)->Exec("LISTEN " + std::string(db::kAuthChangedChannel))
                          : conn.status();
    if (!st.ok()) {
      services::LogWarn("auth cache listener cannot connect; token cache bypassed",
                        {{"error", st.ToString()}});
      for (int i = 0; i < 10 && !stop_; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      continue;
    }
    PGconn* pg = (*conn)->raw();
    // Anything cached before LISTEN took effect may predate a change: start empty.
    InvalidateAll();
    listening_ = true;
    while (!stop_) {
      pollfd pfd{PQsocket(pg), POLLIN, 0};
      const int ready = ::poll(&pfd, 1, 200);
      if (ready < 0) continue;
      if (ready > 0 && PQconsumeInput(pg) == 0) break;  // connection lost
      if (PQstatus(pg) != CONNECTION_OK) break;
      while (PGnotify* n = PQnotifies(pg)) {
        const std::int64_t id = std::strtoll(n->extra, nullptr, 10);
        PQfreemem(n);
        if (id > 0) {
          Invalidate(id);
        } else {
          InvalidateAll();
        }
      }
    }
    listening_ = false;
    InvalidateAll();
    if (!stop_) services::LogWarn("auth cache listener lost its connection; reconnecting");
  }
}

}  // namespace ambulo::gateway
