#include "motion/context/baseline.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace ambulo::motion::context {

std::vector<float> BaselineFeatures(const BaselineModel& model, const std::vector<int>& audio_cols,
                                    const ContextWindow& w) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> x;
  if (model.use[static_cast<int>(MemberKind::kTime)]) {
    if (w.time) {
      const double a = 2 * std::numbers::pi * w.time->seconds_of_day / kSecondsPerDay;
      x.push_back(static_cast<float>(std::cos(a)));
      x.push_back(static_cast<float>(std::sin(a)));
    } else {
      x.insert(x.end(), {kNaN, kNaN});
    }
    if (model.use_day_of_week) {
      if (w.time && w.time->day_of_week >= 0) {
        const double a = 2 * std::numbers::pi *
                         (w.time->day_of_week + w.time->seconds_of_day / kSecondsPerDay) / 7.0;
        x.push_back(static_cast<float>(std::cos(a)));
        x.push_back(static_cast<float>(std::sin(a)));
      } else {
        x.insert(x.end(), {kNaN, kNaN});
      }
    }
  }
  if (model.use[static_cast<int>(MemberKind::kWifi)]) {
    const std::size_t base = x.size();
    x.resize(base + model.bssids.size(), w.wifi ? model.wifi_floor_dbm : kNaN);
    if (w.wifi) {
      for (const WifiReading& r : *w.wifi) {
        auto it = std::lower_bound(model.bssids.begin(), model.bssids.end(), r.bssid);
        if (it != model.bssids.end() && *it == r.bssid) {
          x[base + static_cast<std::size_t>(it - model.bssids.begin())] =
              std::max(r.rssi_dbm, model.wifi_floor_dbm);
        }
      }
    }
  }
  if (model.use[static_cast<int>(MemberKind::kAudio)]) {
    for (std::size_t j = 0; j < model.audio_names.size(); ++j) {
      x.push_back(w.audio && j < audio_cols.size() ? (*w.audio)[audio_cols[j]] : kNaN);
    }
  }
  return x;
}

StatusOr<BaselineModel> TrainBaseline(const ContextData& data, const ContextParams& params,
                                      const ForestParams& forest) {
  AMBULO_RETURN_IF_ERROR(ValidateContextData(data));
  if (data.labels.empty()) return FailedPrecondition("baseline: no labelled windows");
  BaselineModel m;
  m.use = params.use;
  m.use_day_of_week = params.time.use_day_of_week;
  m.wifi_floor_dbm = params.wifi.floor_dbm;
  m.classes = data.labels;
  std::sort(m.classes.begin(), m.classes.end());
  m.classes.erase(std::unique(m.classes.begin(), m.classes.end()), m.classes.end());
  for (const ContextWindow& w : data.windows) {
    if (!w.wifi) continue;
    for (const WifiReading& r : *w.wifi) m.bssids.push_back(r.bssid);
  }
  std::sort(m.bssids.begin(), m.bssids.end());
  m.bssids.erase(std::unique(m.bssids.begin(), m.bssids.end()), m.bssids.end());
  m.audio_names = data.audio_names;
  std::vector<int> cols(data.audio_names.size());
  for (std::size_t j = 0; j < cols.size(); ++j) cols[j] = static_cast<int>(j);
  TrainingSet set;
  set.num_classes = static_cast<int>(m.classes.size());
  for (std::size_t i = 0; i < data.windows.size(); ++i) {
    std::vector<float> x = BaselineFeatures(m, cols, data.windows[i]);
    set.num_features = static_cast<int>(x.size());
    set.x.insert(set.x.end(), x.begin(), x.end());
    set.y.push_back(static_cast<int>(
        std::lower_bound(m.classes.begin(), m.classes.end(), data.labels[i]) - m.classes.begin()));
  }
  AMBULO_ASSIGN_OR_RETURN(m.forest, FitForest(std::move(set), forest, params.seed));
  return m;
}

StatusOr<std::vector<std::string>> PredictBaseline(const BaselineModel& model,
                                                   const ContextData& data) {
  AMBULO_RETURN_IF_ERROR(ValidateContextData(data));
  std::vector<int> cols;
  for (const std::string& name : model.audio_names) {
    auto it = std::find(data.audio_names.begin(), data.audio_names.end(), name);
    if (it == data.audio_names.end()) {
      if (!data.audio_names.empty()) {
        return FailedPrecondition("baseline was trained on audio feature '" + name +
                                  "' that the data lacks");
      }
      cols.clear();
      break;
    }
    cols.push_back(static_cast<int>(it - data.audio_names.begin()));
  }
  std::vector<std::string> out;
  for (const ContextWindow& w : data.windows) {
    std::vector<float> x = BaselineFeatures(model, cols, w);
    std::vector<double> p = model.forest.Posterior(x.data());
    out.push_back(model.classes[static_cast<std::size_t>(std::max_element(p.begin(), p.end()) - p.begin())]);
  }
  return out;
}

}  // namespace ambulo::motion::context
