// Per-key token buckets (one key per device): `rate` tokens per second refill a bucket of
// `burst` tokens; each request takes one.
//
// Time is passed in by the caller (seconds on a monotonic clock), so the limiter is
// deterministic under test. Thread-safe.
#pragma once

#include <mutex>
#include <string>
#include <unordered_map>

namespace ambulo::gateway {

class RateLimiter {
 public:
  // rate <= 0 disables limiting. burst < 1 is raised to max(1, rate).
  RateLimiter(double rate_per_s, double burst);

  // Takes one token for `key` at time `now_s`; false when the bucket is empty.
  bool Allow(const std::string& key, double now_s);
  bool enabled() const { return rate_ > 0.0; }
  double rate() const { return rate_; }

 private:
  struct Bucket {
    double tokens = 0.0;
    double last_s = 0.0;
  };
  double rate_;
  double burst_;
  std::mutex mu_;
  std::unordered_map<std::string, Bucket> buckets_;
};

// Seconds on the steady clock (for RateLimiter::Allow).
double MonotonicSeconds();

}  // namespace ambulo::gateway
