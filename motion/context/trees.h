// Weighted classification trees and two ensembles built from them: multi-class AdaBoost (SAMME,
// Zhu, Zou, Rosset & Hastie, "Multi-class AdaBoost", Statistics and Its Interface 2:349–360,
// 2009) for the audio member, and a random forest (Breiman 2001) for the all-features baseline.
//
// Deterministic: the only randomness is a SplitMix64 stream seeded by the caller, so the same data
// and seed give bit-identical models on every platform. Features are dense float rows; the caller
// guarantees finite values (RandomForest imputes NaN with training medians itself).
#pragma once

#include <cstdint>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::motion::context {

// SplitMix64 (Steele, Lea & Flood 2014): tiny, fast, fully specified.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next();
  // Uniform integer in [0, n), n > 0 (multiply-shift; bias < 2^-32 for our n).
  std::uint32_t Below(std::uint32_t n);
  double Uniform01();  // [0, 1)

 private:
  std::uint64_t state_;
};

// A dense row-major n × d matrix of features with integer class labels in [0, num_classes).
struct TrainingSet {
  int num_features = 0;
  int num_classes = 0;
  std::vector<float> x;  // n * num_features
  std::vector<int> y;    // n
  std::size_t size() const { return y.size(); }
  const float* row(std::size_t i) const { return x.data() + i * num_features; }
};

struct TreeNode {
  int feature = -1;        // -1 for a leaf
  float threshold = 0.0f;  // go left when x[feature] <= threshold
  int left = -1;
  int right = -1;
  std::vector<double> leaf;  // class distribution at a leaf (sums to 1)
  bool operator==(const TreeNode&) const = default;
};

struct TreeParams {
  int max_depth = 3;
  double min_leaf_weight = 1e-9;  // minimum total sample weight in a child (absolute)
  int min_leaf_samples = 1;
  int features_per_split = 0;     // 0 = all features (random subset otherwise)
};

struct DecisionTree {
  std::vector<TreeNode> nodes;  // nodes[0] is the root
  const std::vector<double>& Leaf(const float* row) const;
  bool operator==(const DecisionTree&) const = default;
};

// CART with weighted Gini impurity, exact thresholds (midpoints between sorted distinct values).
// `weights` has one non-negative weight per row; `rows` selects the rows to use (may repeat).
DecisionTree FitTree(const TrainingSet& data, const std::vector<double>& weights,
                     const std::vector<int>& rows, const TreeParams& params, SplitMix64& rng);

struct BoostParams {
  int rounds = 150;
  double learning_rate = 0.5;  // shrinkage ν on each round's SAMME weight
  TreeParams tree{.max_depth = 2};
  bool balanced = true;  // initial weights 1/(K n_class): every class counts the same
};

struct BoostModel {
  int num_classes = 0;
  std::vector<DecisionTree> trees;
  std::vector<double> alphas;
  // Posterior from the SAMME scores s_c = Σ_t α_t [h_t(x) = c]: p ∝ exp(s_c / (K − 1))
  // (Hastie et al.'s symmetric link).
  std::vector<double> Posterior(const float* row) const;
  bool operator==(const BoostModel&) const = default;
};

// FAILED_PRECONDITION with fewer than 2 rows or 1 class.
StatusOr<BoostModel> FitSamme(const TrainingSet& data, const BoostParams& params,
                              std::uint64_t seed);

struct ForestParams {
  int trees = 100;
  TreeParams tree{.max_depth = 14, .min_leaf_samples = 2};  // features_per_split 0 = sqrt(d)
  bool balanced = true;  // class weights 1/n_class on the bootstrap sample
};

struct ForestModel {
  int num_classes = 0;
  int num_features = 0;
  std::vector<float> medians;  // NaN replacement per feature (training medians)
  std::vector<DecisionTree> trees;
  std::vector<double> Posterior(const float* row) const;  // mean of the leaf distributions
  bool operator==(const ForestModel&) const = default;
};

StatusOr<ForestModel> FitForest(TrainingSet data, const ForestParams& params, std::uint64_t seed);

}  // namespace ambulo::motion::context
