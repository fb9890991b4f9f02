// Smoothing and numerical differentiation of sampled signals (thesis ch. 3 §II.2.3, ch. 4 §III.2.1).
//
// Every function takes the sample times `t` (s, non-decreasing) and values `y` of one channel and
// returns a new vector of the same length. Times may be slightly irregular; filters that assume a
// fixed rate (Savitzky–Golay, Butterworth, Holt) use the median sample interval.
//
// Pure: no allocation beyond the returned vectors, no I/O. Thread-compatible.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::motion::signal {

enum class SmoothingMethod {
  kNone,
  // LOWESS as in the thesis (Matlab smooth(y, f, 'lowess')): local degree-1 fit over the
  // ceil(f · n) nearest samples with tricube weights, no robustness iterations. The bandwidth
  // grows with the record length, which is why it is a named mode and not the default.
  kLowessThesis,
  // LOWESS with a fixed bandwidth in seconds (samples within ±span/2, tricube weights).
  kLowess,
  kSavitzkyGolay,  // least-squares polynomial over a window of span seconds
  kButterworth,    // zero-phase (forward-backward) low-pass
  kHolt,           // double exponential smoothing (causal; lags the signal)
};

struct SmoothingParams {
  SmoothingMethod method = SmoothingMethod::kLowess;
  double lowess_fraction = 0.02;  // kLowessThesis: fraction of the record (thesis: 0.02)
  double span_s = 0.2;            // kLowess, kSavitzkyGolay: window length in s
  int savgol_order = 3;           // kSavitzkyGolay: polynomial degree (< window points)
  double cutoff_hz = 6.0;         // kButterworth: −3 dB frequency of the forward-backward pair
  int butter_order = 4;           // kButterworth: order of one pass (1..8)
  double holt_alpha = 0.35;       // kHolt: level gain α ∈ (0, 1] (thesis 0.35)
  double holt_beta = 0.53;        // kHolt: trend gain β ∈ [0, 1] (thesis 0.53)
};

// "none", "lowess-thesis", "lowess", "savgol", "butterworth", "holt".
std::string_view SmoothingMethodName(SmoothingMethod m);
StatusOr<SmoothingMethod> ParseSmoothingMethod(std::string_view name);
// Checks the parameters of the selected method.
Status ValidateSmoothingParams(const SmoothingParams& p);

// Dispatches on p.method. Fails on mismatched lengths, too few samples or bad parameters.
StatusOr<std::vector<double>> Smooth(std::span<const double> t, std::span<const double> y,
                                     const SmoothingParams& p);

// LOWESS, degree 1, tricube weights, no robustness step (Cleveland 1979 without iterations).
// Each fit uses the k = ceil(fraction · n) samples nearest in time (k ≥ 2; clamped to n).
std::vector<double> LowessFraction(std::span<const double> t, std::span<const double> y,
                                   double fraction);
// Each fit uses the samples with |t_j − t_i| < span_s / 2; weights fall to 0 at span_s / 2.
std::vector<double> LowessSpan(std::span<const double> t, std::span<const double> y,
                               double span_s);

// Savitzky–Golay smoothing: least-squares polynomial of `order` over 2m + 1 samples, where
// 2m + 1 ≈ span_s · rate (at least order + 1, odd). Edges use the fit of the first/last window.
std::vector<double> SavitzkyGolay(std::span<const double> y, int half_window, int order);

// Zero-phase Butterworth low-pass: a digital Butterworth of `order` (bilinear transform,
// pre-warped) run forwards then backwards, with odd-reflection padding and steady-state start.
// `cutoff_hz` is the −3 dB point of one pass; it must be below rate / 2.
std::vector<double> ButterworthZeroPhase(std::span<const double> y, double rate_hz,
                                         double cutoff_hz, int order);

// Holt's linear (double exponential) smoothing, thesis Eq. 4.1–4.3 with Holt's (1 − β) trend
// decay (Eq. 4.2 as printed, with (1 + β), diverges):
//   S_0 = y_0,  b_0 = y_1 − y_0,
//   S_t = α y_t + (1 − α)(S_{t−1} + b_{t−1}),   b_t = β (S_t − S_{t−1}) + (1 − β) b_{t−1}.
// Assumes uniform sampling. Returns S.
std::vector<double> Holt(std::span<const double> y, double alpha, double beta);

// First derivative by finite differences on the actual (possibly irregular) times: second-order
// in the interior, one-sided first-order at the ends. Needs n ≥ 2 (n == 1 gives 0).
std::vector<double> Derivative(std::span<const double> t, std::span<const double> y);
// Second derivative: three-point formula on irregular times; the end values repeat their
// neighbours. Needs n ≥ 3 (fewer gives zeros).
std::vector<double> SecondDerivative(std::span<const double> t, std::span<const double> y);

// Median of successive differences of t (s); 0 for fewer than 2 samples.
double MedianInterval(std::span<const double> t);

}  // namespace ambulo::motion::signal
