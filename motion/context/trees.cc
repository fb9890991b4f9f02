#include "motion/context/trees.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>

namespace ambulo::motion::context {

std::uint64_t SplitMix64::Next() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint32_t SplitMix64::Below(std::uint32_t n) {
  return static_cast<std::uint32_t>(((Next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
}

double SplitMix64::Uniform01() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

const std::vector<double>& DecisionTree::Leaf(const float* row) const {
  int i = 0;
  while (nodes[i].feature >= 0) {
    i = row[nodes[i].feature] <= nodes[i].threshold ? nodes[i].left : nodes[i].right;
  }
  return nodes[i].leaf;
}

namespace {

class TreeBuilder {
 public:
  TreeBuilder(const TrainingSet& data, const std::vector<double>& weights,
              const TreeParams& params, SplitMix64& rng)
      : data_(data), w_(weights), params_(params), rng_(rng) {
    features_.resize(data.num_features);
    std::iota(features_.begin(), features_.end(), 0);
  }

  int Build(std::vector<int>& rows, int depth, DecisionTree& tree) {
    const int k = data_.num_classes;
    std::vector<double> cw(k, 0.0);
    for (int r : rows) cw[data_.y[r]] += w_[r];
    const double total = std::accumulate(cw.begin(), cw.end(), 0.0);
    const int id = static_cast<int>(tree.nodes.size());
    tree.nodes.emplace_back();
    auto make_leaf = [&] {
      TreeNode& leaf = tree.nodes[id];
      leaf.leaf = cw;
      if (total > 0) {
        for (double& v : leaf.leaf) v /= total;
      } else {
        std::fill(leaf.leaf.begin(), leaf.leaf.end(), 1.0 / k);
      }
      return id;
    };
    int nonzero = 0;
    for (double v : cw) nonzero += v > 0 ? 1 : 0;
    if (depth >= params_.max_depth || nonzero <= 1 ||
        static_cast<int>(rows.size()) < 2 * params_.min_leaf_samples) {
      return make_leaf();
    }
    double parent_sq = 0;
    for (double v : cw) parent_sq += v * v;
    const double parent_impurity = total - parent_sq / total;

    // Choose the candidate features (partial Fisher–Yates for a random subset).
    int m = params_.features_per_split;
    if (m <= 0 || m > data_.num_features) m = data_.num_features;
    if (m < data_.num_features) {
      for (int i = 0; i < m; ++i) {
        int j = i + static_cast<int>(rng_.Below(static_cast<std::uint32_t>(data_.num_features - i)));
        std::swap(features_[i], features_[j]);
      }
    }
    double best = parent_impurity - 1e-12 * std::max(1.0, total);
    int best_feature = -1;
    float best_threshold = 0.0f;
    std::vector<std::pair<float, int>> order(rows.size());
    std::vector<double> left(k);
    for (int fi = 0; fi < m; ++fi) {
      const int f = features_[fi];
      for (std::size_t i = 0; i < rows.size(); ++i) order[i] = {data_.row(rows[i])[f], rows[i]};
      std::sort(order.begin(), order.end());
      if (order.front().first == order.back().first) continue;
      std::fill(left.begin(), left.end(), 0.0);
      double wl = 0.0;
      double left_sq = 0.0;
      double right_sq = parent_sq;
      const int n = static_cast<int>(order.size());
      for (int i = 0; i + 1 < n; ++i) {
        const int r = order[i].second;
        const int c = data_.y[r];
        const double wr_c_before = cw[c] - left[c];
        left_sq += (left[c] + w_[r]) * (left[c] + w_[r]) - left[c] * left[c];
        right_sq += (wr_c_before - w_[r]) * (wr_c_before - w_[r]) - wr_c_before * wr_c_before;
        left[c] += w_[r];
        wl += w_[r];
        if (order[i].first == order[i + 1].first) continue;
        if (i + 1 < params_.min_leaf_samples || n - i - 1 < params_.min_leaf_samples) continue;
        const double wr = total - wl;
        if (wl < params_.min_leaf_weight || wr < params_.min_leaf_weight || wl <= 0 || wr <= 0) {
          continue;
        }
        const double impurity = (wl - left_sq / wl) + (wr - right_sq / wr);
        if (impurity < best) {
          best = impurity;
          best_feature = f;
          // Midpoint, computed in double and rounded so that order[i] goes left.
          float mid = static_cast<float>(0.5 * (static_cast<double>(order[i].first) +
                                                static_cast<double>(order[i + 1].first)));
          if (!(mid >= order[i].first && mid < order[i + 1].first)) mid = order[i].first;
          best_threshold = mid;
        }
      }
    }
    if (best_feature < 0) return make_leaf();
    std::vector<int> lrows;
    std::vector<int> rrows;
    for (int r : rows) {
      (data_.row(r)[best_feature] <= best_threshold ? lrows : rrows).push_back(r);
    }
    rows.clear();
    rows.shrink_to_fit();
    tree.nodes[id].feature = best_feature;
    tree.nodes[id].threshold = best_threshold;
    const int l = Build(lrows, depth + 1, tree);
    tree.nodes[id].left = l;
    const int r = Build(rrows, depth + 1, tree);
    tree.nodes[id].right = r;
    return id;
  }

 private:
  const TrainingSet& data_;
  const std::vector<double>& w_;
  const TreeParams& params_;
  SplitMix64& rng_;
  std::vector<int> features_;
};

int ArgMax(const std::vector<double>& v) {
  return static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
}

Status CheckTrainingSet(const TrainingSet& data, const char* what) {
  if (data.num_classes < 1 || data.size() < 2 || data.num_features < 1) {
    return FailedPrecondition(std::string(what) + ": need at least 2 rows, 1 feature and 1 class");
  }
  if (data.x.size() != data.size() * static_cast<std::size_t>(data.num_features)) {
    return InvalidArgument(std::string(what) + ": feature matrix size does not match");
  }
  for (int y : data.y) {
    if (y < 0 || y >= data.num_classes) return InvalidArgument(std::string(what) + ": bad label");
  }
  return Status::Ok();
}

std::vector<double> ClassWeights(const TrainingSet& data, bool balanced) {
  std::vector<double> counts(data.num_classes, 0.0);
  for (int y : data.y) counts[y] += 1;
  std::vector<double> w(data.size());
  int present = 0;
  for (double c : counts) present += c > 0 ? 1 : 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    w[i] = balanced ? 1.0 / (present * counts[data.y[i]]) : 1.0 / static_cast<double>(data.size());
  }
  return w;
}

}  // namespace

DecisionTree FitTree(const TrainingSet& data, const std::vector<double>& weights,
                     const std::vector<int>& rows, const TreeParams& params, SplitMix64& rng) {
  DecisionTree tree;
  TreeBuilder builder(data, weights, params, rng);
  std::vector<int> r = rows;
  builder.Build(r, 0, tree);
  return tree;
}

std::vector<double> BoostModel::Posterior(const float* row) const {
  std::vector<double> s(num_classes, 0.0);
  for (std::size_t t = 0; t < trees.size(); ++t) s[ArgMax(trees[t].Leaf(row))] += alphas[t];
  const double scale = num_classes > 1 ? 1.0 / (num_classes - 1) : 1.0;
  const double mx = *std::max_element(s.begin(), s.end());
  double z = 0;
  for (double& v : s) {
    v = std::exp((v - mx) * scale);
    z += v;
  }
  for (double& v : s) v /= z;
  return s;
}

StatusOr<BoostModel> FitSamme(const TrainingSet& data, const BoostParams& params,
                              std::uint64_t seed) {
  AMBULO_RETURN_IF_ERROR(CheckTrainingSet(data, "AdaBoost"));
  SplitMix64 rng(seed);
  const int k = data.num_classes;
  std::vector<double> w = ClassWeights(data, params.balanced);
  std::vector<int> rows(data.size());
  std::iota(rows.begin(), rows.end(), 0);
  BoostModel model;
  model.num_classes = k;
  std::vector<char> wrong(data.size());
  for (int t = 0; t < params.rounds; ++t) {
    DecisionTree tree = FitTree(data, w, rows, params.tree, rng);
    double err = 0, total = 0;
    for (std::size_t i = 0; i < data.size(); ++i) {
      wrong[i] = ArgMax(tree.Leaf(data.row(i))) != data.y[i];
      err += wrong[i] ? w[i] : 0.0;
      total += w[i];
    }
    err /= total;
    if (k > 1 && err >= 1.0 - 1.0 / k) {
      if (model.trees.empty()) {  // no better than chance: keep one tree so the model answers
        model.trees.push_back(std::move(tree));
        model.alphas.push_back(1.0);
      }
      break;
    }
    const double e = std::max(err, 1e-10);
    const double alpha = params.learning_rate * (std::log((1 - e) / e) + std::log(std::max(k - 1, 1)));
    model.trees.push_back(std::move(tree));
    model.alphas.push_back(alpha);
    if (err <= 1e-10) break;  // perfect fit: further rounds add nothing
    double z = 0;
    for (std::size_t i = 0; i < data.size(); ++i) {
      if (wrong[i]) w[i] *= std::exp(alpha);
      z += w[i];
    }
    for (double& v : w) v /= z;
  }
  return model;
}

std::vector<double> ForestModel::Posterior(const float* row) const {
  std::vector<float> clean(row, row + num_features);
  for (int f = 0; f < num_features; ++f) {
    if (std::isnan(clean[f])) clean[f] = medians[f];
  }
  std::vector<double> p(num_classes, 0.0);
  for (const DecisionTree& t : trees) {
    const std::vector<double>& leaf = t.Leaf(clean.data());
    for (int c = 0; c < num_classes; ++c) p[c] += leaf[c];
  }
  for (double& v : p) v /= std::max<std::size_t>(trees.size(), 1);
  return p;
}

StatusOr<ForestModel> FitForest(TrainingSet data, const ForestParams& params, std::uint64_t seed) {
  AMBULO_RETURN_IF_ERROR(CheckTrainingSet(data, "random forest"));
  ForestModel model;
  model.num_classes = data.num_classes;
  model.num_features = data.num_features;
  model.medians.assign(data.num_features, 0.0f);
  const std::size_t n = data.size();
  std::vector<float> col;
  for (int f = 0; f < data.num_features; ++f) {
    col.clear();
    for (std::size_t i = 0; i < n; ++i) {
      float v = data.row(i)[f];
      if (!std::isnan(v)) col.push_back(v);
    }
    if (!col.empty()) {
      std::nth_element(col.begin(), col.begin() + col.size() / 2, col.end());
      model.medians[f] = col[col.size() / 2];
    }
    for (std::size_t i = 0; i < n; ++i) {
      float& v = data.x[i * data.num_features + f];
      if (std::isnan(v)) v = model.medians[f];
    }
  }
  TreeParams tp = params.tree;
  if (tp.features_per_split <= 0) {
    tp.features_per_split = std::max(1, static_cast<int>(std::lround(std::sqrt(data.num_features))));
  }
  const std::vector<double> w = ClassWeights(data, params.balanced);
  SplitMix64 rng(seed);
  std::vector<int> rows(n);
  for (int t = 0; t < params.trees; ++t) {
    for (std::size_t i = 0; i < n; ++i) rows[i] = static_cast<int>(rng.Below(static_cast<std::uint32_t>(n)));
    model.trees.push_back(FitTree(data, w, rows, tp, rng));
  }
  return model;
}

}  // namespace ambulo::motion::context
