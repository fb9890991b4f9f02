#include "motion/activity/features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "motion/activity/dataset.h"

namespace ambulo::motion::activity {
namespace {

int Index(const FeatureExtractor& fx, const std::string& name) {
  for (int i = 0; i < fx.num_features(); ++i) {
    if (fx.names()[static_cast<std::size_t>(i)] == name) return i;
  }
  ADD_FAILURE() << "no feature " << name;
  return 0;
}

TEST(FeatureExtractor, AxisStatisticsMatchHandComputedValues) {
  FeatureSetSpec spec;
  spec.name = "test";
  spec.groups = kAxisStats | kMagnitude | kCorrelation;
  StatusOr<FeatureExtractor> fx = FeatureExtractor::Create(spec, {{"s", 4.0, false}}, {1.0, 1.0});
  ASSERT_TRUE(fx.ok()) << fx.status().ToString();
  ASSERT_EQ(fx->window_frames(0), 4);
  // ax = 1 2 3 4, ay = 2 ax, az = −ax, gyro zero except gz = 3 0 0 4 (|g| = 3 0 0 4).
  std::vector<float> frames = {1, 2, -1, 0, 0, 3,  //
                               2, 4, -2, 0, 0, 0,  //
                               3, 6, -3, 0, 0, 0,  //
                               4, 8, -4, 0, 0, 4};
  std::vector<WindowSlice> slices = {{frames.data(), 4, 6}};
  std::vector<float> out(static_cast<std::size_t>(fx->num_features()));
  ASSERT_TRUE(fx->Compute(slices, out).ok());
  auto f = [&](const std::string& n) { return out[static_cast<std::size_t>(Index(*fx, n))]; };
  EXPECT_FLOAT_EQ(f("s.ax.mean"), 2.5f);
  EXPECT_FLOAT_EQ(f("s.ax.var"), 1.25f);
  EXPECT_FLOAT_EQ(f("s.ax.energy"), 7.5f);
  EXPECT_FLOAT_EQ(f("s.ax.rms"), std::sqrt(7.5f));
  EXPECT_FLOAT_EQ(f("s.ax.min"), 1.0f);
  EXPECT_FLOAT_EQ(f("s.ax.max"), 4.0f);
  EXPECT_FLOAT_EQ(f("s.ax.range"), 3.0f);
  EXPECT_FLOAT_EQ(f("s.az.mean"), -2.5f);
  EXPECT_NEAR(f("s.acc.corr_xy"), 1.0f, 1e-6);
  EXPECT_NEAR(f("s.acc.corr_xz"), -1.0f, 1e-6);
  EXPECT_FLOAT_EQ(f("s.gyro.corr_xy"), 0.0f);  // flat axes → 0, not NaN
  EXPECT_FLOAT_EQ(f("s.gyro_mag.mean"), 7.0f / 4.0f);
  EXPECT_FLOAT_EQ(f("s.gyro_mag.energy"), 25.0f / 4.0f);
  // |acc| = |ax| * sqrt(1 + 4 + 1) = sqrt(6) ax.
  EXPECT_NEAR(f("s.acc_mag.max"), 4.0f * std::sqrt(6.0f), 1e-5);
}

TEST(FeatureExtractor, DominantFrequencyAndBandsOfASinusoid) {
  FeatureSetSpec spec;
  spec.name = "spec";
  spec.groups = kSpectral;
  spec.band_edges_hz = {0.0, 1.0, 2.0, 4.0, 10.0};
  const double rate = 20.0;
  StatusOr<FeatureExtractor> fx = FeatureExtractor::Create(spec, {{"s", rate, false}}, {2.0, 1.0});
  ASSERT_TRUE(fx.ok());
  const int n = fx->window_frames(0);
  ASSERT_EQ(n, 40);
  std::vector<float> frames(static_cast<std::size_t>(n) * 6, 0.0f);
  for (int i = 0; i < n; ++i) {
    // |acc| = 9.8 + 2 sin(2π·2.5 t) (z carries gravity plus the oscillation).
    frames[static_cast<std::size_t>(i) * 6 + 2] =
        static_cast<float>(9.8 + 2.0 * std::sin(2 * std::numbers::pi * 2.5 * i / rate));
  }
  std::vector<WindowSlice> slices = {{frames.data(), n, 6}};
  std::vector<float> out(static_cast<std::size_t>(fx->num_features()));
  ASSERT_TRUE(fx->Compute(slices, out).ok());
  EXPECT_FLOAT_EQ(out[static_cast<std::size_t>(Index(*fx, "s.acc_mag.dom_freq"))], 2.5f);
  EXPECT_NEAR(out[static_cast<std::size_t>(Index(*fx, "s.acc_mag.band_2_4hz"))], 1.0, 1e-6);
  EXPECT_NEAR(out[static_cast<std::size_t>(Index(*fx, "s.acc_mag.band_0_1hz"))], 0.0, 1e-6);
  // The gyroscope is flat: no energy, dominant frequency reported as 0.
  EXPECT_FLOAT_EQ(out[static_cast<std::size_t>(Index(*fx, "s.gyro_mag.dom_freq"))], 0.0f);
}

// The FFT path against a direct DFT of |acc| and |gyro| (mean removed) of a random window, for
// an even and an odd window length.
TEST(FeatureExtractor, SpectralFeaturesMatchADirectDft) {
  for (const double rate : {100.0, 24.5}) {
    const FeatureSetSpec spec = *FeatureSetByName("standard");
    StatusOr<FeatureExtractor> fx = FeatureExtractor::Create(spec, {{"s", rate, false}}, {2.0, 1.0});
    ASSERT_TRUE(fx.ok());
    const int n = fx->window_frames(0);
    std::vector<float> frames(static_cast<std::size_t>(n) * 6);
    std::uint32_t state = 12345;
    for (float& v : frames) {
      state = state * 1664525u + 1013904223u;
      v = static_cast<float>((state >> 8) % 2000) / 100.0f - 10.0f;
    }
    std::vector<WindowSlice> slices = {{frames.data(), n, 6}};
    std::vector<float> out(static_cast<std::size_t>(fx->num_features()));
    ASSERT_TRUE(fx->Compute(slices, out).ok());
    for (int v = 0; v < 2; ++v) {
      std::vector<double> m(static_cast<std::size_t>(n));
      double mean = 0;
      for (int f = 0; f < n; ++f) {
        const float* p = frames.data() + static_cast<std::size_t>(f) * 6 + 3 * v;
        m[static_cast<std::size_t>(f)] = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]);
        mean += m[static_cast<std::size_t>(f)] / n;
      }
      const int bins = n / 2 + 1;
      std::vector<double> power(static_cast<std::size_t>(bins), 0.0);
      double total = 0;
      int best = 1;
      for (int k = 1; k < bins; ++k) {
        double re = 0, im = 0;
        for (int f = 0; f < n; ++f) {
          re += (m[static_cast<std::size_t>(f)] - mean) * std::cos(2 * std::numbers::pi * k * f / n);
          im -= (m[static_cast<std::size_t>(f)] - mean) * std::sin(2 * std::numbers::pi * k * f / n);
        }
        power[static_cast<std::size_t>(k)] = re * re + im * im;
        total += power[static_cast<std::size_t>(k)];
        if (power[static_cast<std::size_t>(k)] > power[static_cast<std::size_t>(best)]) best = k;
      }
      double band = 0;  // [1, 2.5) Hz
      for (int k = 1; k < bins; ++k) {
        const double hz = k * rate / n;
        if (hz >= 1.0 && hz < 2.5) band += power[static_cast<std::size_t>(k)];
      }
      const std::string base = std::string("s.") + (v == 0 ? "acc" : "gyro") + "_mag.";
      EXPECT_NEAR(out[static_cast<std::size_t>(Index(*fx, base + "dom_freq"))], best * rate / n, 1e-4);
      EXPECT_NEAR(out[static_cast<std::size_t>(Index(*fx, base + "band_1_2p5hz"))], band / total, 1e-5);
    }
  }
}

TEST(FeatureExtractor, NanInAWindowIsAnError) {
  StatusOr<FeatureExtractor> fx =
      FeatureExtractor::Create(*FeatureSetByName("standard"), {{"chest", 10.0, false}}, {1.0, 0.5});
  ASSERT_TRUE(fx.ok());
  std::vector<float> frames(60, 1.0f);
  frames[3 * 6 + 4] = std::numeric_limits<float>::quiet_NaN();
  std::vector<WindowSlice> slices = {{frames.data(), 10, 6}};
  std::vector<float> out(static_cast<std::size_t>(fx->num_features()));
  const Status st = fx->Compute(slices, out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("gy is not finite"), std::string::npos) << st.message();
}

TEST(FeatureExtractor, RejectsBadConfiguration) {
  const FeatureSetSpec full = *FeatureSetByName("full");
  EXPECT_EQ(FeatureExtractor::Create(full, {{"s", 25.0, false}}, {2.0, 1.0}).status().code(),
            StatusCode::kInvalidArgument);  // needs a magnetometer
  EXPECT_FALSE(FeatureExtractor::Create(full, {{"s", 25.0, true}}, {0.1, 1.0}).ok());
  EXPECT_FALSE(FeatureSetByName("nope").ok());
}

TEST(ExtractSessionWindows, SlidesWithHopAndLabelsCoveredWindows) {
  Session s;
  s.meta.session_id = "s1";
  ImuStream imu;
  imu.sensor_id = "chest";
  imu.rate_hz = 10.0;
  for (int i = 0; i < 100; ++i) {  // 10 s
    imu.t.push_back(i / 10.0);
    imu.data.insert(imu.data.end(), {0.f, 0.f, 9.8f, 0.f, 0.f, static_cast<float>(i % 3)});
  }
  s.imus.push_back(imu);
  s.labels.push_back({0.0, 5.0, "sitting", ""});
  s.labels.push_back({5.0, 10.0, "standing", ""});
  StatusOr<FeatureExtractor> fx =
      FeatureExtractor::Create(*FeatureSetByName("basic"), {{"chest", 10.0, false}}, {2.0, 1.0});
  ASSERT_TRUE(fx.ok());
  StatusOr<SessionWindows> w = ExtractSessionWindows(s, *fx);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  ASSERT_EQ(w->features.rows, 9);  // starts 0..8 s
  EXPECT_EQ(w->labels[0], "sitting");
  EXPECT_EQ(w->labels[3], "sitting");   // [3, 5)
  EXPECT_EQ(w->labels[4], "");          // [4, 6) spans the boundary
  EXPECT_EQ(w->labels[5], "standing");
  EXPECT_DOUBLE_EQ(w->start_s[8], 8.0);

  Session no_sensor = s;
  no_sensor.imus[0].sensor_id = "left_knee";
  EXPECT_EQ(ExtractSessionWindows(no_sensor, *fx).status().code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace ambulo::motion::activity
