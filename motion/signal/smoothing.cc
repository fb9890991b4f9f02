#include "motion/signal/smoothing.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace ambulo::motion::signal {
namespace {

double Tricube(double u) {
  const double a = 1.0 - u * u * u;
  return a <= 0.0 ? 0.0 : a * a * a;
}

// Weighted degree-1 fit over [lo, hi] evaluated at t[i]; falls back to the weighted mean when
// the abscissae are degenerate.
double LocalLinear(std::span<const double> t, std::span<const double> y, std::size_t i,
                   std::size_t lo, std::size_t hi, double h) {
  double s = 0, sx = 0, sxx = 0, sy = 0, sxy = 0;
  for (std::size_t j = lo; j <= hi; ++j) {
    const double x = t[j] - t[i];
    const double w = h > 0 ? Tricube(std::abs(x) / h) : 1.0;
    s += w;
    sx += w * x;
    sxx += w * x * x;
    sy += w * y[j];
    sxy += w * x * y[j];
  }
  if (s <= 0) return y[i];
  const double det = s * sxx - sx * sx;
  if (std::abs(det) <= 1e-12 * s * std::max(sxx, 1e-300)) return sy / s;
  return (sy * sxx - sx * sxy) / det;
}

struct Biquad {
  double b0, b1, b2, a1, a2;
};

std::vector<Biquad> DesignButterworth(double rate_hz, double cutoff_hz, int order) {
  const double k = std::tan(std::numbers::pi * cutoff_hz / rate_hz);
  std::vector<Biquad> sections;
  for (int s = 0; s < order / 2; ++s) {
    const double q = 1.0 / (2.0 * std::sin((2.0 * s + 1.0) * std::numbers::pi / (2.0 * order)));
    const double norm = 1.0 / (1.0 + k / q + k * k);
    Biquad b{};
    b.b0 = k * k * norm;
    b.b1 = 2.0 * b.b0;
    b.b2 = b.b0;
    b.a1 = 2.0 * (k * k - 1.0) * norm;
    b.a2 = (1.0 - k / q + k * k) * norm;
    sections.push_back(b);
  }
  if (order % 2 == 1) {
    const double norm = 1.0 / (1.0 + k);
    sections.push_back({k * norm, k * norm, 0.0, (k - 1.0) * norm, 0.0});
  }
  return sections;
}

// Runs the cascade in place, each section started at its steady state for x[0].
void RunCascade(const std::vector<Biquad>& sections, std::vector<double>& x) {
  if (x.empty()) return;
  for (const Biquad& s : sections) {
    const double c = x[0];  // DC gain is 1, so the steady state output equals the input
    double z2 = (s.b2 - s.a2) * c;
    double z1 = (s.b1 - s.a1) * c + z2;
    for (double& v : x) {
      const double in = v;
      const double out = s.b0 * in + z1;
      z1 = s.b1 * in - s.a1 * out + z2;
      z2 = s.b2 * in - s.a2 * out;
      v = out;
    }
  }
}

}  // namespace

std::string_view SmoothingMethodName(SmoothingMethod m) {
  switch (m) {
    case SmoothingMethod::kNone: return "none";
    case SmoothingMethod::kLowessThesis: return "lowess-thesis";
    case SmoothingMethod::kLowess: return "lowess";
    case SmoothingMethod::kSavitzkyGolay: return "savgol";
    case SmoothingMethod::kButterworth: return "butterworth";
    case SmoothingMethod::kHolt: return "holt";
  }
  return "?";
}

StatusOr<SmoothingMethod> ParseSmoothingMethod(std::string_view name) {
  for (SmoothingMethod m : {SmoothingMethod::kNone, SmoothingMethod::kLowessThesis,
                            SmoothingMethod::kLowess, SmoothingMethod::kSavitzkyGolay,
                            SmoothingMethod::kButterworth, SmoothingMethod::kHolt}) {
    if (SmoothingMethodName(m) == name) return m;
  }
  return InvalidArgument("unknown smoothing method '" + std::string(name) +
                         "' (expected none, lowess-thesis, lowess, savgol, butterworth, holt)");
}

Status ValidateSmoothingParams(const SmoothingParams& p) {
  switch (p.method) {
    case SmoothingMethod::kNone: return Status::Ok();
    case SmoothingMethod::kLowessThesis:
      if (!(p.lowess_fraction > 0 && p.lowess_fraction <= 1))
        return InvalidArgument("lowess fraction must be in (0, 1]");
      return Status::Ok();
    case SmoothingMethod::kLowess:
      if (!(p.span_s > 0 && std::isfinite(p.span_s))) return InvalidArgument("span_s must be > 0");
      return Status::Ok();
    case SmoothingMethod::kSavitzkyGolay:
      if (!(p.span_s > 0 && std::isfinite(p.span_s))) return InvalidArgument("span_s must be > 0");
      if (p.savgol_order < 0 || p.savgol_order > 10)
        return InvalidArgument("savgol order must be in [0, 10]");
      return Status::Ok();
    case SmoothingMethod::kButterworth:
      if (!(p.cutoff_hz > 0 && std::isfinite(p.cutoff_hz)))
        return InvalidArgument("cutoff_hz must be > 0");
      if (p.butter_order < 1 || p.butter_order > 8)
        return InvalidArgument("butterworth order must be in [1, 8]");
      return Status::Ok();
    case SmoothingMethod::kHolt:
      if (!(p.holt_alpha > 0 && p.holt_alpha <= 1)) return InvalidArgument("holt alpha must be in (0, 1]");
      if (!(p.holt_beta >= 0 && p.holt_beta <= 1)) return InvalidArgument("holt beta must be in [0, 1]");
      return Status::Ok();
  }
  return InvalidArgument("unknown smoothing method");
}

StatusOr<std::vector<double>> Smooth(std::span<const double> t, std::span<const double> y,
                                     const SmoothingParams& p) {
  if (t.size() != y.size()) return InvalidArgument("smoothing: t and y differ in length");
  AMBULO_RETURN_IF_ERROR(ValidateSmoothingParams(p));
  const std::size_t n = y.size();
  if (n < 3 || p.method == SmoothingMethod::kNone) return std::vector<double>(y.begin(), y.end());
  const double dt = MedianInterval(t);
  if (!(dt > 0)) return InvalidArgument("smoothing: timestamps do not advance");
  switch (p.method) {
    case SmoothingMethod::kLowessThesis: return LowessFraction(t, y, p.lowess_fraction);
    case SmoothingMethod::kLowess: return LowessSpan(t, y, p.span_s);
    case SmoothingMethod::kSavitzkyGolay: {
      const int half = std::max(1, static_cast<int>(std::lround(p.span_s / dt / 2.0)));
      return SavitzkyGolay(y, half, p.savgol_order);
    }
    case SmoothingMethod::kButterworth: {
      const double rate = 1.0 / dt;
      if (p.cutoff_hz >= 0.5 * rate)
        return InvalidArgument("butterworth cutoff " + std::to_string(p.cutoff_hz) +
                               " Hz is not below the Nyquist frequency " +
                               std::to_string(0.5 * rate) + " Hz");
      return ButterworthZeroPhase(y, rate, p.cutoff_hz, p.butter_order);
    }
    case SmoothingMethod::kHolt: return Holt(y, p.holt_alpha, p.holt_beta);
    case SmoothingMethod::kNone: break;
  }
  return std::vector<double>(y.begin(), y.end());
}

std::vector<double> LowessFraction(std::span<const double> t, std::span<const double> y,
                                   double fraction) {
  const std::size_t n = y.size();
  std::vector<double> out(y.begin(), y.end());
  if (n < 3) return out;
  std::size_t k = static_cast<std::size_t>(std::ceil(fraction * static_cast<double>(n)));
  k = std::clamp<std::size_t>(k, 2, n);
  std::size_t lo = 0;
  for (std::size_t i = 0; i < n; ++i) {
    // Slide the k-point window right while that brings its far end closer to t[i].
    while (lo + k < n && lo < i && t[lo + k] - t[i] < t[i] - t[lo]) ++lo;
    const std::size_t hi = lo + k - 1;
    const double h = std::max(t[i] - t[lo], t[hi] - t[i]) * (1.0 + 1e-9);
    out[i] = LocalLinear(t, y, i, lo, hi, h);
  }
  return out;
}

std::vector<double> LowessSpan(std::span<const double> t, std::span<const double> y,
                               double span_s) {
  const std::size_t n = y.size();
  std::vector<double> out(y.begin(), y.end());
  if (n < 3) return out;
  const double h = 0.5 * span_s;
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (t[i] - t[lo] >= h && lo < i) ++lo;
    if (hi < i) hi = i;
    while (hi + 1 < n && t[hi + 1] - t[i] < h) ++hi;
    if (hi - lo < 2) continue;  // fewer than 3 points: keep the sample
    out[i] = LocalLinear(t, y, i, lo, hi, h);
  }
  return out;
}

std::vector<double> SavitzkyGolay(std::span<const double> y, int half_window, int order) {
  const int n = static_cast<int>(y.size());
  std::vector<double> out(y.begin(), y.end());
  int m = std::min(half_window, (n - 1) / 2);
  if (m < 1) return out;
  const int w = 2 * m + 1;
  const int p = std::clamp(order, 0, w - 1);
  Eigen::MatrixXd a(w, p + 1);
  for (int j = 0; j < w; ++j) {
    double x = 1.0;
    for (int k = 0; k <= p; ++k) {
      a(j, k) = x;
      x *= (j - m);
    }
  }
  // Rows of the hat matrix A (AᵀA)⁻¹ Aᵀ give the fitted values at every window position.
  const Eigen::MatrixXd pinv = a.colPivHouseholderQr().solve(Eigen::MatrixXd::Identity(w, w));
  const Eigen::MatrixXd hat = a * pinv;
  auto fit = [&](int start, int row) {
    double v = 0;
    for (int j = 0; j < w; ++j) v += hat(row, j) * y[static_cast<std::size_t>(start + j)];
    return v;
  };
  for (int i = 0; i < n; ++i) {
    if (i < m) {
      out[static_cast<std::size_t>(i)] = fit(0, i);
    } else if (i >= n - m) {
      out[static_cast<std::size_t>(i)] = fit(n - w, i - (n - w));
    } else {
      out[static_cast<std::size_t>(i)] = fit(i - m, m);
    }
  }
  return out;
}

std::vector<double> ButterworthZeroPhase(std::span<const double> y, double rate_hz,
                                         double cutoff_hz, int order) {
  const std::size_t n = y.size();
  if (n < 2) return std::vector<double>(y.begin(), y.end());
  const auto sections = DesignButterworth(rate_hz, cutoff_hz, order);
  const std::size_t want = static_cast<std::size_t>(std::ceil(2.0 * rate_hz / cutoff_hz)) + 3u * order;
  const std::size_t pad = std::min(n - 1, want);
  std::vector<double> x;
  x.reserve(n + 2 * pad);
  for (std::size_t j = pad; j >= 1; --j) x.push_back(2.0 * y[0] - y[j]);
  x.insert(x.end(), y.begin(), y.end());
  for (std::size_t j = 1; j <= pad; ++j) x.push_back(2.0 * y[n - 1] - y[n - 1 - j]);
  RunCascade(sections, x);
  std::reverse(x.begin(), x.end());
  RunCascade(sections, x);
  std::reverse(x.begin(), x.end());
  return std::vector<double>(x.begin() + static_cast<std::ptrdiff_t>(pad),
                             x.begin() + static_cast<std::ptrdiff_t>(pad + n));
}

std::vector<double> Holt(std::span<const double> y, double alpha, double beta) {
  const std::size_t n = y.size();
  std::vector<double> s(y.begin(), y.end());
  if (n < 2) return s;
  double level = y[0];
  double trend = y[1] - y[0];
  for (std::size_t i = 1; i < n; ++i) {
    const double prev = level;
    level = alpha * y[i] + (1.0 - alpha) * (prev + trend);
    trend = beta * (level - prev) + (1.0 - beta) * trend;
    s[i] = level;
  }
  return s;
}

std::vector<double> Derivative(std::span<const double> t, std::span<const double> y) {
  const std::size_t n = y.size();
  std::vector<double> d(n, 0.0);
  if (n < 2) return d;
  auto diff = [&](std::size_t a, std::size_t b) {
    const double h = t[b] - t[a];
    return h > 0 ? (y[b] - y[a]) / h : 0.0;
  };
  d[0] = diff(0, 1);
  d[n - 1] = diff(n - 2, n - 1);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h1 = t[i] - t[i - 1];
    const double h2 = t[i + 1] - t[i];
    if (h1 > 0 && h2 > 0) {
      d[i] = (h1 * h1 * (y[i + 1] - y[i]) + h2 * h2 * (y[i] - y[i - 1])) / (h1 * h2 * (h1 + h2));
    } else {
      d[i] = diff(i - 1, i + 1);
    }
  }
  return d;
}

std::vector<double> SecondDerivative(std::span<const double> t, std::span<const double> y) {
  const std::size_t n = y.size();
  std::vector<double> d(n, 0.0);
  if (n < 3) return d;
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h1 = t[i] - t[i - 1];
    const double h2 = t[i + 1] - t[i];
    if (h1 > 0 && h2 > 0) {
      d[i] = 2.0 * ((y[i + 1] - y[i]) / h2 - (y[i] - y[i - 1]) / h1) / (h1 + h2);
    }
  }
  d[0] = d[1];
  d[n - 1] = d[n - 2];
  return d;
}

double MedianInterval(std::span<const double> t) {
  if (t.size() < 2) return 0.0;
  std::vector<double> dt(t.size() - 1);
  for (std::size_t i = 0; i + 1 < t.size(); ++i) dt[i] = t[i + 1] - t[i];
  auto mid = dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2);
  std::nth_element(dt.begin(), mid, dt.end());
  return *mid;
}

}  // namespace ambulo::motion::signal
