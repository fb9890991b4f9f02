// Naive Bayes node classifiers (thesis ch. 1 §III.2): p(C_j | F) ∝ p(C_j) Π_k p(f_k | C_j).
//
// GaussianNb models p(f_k | C_j) as a normal density; KernelNb uses a Gaussian kernel density
// estimate per class and feature ("one-dimensional kernel density estimation", §III.2),
// tabulated on a fixed grid so that evaluation costs one interpolation per feature.
// Both are plain values (copyable, serializable); prediction is thread-safe.
#pragma once

#include <span>
#include <vector>

#include "motion/activity/dataset.h"
#include "motion/core/status.h"

namespace ambulo::motion::activity {

// Training rows of a node: rows of `x`, each with a local label in [0, num_classes).
struct TrainingView {
  const FeatureMatrix* x = nullptr;
  std::span<const int> rows;
  std::span<const int> labels;  // labels[i] belongs to rows[i]
  int num_classes = 0;
};

struct GaussianNb {
  int num_classes = 0;
  std::vector<int> features;       // columns of the full feature row
  std::vector<double> log_prior;   // num_classes
  std::vector<double> mean;        // num_classes × features.size()
  std::vector<double> var;         // same layout, floored
  bool operator==(const GaussianNb&) const = default;
};

struct NbOptions {
  bool uniform_prior = false;  // ignore the class frequencies of the training rows
  // Variance floor: this fraction of the feature's variance over all rows (plus 1e-9).
  double var_floor_fraction = 1e-3;
};

// Fails if a class has no rows or `features` is empty.
StatusOr<GaussianNb> FitGaussianNb(const TrainingView& data, std::span<const int> features,
                                   const NbOptions& options = {});
// Log of p(C_j) p(F | C_j) for every class (unnormalised).
void LogJoint(const GaussianNb& model, const float* row, std::span<double> out);

struct KernelNb {
  int num_classes = 0;
  std::vector<int> features;
  std::vector<double> log_prior;   // num_classes
  int grid_points = 0;
  std::vector<double> grid_lo;     // per feature: first grid point
  std::vector<double> grid_step;   // per feature
  std::vector<double> bandwidth;   // num_classes × features: kernel σ (Silverman's rule)
  std::vector<float> log_density;  // num_classes × features × grid_points
  bool operator==(const KernelNb&) const = default;
};

struct KernelNbOptions {
  NbOptions nb;
  int grid_points = 64;
  int max_samples_per_class = 400;  // evenly spaced subsample for the estimate
  double uniform_mix = 0.01;        // mixture weight of a uniform density over the grid range
};

StatusOr<KernelNb> FitKernelNb(const TrainingView& data, std::span<const int> features,
                               const KernelNbOptions& options = {});
void LogJoint(const KernelNb& model, const float* row, std::span<double> out);

// In-place softmax of log values (stable); returns the index of the maximum.
int SoftmaxInPlace(std::span<double> v);

}  // namespace ambulo::motion::activity
