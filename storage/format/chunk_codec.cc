// Chunk codec, version 1.
//
// Layout of an encoded chunk:
//   byte 0   codec version (kCodecV1 = 1)
//   byte 1   kind: 0 = empty payload (nothing follows), 1 = IMU columnar, 2 = protobuf
//   rest     one zstd frame (level 1, with content size and checksum) of the kind's body
//
// Kind 2 (Wi-Fi, audio, skeleton, hand, labels, and IMU blocks whose shape is inconsistent or
// that carry unknown fields): the body is the serialized ChunkPayload.
//
// Kind 1 (IMU): the body is columnar, all integers little-endian:
//   u8 flags (bit 0 has_mag, bit 1 has_quat), u32 frames n, u32 id length, id bytes,
//   one time column, then one column per float32 channel in CSV order.
//
// Time column (float64), first byte = mode:
//   0 none (n == 0)
//   1 affine:      f64 t0, f64 dt        t_i = t0 + double(i) * dt
//   2 index/rate:  i64 i0, f64 rate      t_i = double(i0 + i) / rate
//   3 index*dt:    i64 i0, f64 dt        t_i = double(i0 + i) * dt
//   5 offset/rate: f64 t0, f64 rate      t_i = t0 + double(i) / rate
//   6 decimal:     u8 d, then second differences of k_i; t_i = double(k_i) / 10^d
//   4 bit deltas:  second differences of b_i, the IEEE bit pattern of t_i
// Second differences of an int64 sequence v: u64 v0, u64 d1, u8 w, w byte planes of
// zigzag(d_i - d_{i-1}) for i >= 2, where d_i = v_i - v_{i-1} (mod 2^64).
// Modes 1-3 and 5 are used only when the formula reproduces every timestamp bit-exactly (a regular
// clock written by a program: t = i / rate, t = i * dt, or t0 + i * dt); jittered device
// clocks written with d decimals (ms or µs ticks) use mode 6; anything else falls back to mode 4,
// whose second differences of the bit patterns stay small while the exponent is constant.
//
// Float32 channel, first byte = mode:
//   1 quantized:   f64 step, i32 k0, u32 z, [u8 wz, wz byte planes of the z positions of -0.0
//                  (first the index, then the gaps)], u8 w, w byte planes of zigzag(k_i - k_{i-1})
//                  for i >= 1; v_i = float(double(k_i) * step), or -0.0 at the listed positions
//   2 xor:         u32 bits0, 4 byte planes of bits_i ^ bits_{i-1} for i >= 1
// A real 16-bit IMU reports integer counts times one LSB (e.g. 16 g / 32768), so every value of
// a channel is float(k * step). The encoder recovers step and k: a first estimate as the real
// GCD (Euclid with a tolerance) of the 16 smallest non-zero magnitudes and differences, refined
// from ever larger values whose count is unambiguous, k = round(v / step), then the exact step
// from the intersection of the intervals [lo/k, hi/k] of reals that round to each value (a float
// step first, then a double), and finally a bit-exact check of every value. Any failure (noise
// without quantization, NaN, infinities, huge k) selects xor mode, which is lossless for any bits.
//
// Byte planes: a column of n w-byte integers is stored as w runs of n bytes (byte 0 of every
// value, then byte 1, ...), so that the mostly-zero high bytes form long runs zstd removes.
// Widths are the smallest that hold the largest value of the column.
//
// Decoding checks every length against the remaining input, caps the decoded size at
// kMaxDecodedBytes and returns DATA_LOSS on any inconsistency; zstd's checksum catches
// corrupted bytes inside the frame.
#include "storage/format/chunk_codec.h"

#include <zstd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace ambulo::storage::format {
namespace {

using motion::Status;
using motion::StatusCode;
using motion::StatusOr;

constexpr std::uint8_t kCodecV1 = 1;
constexpr std::uint8_t kKindEmpty = 0;
constexpr std::uint8_t kKindImu = 1;
constexpr std::uint8_t kKindProto = 2;
constexpr int kZstdLevel = 1;  // level 3 gains < 1% on transformed columns, at 25% more time
constexpr std::size_t kMaxDecodedBytes = std::size_t{256} << 20;
// |k| bound of the quantized mode: products k * step are exact in double for float steps.
constexpr std::int64_t kMaxQuantized = std::int64_t{1} << 24;
constexpr double kMaxStep = 1e30;

enum TimeMode : std::uint8_t {
  kTimeNone = 0,
  kTimeAffine = 1,
  kTimeIndexRate = 2,
  kTimeIndexDt = 3,
  kTimeBits = 4,
  kTimeOffsetRate = 5,
  kTimeDecimal = 6,
};

constexpr double kPow10[] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
enum ChannelMode : std::uint8_t { kChanQuantized = 1, kChanXor = 2 };

Status Corrupt(const std::string& why) { return motion::DataLoss("chunk: " + why); }

// Round to nearest (ties to even, as nearbyint in the default mode) for |r| < 2^51, without a
// libm call so that hot loops vectorize.
inline double RoundNear(double r) {
  constexpr double kMagic = 0x1.8p52;
  return (r + kMagic) - kMagic;
}

std::uint32_t ZigZag32(std::int32_t v) {
  return (static_cast<std::uint32_t>(v) << 1) ^ static_cast<std::uint32_t>(v >> 31);
}
std::int32_t UnZigZag32(std::uint32_t z) {
  return static_cast<std::int32_t>((z >> 1) ^ (~(z & 1u) + 1u));
}
std::uint64_t ZigZag64(std::uint64_t v) {
  return (v << 1) ^ (0 - (v >> 63));
}
std::uint64_t UnZigZag64(std::uint64_t z) { return (z >> 1) ^ (0 - (z & 1u)); }

int BytesFor(std::uint64_t max) {
  int w = 0;
  while (max != 0) {
    ++w;
    max >>= 8;
  }
  return w;
}

// ---- byte sink / source ----

class Sink {
 public:
  explicit Sink(std::vector<std::uint8_t>* out) : out_(out) {}
  template <typename T>
  void Put(T v) {
    const std::size_t at = out_->size();
    out_->resize(at + sizeof(T));
    std::memcpy(out_->data() + at, &v, sizeof(T));
  }
  void Bytes(const void* p, std::size_t n) {
    const std::size_t at = out_->size();
    out_->resize(at + n);
    if (n != 0) std::memcpy(out_->data() + at, p, n);
  }
  // Appends `count` values of `w` bytes each as w byte planes.
  template <typename U>
  void Planes(const U* v, std::size_t count, int w) {
    const std::size_t at = out_->size();
    out_->resize(at + count * static_cast<std::size_t>(w));
    std::uint8_t* dst = out_->data() + at;
    for (int b = 0; b < w; ++b) {
      const int shift = 8 * b;
      for (std::size_t i = 0; i < count; ++i) dst[i] = static_cast<std::uint8_t>(v[i] >> shift);
      dst += count;
    }
  }

 private:
  std::vector<std::uint8_t>* out_;
};

class Source {
 public:
  Source(const std::uint8_t* p, std::size_t n) : p_(p), end_(p + n) {}
  bool ok() const { return ok_; }
  bool done() const { return p_ == end_; }
  template <typename T>
  T Get() {
    T v{};
    if (static_cast<std::size_t>(end_ - p_) < sizeof(T)) {
      ok_ = false;
      return v;
    }
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  const std::uint8_t* Take(std::size_t n) {
    if (static_cast<std::size_t>(end_ - p_) < n) {
      ok_ = false;
      return nullptr;
    }
    const std::uint8_t* r = p_;
    p_ += n;
    return r;
  }
  // Reads `count` w-byte plane values into v (zero when w == 0).
  template <typename U>
  bool Planes(U* v, std::size_t count, int w) {
    if (w < 0 || static_cast<std::size_t>(w) > sizeof(U)) return ok_ = false;
    if (count != 0 && static_cast<std::size_t>(w) > static_cast<std::size_t>(end_ - p_) / count) {
      return ok_ = false;
    }
    std::fill(v, v + count, U{0});
    for (int b = 0; b < w; ++b) {
      const std::uint8_t* src = Take(count);
      const int shift = 8 * b;
      for (std::size_t i = 0; i < count; ++i) v[i] |= static_cast<U>(static_cast<U>(src[i]) << shift);
    }
    return ok_;
  }

 private:
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  bool ok_ = true;
};

// ---- per-thread scratch and zstd contexts ----

struct Scratch {
  std::vector<float> col;
  std::vector<std::int32_t> k;
  std::vector<std::uint32_t> z32;
  std::vector<std::uint64_t> z64;
  std::vector<std::uint64_t> k64;
  std::vector<std::uint32_t> neg_zero;
  std::vector<std::uint8_t> body;
  std::unique_ptr<std::uint8_t[]> decoded;
  std::size_t decoded_capacity = 0;
  ZSTD_CCtx* cctx = nullptr;
  ZSTD_DCtx* dctx = nullptr;
  Scratch() {
    cctx = ZSTD_createCCtx();
    dctx = ZSTD_createDCtx();
    if (cctx != nullptr) {
      ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, kZstdLevel);
      ZSTD_CCtx_setParameter(cctx, ZSTD_c_checksumFlag, 1);
      ZSTD_CCtx_setParameter(cctx, ZSTD_c_contentSizeFlag, 1);
    }
  }
  ~Scratch() {
    ZSTD_freeCCtx(cctx);
    ZSTD_freeDCtx(dctx);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  std::uint8_t* Decoded(std::size_t n) {
    if (n > decoded_capacity) {
      decoded.reset(new std::uint8_t[n]);  // uninitialised on purpose: zstd overwrites it
      decoded_capacity = n;
    }
    return decoded.get();
  }
};

Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

// ---- timestamps ----

bool SameBits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

template <typename F>
bool Reproduces(const double* t, std::size_t n, F&& f) {
  for (std::size_t i = 0; i < n; ++i) {
    if (!SameBits(f(i), t[i])) return false;
  }
  return true;
}

// Second differences of a uint64 sequence (mod 2^64) as zigzag byte planes from index 2.
void PutSecondDifferences(const std::uint64_t* v, std::size_t n, Scratch& s, Sink& out) {
  out.Put(v[0]);
  if (n == 1) return;
  std::uint64_t prev = v[1];
  std::uint64_t prev_d = prev - v[0];
  out.Put(prev_d);
  const std::size_t m = n - 2;
  s.z64.resize(m);
  std::uint64_t max = 0;
  for (std::size_t i = 2; i < n; ++i) {
    const std::uint64_t d = v[i] - prev;
    const std::uint64_t z = ZigZag64(d - prev_d);
    s.z64[i - 2] = z;
    max |= z;
    prev = v[i];
    prev_d = d;
  }
  const int w = BytesFor(max);
  out.Put(static_cast<std::uint8_t>(w));
  out.Planes(s.z64.data(), m, w);
}

// Inverse of PutSecondDifferences; n >= 1.
bool GetSecondDifferences(Source& in, std::size_t n, Scratch& s, std::uint64_t* v, std::string* describe) {
  std::uint64_t b = in.Get<std::uint64_t>();
  if (!in.ok()) return false;
  v[0] = b;
  if (n == 1) return true;
  std::uint64_t d = in.Get<std::uint64_t>();
  const auto w = in.Get<std::uint8_t>();
  if (!in.ok()) return false;
  if (describe != nullptr) *describe += "(w=" + std::to_string(w) + ")";
  b += d;
  v[1] = b;
  const std::size_t m = n - 2;
  s.z64.resize(m);
  if (!in.Planes(s.z64.data(), m, w)) return false;
  for (std::size_t i = 0; i < m; ++i) {
    d += UnZigZag64(s.z64[i]);
    b += d;
    v[i + 2] = b;
  }
  return true;
}

void EncodeTime(const double* t, std::size_t n, Scratch& s, Sink& out) {
  if (n == 0) {
    out.Put<std::uint8_t>(kTimeNone);
    return;
  }
  const double t0 = t[0];
  const double last = t[n - 1];
  if (n >= 2 && std::isfinite(t0) && std::isfinite(last) && last > t0) {
    const double span = last - t0;
    const double dt_est = span / static_cast<double>(n - 1);
    // t0 + i * dt for dt within a few ulps of the estimate.
    double dt = dt_est;
    for (int j = 0; j < 2; ++j) dt = std::nextafter(dt, 0.0);
    for (int j = 0; j < 5; ++j, dt = std::nextafter(dt, std::numeric_limits<double>::infinity())) {
      const double d = dt;
      if (Reproduces(t, n, [&](std::size_t i) { return t0 + static_cast<double>(i) * d; })) {
        out.Put<std::uint8_t>(kTimeAffine);
        out.Put(t0);
        out.Put(d);
        return;
      }
    }
    // (i0 + i) / rate, (i0 + i) * dt and t0 + i / rate with a round rate (a program's clock).
    const double rate_est = static_cast<double>(n - 1) / span;
    const double rate = std::nearbyint(rate_est);
    if (rate >= 1 && std::abs(rate - rate_est) < 1e-6 * rate && std::abs(t0 * rate) < 9e15) {
      if (Reproduces(t, n, [&](std::size_t i) { return t0 + static_cast<double>(i) / rate; })) {
        out.Put<std::uint8_t>(kTimeOffsetRate);
        out.Put(t0);
        out.Put(rate);
        return;
      }
      const double i0d = std::nearbyint(t0 * rate);
      const auto i0 = static_cast<std::int64_t>(i0d);
      if (Reproduces(t, n, [&](std::size_t i) { return static_cast<double>(i0 + static_cast<std::int64_t>(i)) / rate; })) {
        out.Put<std::uint8_t>(kTimeIndexRate);
        out.Put(i0);
        out.Put(rate);
        return;
      }
      const double dt1 = 1.0 / rate;
      if (Reproduces(t, n, [&](std::size_t i) { return static_cast<double>(i0 + static_cast<std::int64_t>(i)) * dt1; })) {
        out.Put<std::uint8_t>(kTimeIndexDt);
        out.Put(i0);
        out.Put(dt1);
        return;
      }
    }
  }
  // Decimal clocks: t_i = double(k_i) / 10^d, what a CSV written with d decimals parses to
  // (device timestamps in ms or µs, possibly jittered).
  s.k64.resize(n);
  for (int d = 0; d < 10 && std::isfinite(t0) && std::isfinite(last); ++d) {
    const double scale = kPow10[d];
    if (std::abs(t0) * scale > 0x1p50 || std::abs(last) * scale > 0x1p50) break;
    bool ok = true;
    for (std::size_t i = 0; i < n && ok; ++i) {
      const double r = t[i] * scale;
      ok = std::abs(r) <= 0x1p50;  // also false for NaN
      if (!ok) break;
      const double k = RoundNear(r);
      ok = SameBits(k / scale, t[i]);
      s.k64[i] = static_cast<std::uint64_t>(static_cast<std::int64_t>(k));
    }
    if (!ok) continue;
    out.Put<std::uint8_t>(kTimeDecimal);
    out.Put(static_cast<std::uint8_t>(d));
    PutSecondDifferences(s.k64.data(), n, s, out);
    return;
  }
  out.Put<std::uint8_t>(kTimeBits);
  for (std::size_t i = 0; i < n; ++i) s.k64[i] = std::bit_cast<std::uint64_t>(t[i]);
  PutSecondDifferences(s.k64.data(), n, s, out);
}

bool DecodeTime(Source& in, std::size_t n, Scratch& s, double* t, std::string* describe) {
  const auto mode = in.Get<std::uint8_t>();
  if (!in.ok()) return false;
  if (describe != nullptr) {
    static constexpr const char* kNames[] = {"none", "affine", "index_rate", "index_dt", "bits",
                                             "offset_rate", "decimal"};
    *describe += std::string(" t=") + (mode <= kTimeDecimal ? kNames[mode] : "?");
  }
  switch (mode) {
    case kTimeNone:
      return n == 0;
    case kTimeAffine: {
      const auto t0 = in.Get<double>();
      const auto dt = in.Get<double>();
      if (!in.ok()) return false;
      for (std::size_t i = 0; i < n; ++i) t[i] = t0 + static_cast<double>(i) * dt;
      return n > 0;
    }
    case kTimeOffsetRate: {
      const auto t0 = in.Get<double>();
      const auto rate = in.Get<double>();
      if (!in.ok()) return false;
      for (std::size_t i = 0; i < n; ++i) t[i] = t0 + static_cast<double>(i) / rate;
      return n > 0;
    }
    case kTimeIndexRate:
    case kTimeIndexDt: {
      const auto i0 = in.Get<std::int64_t>();
      const auto f = in.Get<double>();
      if (!in.ok() || n == 0) return false;
      if (i0 < -(std::int64_t{1} << 60) || i0 > (std::int64_t{1} << 60)) return false;
      if (mode == kTimeIndexRate) {
        for (std::size_t i = 0; i < n; ++i) t[i] = static_cast<double>(i0 + static_cast<std::int64_t>(i)) / f;
      } else {
        for (std::size_t i = 0; i < n; ++i) t[i] = static_cast<double>(i0 + static_cast<std::int64_t>(i)) * f;
      }
      return true;
    }
    case kTimeBits: {
      if (n == 0) return false;
      s.k64.resize(n);
      if (!GetSecondDifferences(in, n, s, s.k64.data(), describe)) return false;
      for (std::size_t i = 0; i < n; ++i) t[i] = std::bit_cast<double>(s.k64[i]);
      return true;
    }
    case kTimeDecimal: {
      const auto d = in.Get<std::uint8_t>();
      if (!in.ok() || n == 0 || d > 9) return false;
      s.k64.resize(n);
      if (!GetSecondDifferences(in, n, s, s.k64.data(), describe)) return false;
      const double scale = kPow10[d];
      for (std::size_t i = 0; i < n; ++i) {
        t[i] = static_cast<double>(static_cast<std::int64_t>(s.k64[i])) / scale;
      }
      return true;
    }
    default:
      return false;
  }
}

// ---- float channels ----

bool Verify(const float* x, const std::int32_t* k, std::size_t n, double step) {
  // Blocks of branch-free work; a wrong candidate usually fails in the first block.
  constexpr std::size_t kBlock = 256;
  for (std::size_t start = 0; start < n; start += kBlock) {
    const std::size_t end = std::min(n, start + kBlock);
    std::uint32_t diff = 0;
    for (std::size_t i = start; i < end; ++i) {
      const float v = static_cast<float>(static_cast<double>(k[i]) * step);
      diff |= std::bit_cast<std::uint32_t>(v) ^ std::bit_cast<std::uint32_t>(x[i]);
    }
    if (diff != 0) return false;
  }
  return true;
}

// Intersects the step intervals implied by values x[i] = round_to_float(k[i] * step) over the
// indices i = first, first + stride, ... plus `extra`. Returns false when empty.
bool StepInterval(const float* x, const std::int32_t* k, std::size_t n, std::size_t stride,
                  std::size_t extra, double* lo, double* hi) {
  double l = 0;
  double h = std::numeric_limits<double>::infinity();
  auto add = [&](std::size_t i) {
    if (k[i] == 0) return;
    const float a = std::abs(x[i]);
    const double K = std::abs(static_cast<double>(k[i]));
    const double below = a - std::nextafter(a, 0.0f);
    const double above = static_cast<double>(std::nextafter(a, std::numeric_limits<float>::infinity())) - a;
    l = std::max(l, (static_cast<double>(a) - below / 2) / K);
    h = std::min(h, (static_cast<double>(a) + above / 2) / K);
  };
  for (std::size_t i = 0; i < n; i += stride) add(i);
  add(extra);
  *lo = l;
  *hi = h;
  return l <= h && l > 0 && std::isfinite(h);
}

// Tries the candidate steps in [lo, hi]: a few float values first, then the midpoint.
bool PickStep(const float* x, const std::int32_t* k, std::size_t n, double lo, double hi, double* step) {
  float f = static_cast<float>(lo);
  if (static_cast<double>(f) < lo) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  for (int j = 0; j < 4 && static_cast<double>(f) <= hi; ++j) {
    if (Verify(x, k, n, f)) {
      *step = f;
      return true;
    }
    f = std::nextafter(f, std::numeric_limits<float>::infinity());
  }
  const double mid = lo + (hi - lo) / 2;
  if (Verify(x, k, n, mid)) {
    *step = mid;
    return true;
  }
  return false;
}

// Keeps the `kKeep` smallest values offered (unordered), for the step estimate.
class Smallest {
 public:
  static constexpr int kKeep = 16;
  void Offer(double v) {
    if (size_ < kKeep) {
      v_[size_++] = v;
      if (size_ == kKeep) Rescan();
    } else if (v < v_[max_i_]) {
      v_[max_i_] = v;
      Rescan();
    }
  }
  int size() const { return size_; }
  double operator[](int i) const { return v_[i]; }

 private:
  void Rescan() {
    max_i_ = 0;
    for (int i = 1; i < size_; ++i) {
      if (v_[i] > v_[max_i_]) max_i_ = i;
    }
  }
  double v_[kKeep] = {};
  int size_ = 0;
  int max_i_ = 0;
};

// Greatest common divisor of two positive reals up to `tol` (nearest-remainder Euclid).
double RealGcd(double a, double b, double tol) {
  if (a < b) std::swap(a, b);
  for (int iter = 0; iter < 64 && b > tol; ++iter) {
    const double r = std::abs(a - b * std::nearbyint(a / b));
    a = b;
    b = r;
  }
  return a;
}

// Step estimate -> exact k: refine the step from the largest magnitude (or the range, for
// channels far from zero) whose count is still unambiguous at each precision, then round every
// value. `spread` is max - min.
bool Integers(const float* x, std::size_t n, double s, double max_abs, double spread, std::int32_t* k,
              std::size_t* imax) {
  // One pass for the candidates of every precision level (thresholds from the first estimate).
  constexpr double kReach[] = {256.0, 65536.0};
  double best[2] = {0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    const double a = std::abs(static_cast<double>(x[i]));
    for (int r = 0; r < 2; ++r) {
      if (a <= kReach[r] * s && a > best[r]) best[r] = a;
    }
  }
  for (int r = 0; r < 2; ++r) {
    if (spread <= kReach[r] * s && spread > best[r]) best[r] = spread;
  }
  for (const double b : {best[0], best[1], max_abs}) {
    if (b == 0) continue;
    const double q = std::nearbyint(b / s);
    if (q < 1 || std::abs(b / s - q) > 0.05) return false;
    s = b / q;
    if (b == max_abs) break;
  }
  const double inv = 1.0 / s;
  if (max_abs * inv > static_cast<double>(kMaxQuantized)) return false;
  double worst = 0;
  std::size_t at = 0;
  std::int32_t kbig = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = static_cast<double>(x[i]) * inv;
    const double q = RoundNear(r);
    worst = std::max(worst, std::abs(r - q));
    k[i] = static_cast<std::int32_t>(q);
    if (std::abs(k[i]) > kbig) {
      kbig = std::abs(k[i]);
      at = i;
    }
  }
  *imax = at;
  return worst <= 0.02;
}

// Step estimate from a few small magnitudes or differences: their real GCD, refined as
// sum(v) / sum(round(v / g)) in ascending order (Euclid multiplies the rounding errors).
double EstimateStep(const Smallest& small, double tol) {
  if (small.size() == 0) return 0;
  double g = small[0];
  for (int i = 1; i < small.size(); ++i) g = RealGcd(g, small[i], tol);
  if (!(g > tol)) return 0;
  std::array<double, Smallest::kKeep> sorted{};
  for (int i = 0; i < small.size(); ++i) sorted[static_cast<std::size_t>(i)] = small[i];
  std::sort(sorted.begin(), sorted.begin() + small.size());
  double sum_v = 0, sum_q = 0;
  for (int i = 0; i < small.size(); ++i) {
    const double v = sorted[static_cast<std::size_t>(i)];
    const double q = std::nearbyint(v / g);
    if (q < 1 || std::abs(v / g - q) > 0.2) continue;
    sum_v += v;
    sum_q += q;
    g = sum_v / sum_q;
  }
  return g;
}

// Detects integer quantization: x[i] == float(double(k[i]) * step) for all i.
bool Quantize(const float* x, std::size_t n, std::int32_t* k, double* step) {
  if (n == 0) return false;
  Smallest magnitudes, differences;
  double max_abs = 0, xmin = x[0], xmax = x[0];
  std::uint32_t bad = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t bits = std::bit_cast<std::uint32_t>(x[i]);
    // Non-finite values (exponent all ones) cannot be reproduced by k * step.
    bad |= static_cast<std::uint32_t>((bits & 0x7f800000u) == 0x7f800000u);
    const double a = std::abs(static_cast<double>(x[i]));
    max_abs = std::max(max_abs, a);
    xmin = std::min(xmin, static_cast<double>(x[i]));
    xmax = std::max(xmax, static_cast<double>(x[i]));
    if (a != 0) magnitudes.Offer(a);
    if (i > 0) {
      const double d = std::abs(static_cast<double>(x[i]) - static_cast<double>(x[i - 1]));
      if (d != 0) differences.Offer(d);
    }
  }
  if (bad != 0) return false;
  if (max_abs == 0) {  // all +0.0
    std::fill(k, k + n, 0);
    *step = 1.0;
    return true;
  }
  // Rounding errors of the kept magnitudes and differences are below max_abs * 2^-23.
  const double tol = max_abs * 0x1p-17;
  Smallest both = magnitudes;
  for (int i = 0; i < differences.size(); ++i) both.Offer(differences[i]);
  // Small magnitudes carry the smallest errors; differences help channels that never cross 0.
  for (const Smallest* small : {&magnitudes, &both}) {
    const double g = EstimateStep(*small, tol);
    std::size_t imax = 0;
    if (!(g > tol) || !Integers(x, n, g, max_abs, xmax - xmin, k, &imax)) continue;
    double lo, hi;
    const std::size_t stride = std::max<std::size_t>(1, n / 512);
    if (StepInterval(x, k, n, stride, imax, &lo, &hi) && PickStep(x, k, n, lo, hi, step) && *step <= kMaxStep) {
      return true;
    }
    if (stride > 1 && StepInterval(x, k, n, 1, imax, &lo, &hi) && PickStep(x, k, n, lo, hi, step) &&
        *step <= kMaxStep) {
      return true;
    }
  }
  return false;
}

void EncodeChannel(const float* values, std::size_t stride, std::size_t n, Scratch& s, Sink& out) {
  // -0.0 (e.g. from round(v / lsb) * lsb of a small negative v) is quantized as k = 0 and
  // restored from a list of positions.
  s.col.resize(n);
  s.neg_zero.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const float v = values[i * stride];
    if (std::bit_cast<std::uint32_t>(v) == 0x80000000u) {
      s.neg_zero.push_back(static_cast<std::uint32_t>(i));
      s.col[i] = 0.0f;
    } else {
      s.col[i] = v;
    }
  }
  const float* x = s.col.data();
  const std::size_t m = n - 1;  // n >= 1 here
  s.z32.resize(std::max(m, s.neg_zero.size()));
  s.k.resize(n);
  double step = 0;
  if (Quantize(x, n, s.k.data(), &step)) {
    out.Put<std::uint8_t>(kChanQuantized);
    out.Put(step);
    out.Put(s.k[0]);
    const std::size_t nz = s.neg_zero.size();
    out.Put(static_cast<std::uint32_t>(nz));
    if (nz > 0) {
      std::uint32_t prev_idx = 0, max_gap = 0;
      for (std::size_t j = 0; j < nz; ++j) {
        s.z32[j] = s.neg_zero[j] - prev_idx;  // first: the index itself; then gaps >= 1
        prev_idx = s.neg_zero[j];
        max_gap |= s.z32[j];
      }
      const int wz = BytesFor(max_gap);
      out.Put(static_cast<std::uint8_t>(wz));
      out.Planes(s.z32.data(), nz, wz);
    }
    std::uint32_t max = 0;
    for (std::size_t i = 1; i < n; ++i) {
      const std::uint32_t z = ZigZag32(s.k[i] - s.k[i - 1]);
      s.z32[i - 1] = z;
      max |= z;
    }
    const int w = BytesFor(max);
    out.Put(static_cast<std::uint8_t>(w));
    out.Planes(s.z32.data(), m, w);
    return;
  }
  out.Put<std::uint8_t>(kChanXor);
  std::uint32_t prev = std::bit_cast<std::uint32_t>(values[0]);
  out.Put(prev);
  for (std::size_t i = 1; i < n; ++i) {
    const std::uint32_t b = std::bit_cast<std::uint32_t>(values[i * stride]);
    s.z32[i - 1] = b ^ prev;
    prev = b;
  }
  out.Planes(s.z32.data(), m, 4);
}

bool DecodeChannel(Source& in, std::size_t n, std::size_t stride, Scratch& s, float* values,
                   std::string* describe) {
  const auto mode = in.Get<std::uint8_t>();
  if (!in.ok()) return false;
  const std::size_t m = n - 1;
  s.z32.resize(m);
  if (mode == kChanQuantized) {
    const auto step = in.Get<double>();
    const auto k0 = in.Get<std::int32_t>();
    const auto nz = in.Get<std::uint32_t>();
    if (!in.ok() || !(step > 0 && step <= kMaxStep) || nz > n) return false;
    s.neg_zero.resize(nz);
    if (nz > 0) {
      const auto wz = in.Get<std::uint8_t>();
      if (!in.ok() || !in.Planes(s.neg_zero.data(), nz, wz)) return false;
    }
    const auto w = in.Get<std::uint8_t>();
    if (!in.ok()) return false;
    if (describe != nullptr) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "=quantized(step=%.9g,w=%d,negzero=%u)", step, w, nz);
      *describe += buf;
    }
    if (k0 > kMaxQuantized || k0 < -kMaxQuantized) return false;
    if (!in.Planes(s.z32.data(), m, w)) return false;
    std::int64_t k = k0;
    std::int64_t kmin = k0, kmax = k0;
    values[0] = static_cast<float>(static_cast<double>(k) * step);
    for (std::size_t i = 1; i < n; ++i) {
      k += UnZigZag32(s.z32[i - 1]);
      kmin = std::min(kmin, k);
      kmax = std::max(kmax, k);
      // Clamped so that a corrupt chunk cannot overflow the float conversion; flagged below.
      const double kc = static_cast<double>(std::clamp(k, -kMaxQuantized, kMaxQuantized));
      values[i * stride] = static_cast<float>(kc * step);
    }
    if (kmin < -kMaxQuantized || kmax > kMaxQuantized) return false;
    std::uint64_t idx = 0;
    for (std::size_t j = 0; j < nz; ++j) {
      if (j > 0 && s.neg_zero[j] == 0) return false;  // positions strictly increase
      idx += s.neg_zero[j];
      if (idx >= n || std::bit_cast<std::uint32_t>(values[idx * stride]) != 0) return false;
      values[idx * stride] = -0.0f;
    }
    return true;
  }
  if (mode == kChanXor) {
    std::uint32_t b = in.Get<std::uint32_t>();
    if (!in.ok() || !in.Planes(s.z32.data(), m, 4)) return false;
    if (describe != nullptr) *describe += "=xor";
    values[0] = std::bit_cast<float>(b);
    for (std::size_t i = 1; i < n; ++i) {
      b ^= s.z32[i - 1];
      values[i * stride] = std::bit_cast<float>(b);
    }
    return true;
  }
  return false;
}

// ---- zstd framing ----

StatusOr<std::string> Compress(std::uint8_t kind, const void* body, std::size_t size, Scratch& s) {
  if (s.cctx == nullptr) return motion::Internal("chunk: cannot create a zstd context");
  std::string out;
  out.resize(2 + ZSTD_compressBound(size));
  out[0] = static_cast<char>(kCodecV1);
  out[1] = static_cast<char>(kind);
  const std::size_t r = ZSTD_compress2(s.cctx, out.data() + 2, out.size() - 2, body, size);
  if (ZSTD_isError(r)) return motion::Internal(std::string("chunk: zstd: ") + ZSTD_getErrorName(r));
  out.resize(2 + r);
  return out;
}

struct Span {
  const std::uint8_t* data;
  std::size_t size;
};

StatusOr<Span> Decompress(std::string_view frame, Scratch& s) {
  const unsigned long long size = ZSTD_getFrameContentSize(frame.data(), frame.size());
  if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN) {
    return Corrupt("not a zstd frame with a content size");
  }
  if (size > kMaxDecodedBytes) return Corrupt("decoded size " + std::to_string(size) + " over the limit");
  if (s.dctx == nullptr) return motion::Internal("chunk: cannot create a zstd context");
  std::uint8_t* buf = s.Decoded(std::max<std::size_t>(1, static_cast<std::size_t>(size)));
  const std::size_t r = ZSTD_decompressDCtx(s.dctx, buf, static_cast<std::size_t>(size), frame.data(), frame.size());
  if (ZSTD_isError(r)) return Corrupt(std::string("zstd: ") + ZSTD_getErrorName(r));
  if (r != size) return Corrupt("zstd frame shorter than its content size");
  return Span{buf, r};
}

bool ImuShapeOk(const ambulo::v1::ImuBlock& b) {
  const std::size_t nc = 6 + (b.has_mag() ? 3 : 0) + (b.has_quat() ? 4 : 0);
  const std::size_t n = static_cast<std::size_t>(b.t_size());
  return static_cast<std::size_t>(b.values_size()) == n * nc && n * (8 + 4 * nc) <= kMaxDecodedBytes &&
         b.sensor_id().size() <= (1u << 20);
}

StatusOr<std::string> EncodeImu(const ambulo::v1::ImuBlock& b, Scratch& s) {
  const std::size_t nc = 6 + (b.has_mag() ? 3 : 0) + (b.has_quat() ? 4 : 0);
  const std::size_t n = static_cast<std::size_t>(b.t_size());
  s.body.clear();
  s.body.reserve(64 + b.sensor_id().size() + n * (8 + 4 * nc) / 2);
  Sink out(&s.body);
  out.Put(static_cast<std::uint8_t>((b.has_mag() ? 1 : 0) | (b.has_quat() ? 2 : 0)));
  out.Put(static_cast<std::uint32_t>(n));
  out.Put(static_cast<std::uint32_t>(b.sensor_id().size()));
  out.Bytes(b.sensor_id().data(), b.sensor_id().size());
  EncodeTime(b.t().data(), n, s, out);
  if (n > 0) {
    for (std::size_t c = 0; c < nc; ++c) EncodeChannel(b.values().data() + c, nc, n, s, out);
  }
  return Compress(kKindImu, s.body.data(), s.body.size(), s);
}

StatusOr<ambulo::v1::ChunkPayload> DecodeImu(Source in, Scratch& s, std::string* describe) {
  const auto flags = in.Get<std::uint8_t>();
  const auto n32 = in.Get<std::uint32_t>();
  const auto id_len = in.Get<std::uint32_t>();
  const std::uint8_t* id = in.Take(id_len);
  if (!in.ok()) return Corrupt("truncated IMU header");
  if (flags > 3) return Corrupt("bad IMU flags");
  const bool has_mag = (flags & 1) != 0;
  const bool has_quat = (flags & 2) != 0;
  const std::size_t nc = 6 + (has_mag ? 3 : 0) + (has_quat ? 4 : 0);
  const std::size_t n = n32;
  if (n * (8 + 4 * nc) > kMaxDecodedBytes) return Corrupt("too many frames");
  ambulo::v1::ChunkPayload payload;
  auto* imu = payload.mutable_imu();
  imu->set_sensor_id(reinterpret_cast<const char*>(id), id_len);
  imu->set_has_mag(has_mag);
  imu->set_has_quat(has_quat);
  imu->mutable_t()->Resize(static_cast<int>(n), 0.0);
  if (describe != nullptr) *describe += " frames=" + std::to_string(n);
  if (!DecodeTime(in, n, s, imu->mutable_t()->mutable_data(), describe)) return Corrupt("bad time column");
  if (n > 0) {
    imu->mutable_values()->Resize(static_cast<int>(n * nc), 0.0f);
    float* values = imu->mutable_values()->mutable_data();
    for (std::size_t c = 0; c < nc; ++c) {
      if (describe != nullptr) *describe += " c" + std::to_string(c);
      if (!DecodeChannel(in, n, nc, s, values + c, describe)) return Corrupt("bad channel " + std::to_string(c));
    }
  }
  if (!in.done()) return Corrupt("trailing bytes after the IMU columns");
  return payload;
}

}  // namespace

StatusOr<std::string> EncodeChunk(const ambulo::v1::ChunkPayload& payload) {
  Scratch& s = ThreadScratch();
  if (payload.data_case() == ambulo::v1::ChunkPayload::DATA_NOT_SET &&
      payload.GetReflection()->GetUnknownFields(payload).empty()) {
    return std::string{static_cast<char>(kCodecV1), static_cast<char>(kKindEmpty)};
  }
  // Columnar only when nothing would be lost: unknown fields (from a newer schema) go verbatim.
  if (payload.has_imu() && ImuShapeOk(payload.imu()) &&
      payload.GetReflection()->GetUnknownFields(payload).empty() &&
      payload.imu().GetReflection()->GetUnknownFields(payload.imu()).empty()) {
    return EncodeImu(payload.imu(), s);
  }
  const std::size_t size = payload.ByteSizeLong();
  if (size > kMaxDecodedBytes) {
    return Status(StatusCode::kResourceExhausted,
                  "chunk: payload of " + std::to_string(size) + " bytes is over the " +
                      std::to_string(kMaxDecodedBytes) + "-byte limit");
  }
  s.body.resize(size);
  if (!payload.SerializeWithCachedSizesToArray(s.body.data()) && size != 0) {
    return motion::Internal("chunk: protobuf serialization failed");
  }
  return Compress(kKindProto, s.body.data(), size, s);
}

namespace {

StatusOr<ambulo::v1::ChunkPayload> Decode(std::string_view encoded, std::string* describe) {
  if (encoded.size() < 2) return Corrupt("shorter than its 2-byte header");
  const auto version = static_cast<std::uint8_t>(encoded[0]);
  const auto kind = static_cast<std::uint8_t>(encoded[1]);
  if (version != kCodecV1) return Corrupt("unknown codec version " + std::to_string(version));
  Scratch& s = ThreadScratch();
  switch (kind) {
    case kKindEmpty:
      if (encoded.size() != 2) return Corrupt("bytes after an empty payload");
      if (describe != nullptr) *describe = "v1 empty";
      return ambulo::v1::ChunkPayload{};
    case kKindImu: {
      AMBULO_ASSIGN_OR_RETURN(const Span body, Decompress(encoded.substr(2), s));
      if (describe != nullptr) *describe = "v1 imu";
      return DecodeImu(Source(body.data, body.size), s, describe);
    }
    case kKindProto: {
      AMBULO_ASSIGN_OR_RETURN(const Span body, Decompress(encoded.substr(2), s));
      ambulo::v1::ChunkPayload payload;
      if (body.size > static_cast<std::size_t>(std::numeric_limits<int>::max()) ||
          !payload.ParseFromArray(body.data, static_cast<int>(body.size))) {
        return Corrupt("bad protobuf payload");
      }
      if (describe != nullptr) *describe = "v1 proto";
      return payload;
    }
    default:
      return Corrupt("unknown payload kind " + std::to_string(kind));
  }
}

}  // namespace

StatusOr<ambulo::v1::ChunkPayload> DecodeChunk(std::string_view encoded) { return Decode(encoded, nullptr); }

StatusOr<std::string> DescribeChunk(std::string_view encoded) {
  std::string describe;
  AMBULO_RETURN_IF_ERROR(Decode(encoded, &describe).status());
  return describe;
}

}  // namespace ambulo::storage::format
