#include "motion/activity/features.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/core/hal/hal.hpp>

namespace ambulo::motion::activity {

// OpenCV's planned 1-D complex DFT (mixed radix FFT), created once per window length;
// apply() needs no extra buffer and allocates nothing.
class FeatureExtractor::RealDft {
 public:
  explicit RealDft(int frames) : frames_(frames), plan_(cv::hal::DFT1D::create(frames, 1, CV_64F, 0)) {}
  int frames() const { return frames_; }
  // `in` and `out`: frames() complex values as interleaved (re, im) doubles.
  void Apply(const double* in, double* out) {
    plan_->apply(reinterpret_cast<const uchar*>(in), reinterpret_cast<uchar*>(out));
  }

 private:
  int frames_;
  cv::Ptr<cv::hal::DFT1D> plan_;
};

FeatureExtractor::DftPlan::DftPlan() = default;
FeatureExtractor::DftPlan::DftPlan(int frames) : dft(std::make_unique<RealDft>(frames)) {}
FeatureExtractor::DftPlan::DftPlan(const DftPlan& other)
    : dft(other.dft ? std::make_unique<RealDft>(other.dft->frames()) : nullptr) {}
FeatureExtractor::DftPlan& FeatureExtractor::DftPlan::operator=(const DftPlan& other) {
  if (this != &other) dft = other.dft ? std::make_unique<RealDft>(other.dft->frames()) : nullptr;
  return *this;
}
FeatureExtractor::DftPlan::DftPlan(DftPlan&&) noexcept = default;
FeatureExtractor::DftPlan& FeatureExtractor::DftPlan::operator=(DftPlan&&) noexcept = default;
FeatureExtractor::DftPlan::~DftPlan() = default;

namespace {

constexpr int kStatsPerSeries = 7;
constexpr const char* kStatNames[kStatsPerSeries] = {"mean", "var", "energy", "rms",
                                                     "min",  "max", "range"};
constexpr const char* kAxisNames[3] = {"x", "y", "z"};

struct VectorDef {
  const char* name;    // "acc", "gyro", "mag"
  const char* prefix;  // channel prefix: "a", "g", "m"
  int offset;          // column offset in a frame
};

// The 3-vectors a sensor contributes under `spec`.
int VectorDefs(const FeatureSetSpec& spec, bool use_mag, VectorDef out[3]) {
  int n = 0;
  out[n++] = {"acc", "a", 0};
  if (spec.use_gyro) out[n++] = {"gyro", "g", 3};
  if (use_mag) out[n++] = {"mag", "m", 6};
  return n;
}

// Mean, population variance, energy (mean square), rms, min, max, range of n values.
template <typename T>
void SeriesStats(const T* p, int n, int stride, float* out) {
  double sum = 0, sum_sq = 0;
  double lo = static_cast<double>(p[0]), hi = lo;
  for (int i = 0; i < n; ++i) {
    const double v = static_cast<double>(p[static_cast<std::ptrdiff_t>(i) * stride]);
    sum += v;
    sum_sq += v * v;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  const double mean = sum / n;
  const double energy = sum_sq / n;
  const double var = std::max(0.0, energy - mean * mean);
  out[0] = static_cast<float>(mean);
  out[1] = static_cast<float>(var);
  out[2] = static_cast<float>(energy);
  out[3] = static_cast<float>(std::sqrt(energy));
  out[4] = static_cast<float>(lo);
  out[5] = static_cast<float>(hi);
  out[6] = static_cast<float>(hi - lo);
}

// Pearson correlations of the axis pairs xy, xz, yz of a 3-vector series, from the centred sums
// of one pass (0 when an axis is flat). Centring on the first frame keeps the sums of squares
// free of cancellation for signals with a large offset (gravity).
void Correlations3(const float* p, int n, int stride, float* out) {
  const double ox = p[0], oy = p[1], oz = p[2];
  double sx = 0, sy = 0, sz = 0, sxx = 0, syy = 0, szz = 0, sxy = 0, sxz = 0, syz = 0;
  for (int i = 0; i < n; ++i) {
    const float* f = p + static_cast<std::ptrdiff_t>(i) * stride;
    const double x = f[0] - ox, y = f[1] - oy, z = f[2] - oz;
    sx += x;
    sy += y;
    sz += z;
    sxx += x * x;
    syy += y * y;
    szz += z * z;
    sxy += x * y;
    sxz += x * z;
    syz += y * z;
  }
  const double inv = 1.0 / n;
  const double cxx = std::max(0.0, sxx - sx * sx * inv), cyy = std::max(0.0, syy - sy * sy * inv),
               czz = std::max(0.0, szz - sz * sz * inv);
  auto corr = [](double cab, double caa, double cbb) {
    const double denom = std::sqrt(caa * cbb);
    return static_cast<float>(denom > 1e-12 ? cab / denom : 0.0);
  };
  out[0] = corr(sxy - sx * sy * inv, cxx, cyy);
  out[1] = corr(sxz - sx * sz * inv, cxx, czz);
  out[2] = corr(syz - sy * sz * inv, cyy, czz);
}

std::string BandName(double lo, double hi) {
  auto fmt = [](double v) {
    std::string s = std::to_string(v);
    s.erase(s.find_last_not_of('0') + 1);
    if (!s.empty() && s.back() == '.') s.pop_back();
    std::replace(s.begin(), s.end(), '.', 'p');
    return s;
  };
  return "band_" + fmt(lo) + "_" + fmt(hi) + "hz";
}

}  // namespace

std::vector<std::string> FeatureSetNames() { return {"basic", "standard", "full", "acc"}; }

StatusOr<FeatureSetSpec> FeatureSetByName(std::string_view name) {
  FeatureSetSpec spec;
  spec.name = std::string(name);
  if (name == "basic") {
    spec.groups = kAxisStats;
  } else if (name == "standard") {
    // defaults
  } else if (name == "full") {
    spec.use_mag = true;
  } else if (name == "acc") {
    spec.use_gyro = false;
  } else {
    return InvalidArgument("unknown feature set '" + std::string(name) +
                           "' (known: basic, standard, full, acc)");
  }
  return spec;
}

StatusOr<FeatureExtractor> FeatureExtractor::Create(const FeatureSetSpec& spec,
                                                    std::vector<SensorInput> sensors,
                                                    const WindowParams& window) {
  if (!(window.length_s > 0) || !(window.hop_s > 0)) {
    return InvalidArgument("window length and hop must be > 0 s");
  }
  if (sensors.empty()) return InvalidArgument("feature extractor needs at least one sensor");
  if ((spec.groups & (kAxisStats | kMagnitude | kCorrelation | kSpectral)) == 0) {
    return InvalidArgument("feature set '" + spec.name + "' has no feature groups");
  }
  if (spec.groups & kSpectral) {
    if (spec.band_edges_hz.size() < 2 || spec.band_edges_hz.size() > 17) {
      return InvalidArgument("need 2 to 17 band edges");
    }
    for (std::size_t i = 1; i < spec.band_edges_hz.size(); ++i) {
      if (!(spec.band_edges_hz[i] > spec.band_edges_hz[i - 1])) {
        return InvalidArgument("band edges must increase");
      }
    }
  }
  FeatureExtractor fx;
  fx.spec_ = spec;
  fx.window_ = window;
  int max_frames = 0;
  for (const SensorInput& s : sensors) {
    if (!(s.rate_hz > 0)) return InvalidArgument("sensor '" + s.id + "': rate must be > 0 Hz");
    if (spec.use_mag && !s.has_mag) {
      return InvalidArgument("feature set '" + spec.name + "' needs the magnetometer of sensor '" +
                             s.id + "', which has none");
    }
    SensorPlan plan;
    plan.frames = static_cast<int>(std::lround(window.length_s * s.rate_hz));
    if (plan.frames < 4) {
      return InvalidArgument("sensor '" + s.id + "': a window has fewer than 4 frames");
    }
    plan.use_mag = spec.use_mag;
    plan.first_feature = static_cast<int>(fx.names_.size());
    VectorDef defs[3];
    const int nv = VectorDefs(spec, plan.use_mag, defs);
    const std::string base = s.id + ".";
    if (spec.groups & kAxisStats) {
      for (int v = 0; v < nv; ++v) {
        for (int a = 0; a < 3; ++a) {
          for (const char* st : kStatNames) {
            fx.names_.push_back(base + defs[v].prefix + kAxisNames[a] + "." + st);
          }
        }
      }
    }
    if (spec.groups & kMagnitude) {
      for (int v = 0; v < nv; ++v) {
        for (const char* st : kStatNames) {
          fx.names_.push_back(base + defs[v].name + "_mag." + st);
        }
      }
    }
    if (spec.groups & kCorrelation) {
      for (int v = 0; v < nv; ++v) {
        for (const char* pair : {"xy", "xz", "yz"}) {
          fx.names_.push_back(base + defs[v].name + ".corr_" + pair);
        }
      }
    }
    if (spec.groups & kSpectral) {
      const int bins = plan.frames / 2 + 1;
      plan.bin_hz = s.rate_hz / plan.frames;
      plan.dft = DftPlan(plan.frames);
      plan.band_of_bin.assign(static_cast<std::size_t>(bins), -1);
      for (int k = 1; k < bins; ++k) {
        const double f = k * plan.bin_hz;
        for (std::size_t b = 0; b + 1 < spec.band_edges_hz.size(); ++b) {
          if (f >= spec.band_edges_hz[b] && f < spec.band_edges_hz[b + 1]) {
            plan.band_of_bin[static_cast<std::size_t>(k)] = static_cast<int>(b);
          }
        }
      }
      const int spectral_vectors = spec.use_gyro ? 2 : 1;
      for (int v = 0; v < spectral_vectors; ++v) {
        fx.names_.push_back(base + defs[v].name + "_mag.dom_freq");
        for (std::size_t b = 0; b + 1 < spec.band_edges_hz.size(); ++b) {
          fx.names_.push_back(base + defs[v].name + "_mag." +
                              BandName(spec.band_edges_hz[b], spec.band_edges_hz[b + 1]));
        }
      }
    }
    max_frames = std::max(max_frames, plan.frames);
    fx.sensor_plans_.push_back(std::move(plan));
  }
  fx.sensors_ = std::move(sensors);
  fx.scratch_.assign(static_cast<std::size_t>(max_frames) * 7, 0.0);
  return fx;
}

Status FeatureExtractor::Compute(std::span<const WindowSlice> slices, std::span<float> out) {
  if (slices.size() != sensors_.size()) {
    return InvalidArgument("expected " + std::to_string(sensors_.size()) + " sensor slices, got " +
                           std::to_string(slices.size()));
  }
  if (static_cast<int>(out.size()) != num_features()) {
    return InvalidArgument("output has " + std::to_string(out.size()) + " values, need " +
                           std::to_string(num_features()));
  }
  for (std::size_t i = 0; i < slices.size(); ++i) {
    const SensorPlan& plan = sensor_plans_[i];
    const WindowSlice& s = slices[i];
    const int channels = plan.use_mag ? 9 : 6;
    if (s.frames != plan.frames || s.data == nullptr || s.stride < channels) {
      return InvalidArgument("sensor '" + sensors_[i].id + "': window has " +
                             std::to_string(s.frames) + " frames, need " +
                             std::to_string(plan.frames));
    }
    for (int f = 0; f < s.frames; ++f) {
      const float* row = s.data + static_cast<std::ptrdiff_t>(f) * s.stride;
      for (int c = 0; c < channels; ++c) {
        if (!std::isfinite(row[c])) {
          static constexpr const char* kChannel[9] = {"ax", "ay", "az", "gx", "gy",
                                                      "gz", "mx", "my", "mz"};
          return InvalidArgument("sensor '" + sensors_[i].id + "': frame " + std::to_string(f) +
                                 " of the window: " + kChannel[c] + " is not finite");
        }
      }
    }
    ComputeSensor(plan, s, out.data() + plan.first_feature);
  }
  return Status::Ok();
}

void FeatureExtractor::ComputeSensor(const SensorPlan& plan, const WindowSlice& slice,
                                     float* out) {
  VectorDef defs[3];
  const int nv = VectorDefs(spec_, plan.use_mag, defs);
  const int n = plan.frames;
  const int stride = slice.stride;
  if (spec_.groups & kAxisStats) {
    for (int v = 0; v < nv; ++v) {
      for (int a = 0; a < 3; ++a) {
        SeriesStats(slice.data + defs[v].offset + a, n, stride, out);
        out += kStatsPerSeries;
      }
    }
  }
  // Magnitudes of up to three vectors, reused by the magnitude and spectral groups.
  double* mag[3] = {scratch_.data(), scratch_.data() + n, scratch_.data() + 2 * n};
  if (spec_.groups & (kMagnitude | kSpectral)) {
    for (int v = 0; v < nv; ++v) {
      for (int f = 0; f < n; ++f) {
        const float* p = slice.data + static_cast<std::ptrdiff_t>(f) * stride + defs[v].offset;
        const double x = p[0], y = p[1], z = p[2];
        mag[v][f] = std::sqrt(x * x + y * y + z * z);
      }
    }
  }
  if (spec_.groups & kMagnitude) {
    for (int v = 0; v < nv; ++v) {
      SeriesStats(mag[v], n, 1, out);
      out += kStatsPerSeries;
    }
  }
  if (spec_.groups & kCorrelation) {
    for (int v = 0; v < nv; ++v) {
      const float* base = slice.data + defs[v].offset;
      Correlations3(base, n, stride, out);
      out += 3;
    }
  }
  if (spec_.groups & kSpectral) {
    const int bins = n / 2 + 1;
    const int num_bands = static_cast<int>(spec_.band_edges_hz.size()) - 1;
    const int spectral_vectors = spec_.use_gyro ? 2 : 1;
    // One complex FFT transforms both real series: z = a + i·g, then
    // A_k = (Z_k + conj Z_{n−k}) / 2 and G_k = (Z_k − conj Z_{n−k}) / 2i.
    double* centred = scratch_.data() + 3 * static_cast<std::size_t>(n);
    double* spectrum = centred + 2 * static_cast<std::size_t>(n);
    for (int v = 0; v < 2; ++v) {
      double mean = 0;
      if (v < spectral_vectors) {
        for (int f = 0; f < n; ++f) mean += mag[v][f];
        mean /= n;
      }
      for (int f = 0; f < n; ++f) centred[2 * f + v] = v < spectral_vectors ? mag[v][f] - mean : 0.0;
    }
    plan.dft.dft->Apply(centred, spectrum);
    for (int v = 0; v < spectral_vectors; ++v) {
      double total = 0, best_power = -1;
      int best_bin = 0;
      float* bands = out + 1;
      std::fill(bands, bands + num_bands, 0.0f);
      double band_acc[16] = {};
      for (int k = 1; k < bins; ++k) {
        const double zr = spectrum[2 * k], zi = spectrum[2 * k + 1];
        const double wr = spectrum[2 * (n - k)], wi = -spectrum[2 * (n - k) + 1];  // conj Z_{n−k}
        const double re = v == 0 ? zr + wr : zi - wi;
        const double im = v == 0 ? zi + wi : wr - zr;
        const double power = 0.25 * (re * re + im * im);
        total += power;
        if (power > best_power) {
          best_power = power;
          best_bin = k;
        }
        const int b = plan.band_of_bin[static_cast<std::size_t>(k)];
        if (b >= 0 && b < 16) band_acc[b] += power;
      }
      out[0] = static_cast<float>(total > 1e-12 ? best_bin * plan.bin_hz : 0.0);
      for (int b = 0; b < num_bands && b < 16; ++b) {
        bands[b] = static_cast<float>(total > 1e-12 ? band_acc[b] / total : 0.0);
      }
      out += 1 + num_bands;
    }
  }
}

}  // namespace ambulo::motion::activity
