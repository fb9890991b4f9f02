#include "motion/activity/naive_bayes.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ambulo::motion::activity {
namespace {

Status CheckView(const TrainingView& data, std::span<const int> features) {
  if (data.x == nullptr || data.rows.size() != data.labels.size()) {
    return InvalidArgument("training view: rows and labels differ in length");
  }
  if (features.empty()) return InvalidArgument("naive Bayes needs at least one feature");
  if (data.num_classes < 1) return InvalidArgument("naive Bayes needs at least one class");
  for (int f : features) {
    if (f < 0 || f >= data.x->cols) return InvalidArgument("feature index out of range");
  }
  std::vector<int> count(static_cast<std::size_t>(data.num_classes), 0);
  for (int l : data.labels) {
    if (l < 0 || l >= data.num_classes) return InvalidArgument("label out of range");
    ++count[static_cast<std::size_t>(l)];
  }
  for (int c = 0; c < data.num_classes; ++c) {
    if (count[static_cast<std::size_t>(c)] == 0) {
      return FailedPrecondition("class " + std::to_string(c) + " has no training rows");
    }
  }
  return Status::Ok();
}

std::vector<double> LogPriors(const TrainingView& data, bool uniform) {
  std::vector<double> p(static_cast<std::size_t>(data.num_classes), 0.0);
  for (int l : data.labels) p[static_cast<std::size_t>(l)] += 1.0;
  for (double& v : p) {
    v = uniform ? -std::log(static_cast<double>(data.num_classes))
                : std::log(v / static_cast<double>(data.labels.size()));
  }
  return p;
}

// Variance of each feature over all rows, used for the floor.
std::vector<double> PooledVar(const TrainingView& data, std::span<const int> features) {
  std::vector<double> out;
  for (int f : features) {
    double s = 0, s2 = 0;
    for (int r : data.rows) {
      const double v = data.x->at(r, f);
      s += v;
      s2 += v * v;
    }
    const double n = static_cast<double>(data.rows.size());
    out.push_back(std::max(0.0, s2 / n - (s / n) * (s / n)));
  }
  return out;
}

}  // namespace

int SoftmaxInPlace(std::span<double> v) {
  int best = 0;
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (v[i] > v[static_cast<std::size_t>(best)]) best = static_cast<int>(i);
  }
  const double m = v[static_cast<std::size_t>(best)];
  double sum = 0;
  for (double& x : v) {
    x = std::exp(x - m);
    sum += x;
  }
  for (double& x : v) x /= sum;
  return best;
}

StatusOr<GaussianNb> FitGaussianNb(const TrainingView& data, std::span<const int> features,
                                   const NbOptions& options) {
  AMBULO_RETURN_IF_ERROR(CheckView(data, features));
  GaussianNb m;
  m.num_classes = data.num_classes;
  m.features.assign(features.begin(), features.end());
  m.log_prior = LogPriors(data, options.uniform_prior);
  const std::size_t nf = features.size();
  m.mean.assign(static_cast<std::size_t>(m.num_classes) * nf, 0.0);
  m.var.assign(m.mean.size(), 0.0);
  std::vector<double> count(static_cast<std::size_t>(m.num_classes), 0.0);
  for (std::size_t i = 0; i < data.rows.size(); ++i) {
    const std::size_t c = static_cast<std::size_t>(data.labels[i]);
    const float* row = data.x->row(data.rows[i]);
    count[c] += 1;
    for (std::size_t k = 0; k < nf; ++k) {
      const double v = row[features[k]];
      m.mean[c * nf + k] += v;
      m.var[c * nf + k] += v * v;
    }
  }
  const std::vector<double> pooled = PooledVar(data, features);
  for (std::size_t c = 0; c < static_cast<std::size_t>(m.num_classes); ++c) {
    for (std::size_t k = 0; k < nf; ++k) {
      const double mu = m.mean[c * nf + k] / count[c];
      const double var = m.var[c * nf + k] / count[c] - mu * mu;
      m.mean[c * nf + k] = mu;
      m.var[c * nf + k] = std::max(var, options.var_floor_fraction * pooled[k] + 1e-9);
    }
  }
  return m;
}

void LogJoint(const GaussianNb& model, const float* row, std::span<double> out) {
  const std::size_t nf = model.features.size();
  for (std::size_t c = 0; c < static_cast<std::size_t>(model.num_classes); ++c) {
    double s = model.log_prior[c];
    for (std::size_t k = 0; k < nf; ++k) {
      const double d = row[model.features[k]] - model.mean[c * nf + k];
      const double var = model.var[c * nf + k];
      s -= 0.5 * (d * d / var + std::log(2.0 * std::numbers::pi * var));
    }
    out[c] = s;
  }
}

StatusOr<KernelNb> FitKernelNb(const TrainingView& data, std::span<const int> features,
                               const KernelNbOptions& options) {
  AMBULO_RETURN_IF_ERROR(CheckView(data, features));
  if (options.grid_points < 8) return InvalidArgument("kernel NB needs at least 8 grid points");
  KernelNb m;
  m.num_classes = data.num_classes;
  m.features.assign(features.begin(), features.end());
  m.log_prior = LogPriors(data, options.nb.uniform_prior);
  m.grid_points = options.grid_points;
  const std::size_t nf = features.size();
  const std::size_t nc = static_cast<std::size_t>(m.num_classes);
  const std::size_t ng = static_cast<std::size_t>(m.grid_points);
  // Evenly spaced sample of each class's rows.
  std::vector<std::vector<int>> by_class(nc);
  for (std::size_t i = 0; i < data.rows.size(); ++i) {
    by_class[static_cast<std::size_t>(data.labels[i])].push_back(data.rows[i]);
  }
  for (auto& rows : by_class) {
    const std::size_t cap = static_cast<std::size_t>(options.max_samples_per_class);
    if (rows.size() > cap) {
      std::vector<int> picked;
      for (std::size_t i = 0; i < cap; ++i) picked.push_back(rows[i * rows.size() / cap]);
      rows.swap(picked);
    }
  }
  const std::vector<double> pooled = PooledVar(data, features);
  m.bandwidth.assign(nc * nf, 0.0);
  m.grid_lo.assign(nf, 0.0);
  m.grid_step.assign(nf, 0.0);
  m.log_density.assign(nc * nf * ng, 0.0f);
  std::vector<double> values;
  for (std::size_t k = 0; k < nf; ++k) {
    const int f = features[k];
    double lo = 1e300, hi = -1e300, max_h = 0;
    for (std::size_t c = 0; c < nc; ++c) {
      values.clear();
      for (int r : by_class[c]) values.push_back(data.x->at(r, f));
      double s = 0, s2 = 0;
      for (double v : values) {
        s += v;
        s2 += v * v;
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      const double n = static_cast<double>(values.size());
      const double sd = std::sqrt(std::max(s2 / n - (s / n) * (s / n),
                                           options.nb.var_floor_fraction * pooled[k] + 1e-9));
      const double h = 1.06 * sd * std::pow(n, -0.2);
      m.bandwidth[c * nf + k] = h;
      max_h = std::max(max_h, h);
    }
    lo -= 3 * max_h;
    hi += 3 * max_h;
    const double step = (hi - lo) / static_cast<double>(ng - 1);
    m.grid_lo[k] = lo;
    m.grid_step[k] = step;
    const double uniform = options.uniform_mix / (hi - lo);
    for (std::size_t c = 0; c < nc; ++c) {
      values.clear();
      for (int r : by_class[c]) values.push_back(data.x->at(r, f));
      const double h = m.bandwidth[c * nf + k];
      const double norm = 1.0 / (static_cast<double>(values.size()) * h *
                                 std::sqrt(2.0 * std::numbers::pi));
      for (std::size_t g = 0; g < ng; ++g) {
        const double at = lo + static_cast<double>(g) * step;
        double p = 0;
        for (double v : values) {
          const double z = (at - v) / h;
          p += std::exp(-0.5 * z * z);
        }
        p = (1.0 - options.uniform_mix) * p * norm + uniform;
        m.log_density[(c * nf + k) * ng + g] = static_cast<float>(std::log(p));
      }
    }
  }
  return m;
}

void LogJoint(const KernelNb& model, const float* row, std::span<double> out) {
  const std::size_t nf = model.features.size();
  const std::size_t ng = static_cast<std::size_t>(model.grid_points);
  for (std::size_t c = 0; c < static_cast<std::size_t>(model.num_classes); ++c) {
    double s = model.log_prior[c];
    for (std::size_t k = 0; k < nf; ++k) {
      const double v = row[model.features[k]];
      const double pos = (v - model.grid_lo[k]) / model.grid_step[k];
      const float* table = model.log_density.data() + (c * nf + k) * ng;
      if (pos <= 0) {
        // Beyond the grid the density is the uniform floor (the grid extends 3 bandwidths past
        // the data), so an outlying feature costs a bounded penalty.
        s += table[0];
      } else if (pos >= static_cast<double>(ng - 1)) {
        s += table[ng - 1];
      } else {
        const std::size_t i = static_cast<std::size_t>(pos);
        const double frac = pos - static_cast<double>(i);
        s += (1 - frac) * table[i] + frac * table[i + 1];
      }
    }
    out[c] = s;
  }
}

}  // namespace ambulo::motion::activity
