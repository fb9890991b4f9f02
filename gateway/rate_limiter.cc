#include "gateway/rate_limiter.h"

#include <algorithm>
#include <chrono>

namespace ambulo::gateway {

RateLimiter::RateLimiter(double rate_per_s, double burst)
    : rate_(rate_per_s), burst_(burst >= 1.0 ? burst : std::max(1.0, rate_per_s)) {}

bool RateLimiter::Allow(const std::string& key, double now_s) {
  if (rate_ <= 0.0) return true;
  std::lock_guard<std::mutex> lock(mu_);
  auto [it, inserted] = buckets_.try_emplace(key);
  Bucket& b = it->second;
  if (inserted) {
    b.tokens = burst_;
  } else if (now_s > b.last_s) {
    b.tokens = std::min(burst_, b.tokens + (now_s - b.last_s) * rate_);
  }
  b.last_s = std::max(b.last_s, now_s);
  if (b.tokens < 1.0) return false;
  b.tokens -= 1.0;
  return true;
}

double MonotonicSeconds() {
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

}  // namespace ambulo::gateway
