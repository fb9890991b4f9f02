// Smoothing, differentiation and rotation helpers (motion/signal).
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "motion/signal/rotation.h"
#include "motion/signal/smoothing.h"

namespace ambulo::motion::signal {
namespace {

std::vector<double> Times(int n, double rate, double jitter = 0.0, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  std::vector<double> t(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) t[static_cast<std::size_t>(i)] = i / rate + (i > 0 ? u(rng) / rate : 0.0);
  return t;
}

double Rmse(const std::vector<double>& a, const std::vector<double>& b, std::size_t skip = 0) {
  double s = 0;
  for (std::size_t i = skip; i + skip < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / static_cast<double>(a.size() - 2 * skip));
}

TEST(Lowess, ReproducesALineExactlyInBothModes) {
  const auto t = Times(200, 50.0, 0.3);
  std::vector<double> y;
  for (double x : t) y.push_back(3.0 - 2.0 * x);
  const auto a = LowessFraction(t, y, 0.05);
  const auto b = LowessSpan(t, y, 0.2);
  for (std::size_t i = 0; i < y.size(); ++i) {
    EXPECT_NEAR(a[i], y[i], 1e-9);
    EXPECT_NEAR(b[i], y[i], 1e-9);
  }
}

TEST(Lowess, ThesisModeBandwidthGrowsWithRecordLength) {
  // The same signal, once as a short and once as a long record: with a fixed fraction the long
  // record is smoothed over a wider window and loses more of a 2 Hz sine.
  auto run = [](int n) {
    const auto t = Times(n, 100.0);
    std::vector<double> y;
    for (double x : t) y.push_back(std::sin(2 * std::numbers::pi * 2.0 * x));
    const auto s = LowessFraction(t, y, 0.02);
    return Rmse(s, y, static_cast<std::size_t>(n / 10));
  };
  EXPECT_LT(run(500), 0.05);
  EXPECT_GT(run(5000), 0.3);
}

TEST(Lowess, ReducesWhiteNoise) {
  const auto t = Times(1000, 100.0);
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 0.1);
  std::vector<double> truth, noisy;
  for (double x : t) {
    truth.push_back(std::sin(2 * std::numbers::pi * 0.5 * x));
    noisy.push_back(truth.back() + n(rng));
  }
  const auto s = LowessSpan(t, noisy, 0.3);
  EXPECT_LT(Rmse(s, truth), Rmse(noisy, truth) / 3.0);
}

TEST(SavitzkyGolay, KeepsAPolynomialOfItsOrderIncludingEdges) {
  std::vector<double> y;
  for (int i = 0; i < 40; ++i) {
    const double x = i * 0.1;
    y.push_back(1 + x - 0.5 * x * x + 0.2 * x * x * x);
  }
  const auto s = SavitzkyGolay(y, 5, 3);
  for (std::size_t i = 0; i < y.size(); ++i) EXPECT_NEAR(s[i], y[i], 1e-8) << i;
}

TEST(Butterworth, ZeroPhasePassbandAndStopband) {
  const double rate = 200.0;
  const auto t = Times(2000, rate);
  std::vector<double> low, high, mix;
  for (double x : t) {
    low.push_back(std::sin(2 * std::numbers::pi * 1.0 * x));
    high.push_back(std::sin(2 * std::numbers::pi * 40.0 * x));
    mix.push_back(low.back() + high.back() + 2.0);
  }
  const auto s = ButterworthZeroPhase(mix, rate, 6.0, 4);
  std::vector<double> want;
  for (double v : low) want.push_back(v + 2.0);
  // No phase lag: the 1 Hz component comes back in place, the 40 Hz one is gone.
  EXPECT_LT(Rmse(s, want, 100), 0.01);
}

TEST(Holt, TracksARampWithoutSteadyStateError) {
  std::vector<double> y;
  for (int i = 0; i < 300; ++i) y.push_back(0.5 * i + 4.0);
  const auto s = Holt(y, 0.35, 0.53);
  EXPECT_NEAR(s.back(), y.back(), 1e-6);
  // A step settles to the new level (stable for the thesis's α, β).
  std::vector<double> step(300, 0.0);
  for (std::size_t i = 100; i < step.size(); ++i) step[i] = 1.0;
  const auto h = Holt(step, 0.35, 0.53);
  EXPECT_NEAR(h.back(), 1.0, 1e-6);
  double peak = 0;
  for (double v : h) peak = std::max(peak, std::abs(v));
  EXPECT_LT(peak, 2.0);
}

TEST(Holt, ReducesNoiseOnASlowSignal) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.05);
  std::vector<double> truth, noisy;
  for (int i = 0; i < 900; ++i) {
    truth.push_back(std::sin(2 * std::numbers::pi * 0.2 * i / 30.0));
    noisy.push_back(truth.back() + n(rng));
  }
  const auto s = Holt(noisy, 0.35, 0.53);
  EXPECT_LT(Rmse(s, truth, 30), Rmse(noisy, truth, 30));
}

TEST(Derivative, ExactForQuadraticsOnIrregularTimes) {
  const auto t = Times(50, 20.0, 0.4, 11);
  std::vector<double> y;
  for (double x : t) y.push_back(2.0 * x * x - 3.0 * x + 1.0);
  const auto d = Derivative(t, y);
  const auto dd = SecondDerivative(t, y);
  for (std::size_t i = 1; i + 1 < t.size(); ++i) {
    EXPECT_NEAR(d[i], 4.0 * t[i] - 3.0, 1e-9);
    EXPECT_NEAR(dd[i], 4.0, 1e-7);
  }
}

TEST(Smooth, RejectsBadParametersAndMismatchedInput) {
  const auto t = Times(20, 10.0);
  std::vector<double> y(20, 1.0);
  SmoothingParams p{.method = SmoothingMethod::kHolt, .holt_alpha = 0.0};
  EXPECT_EQ(Smooth(t, y, p).status().code(), StatusCode::kInvalidArgument);
  p = {.method = SmoothingMethod::kButterworth, .cutoff_hz = 6.0};
  EXPECT_EQ(Smooth(t, y, p).status().code(), StatusCode::kInvalidArgument);  // above Nyquist (5 Hz)
  std::vector<double> shorter(19, 1.0);
  EXPECT_FALSE(Smooth(t, shorter, SmoothingParams{}).ok());
  EXPECT_FALSE(ParseSmoothingMethod("gaussian").ok());
  EXPECT_EQ(*ParseSmoothingMethod("lowess-thesis"), SmoothingMethod::kLowessThesis);
}

TEST(Rotation, LogExpRoundTripAndBodyRates) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 100; ++i) {
    Eigen::Vector3d r(u(rng), u(rng), u(rng));
    if (r.norm() > 3.1) r *= 3.1 / r.norm();
    EXPECT_LT((LogMap(ExpMap(r)) - r).norm(), 1e-9);
  }
  // Constant body rate ω: q(t) = q0 ⊗ exp(ω t).
  const Eigen::Vector3d w(0.3, -1.2, 2.0);
  const Eigen::Quaterniond q0(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  std::vector<double> t;
  std::vector<Eigen::Quaterniond> q;
  for (int i = 0; i < 50; ++i) {
    t.push_back(i * 0.01);
    q.push_back(q0 * ExpMap(w * t.back()));
  }
  for (const Eigen::Vector3d& b : BodyRates(t, q)) EXPECT_LT((b - w).norm(), 1e-9);
}

TEST(Rotation, MarkleyAverageIsSignInvariantAndCentred) {
  const Eigen::Quaterniond centre(Eigen::AngleAxisd(1.0, Eigen::Vector3d(0, 1, 1).normalized()));
  std::vector<Eigen::Quaterniond> q;
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(-0.1, 0, 0),
                                   Eigen::Vector3d(0, 0.1, 0), Eigen::Vector3d(0, -0.1, 0)}) {
    Eigen::Quaterniond p = centre * ExpMap(d);
    if (q.size() % 2 == 1) p.coeffs() = -p.coeffs();  // mixed hemispheres
    q.push_back(p);
  }
  EXPECT_LT(AngleBetween(AverageQuaternions(q), centre), 1e-9);
}

}  // namespace
}  // namespace ambulo::motion::signal
