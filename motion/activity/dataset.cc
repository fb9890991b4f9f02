#include "motion/activity/dataset.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace ambulo::motion::activity {

StatusOr<std::vector<SensorInput>> SensorInputsFor(const Session& session,
                                                   std::span<const std::string> sensor_ids) {
  std::vector<SensorInput> out;
  for (const std::string& id : sensor_ids) {
    const ImuStream* imu = session.FindImu(id);
    if (imu == nullptr) {
      return FailedPrecondition("session '" + session.meta.session_id + "' has no sensor '" + id +
                      "', which the model needs");
    }
    out.push_back({id, imu->rate_hz, imu->layout.has_mag});
  }
  return out;
}

StatusOr<SessionWindows> ExtractSessionWindows(const Session& session,
                                               FeatureExtractor& extractor) {
  const std::vector<SensorInput>& sensors = extractor.sensors();
  std::vector<const ImuStream*> imus;
  double t0 = -1e300, t_end = 1e300;
  for (const SensorInput& s : sensors) {
    const ImuStream* imu = session.FindImu(s.id);
    if (imu == nullptr) {
      return FailedPrecondition("session '" + session.meta.session_id + "' has no sensor '" + s.id +
                      "', which the model needs");
    }
    if (imu->num_frames() == 0) return FailedPrecondition("sensor '" + s.id + "' has no frames");
    if (s.has_mag && !imu->layout.has_mag) {
      return FailedPrecondition("sensor '" + s.id + "' has no magnetometer");
    }
    imus.push_back(imu);
    t0 = std::max(t0, imu->t.front());
    t_end = std::min(t_end, imu->t.back());
  }
  SessionWindows out;
  const WindowParams& w = extractor.window();
  const int nf = extractor.num_features();
  std::vector<WindowSlice> slices(imus.size());
  std::vector<float> row(static_cast<std::size_t>(nf));
  for (long k = 0;; ++k) {
    const double ws = t0 + static_cast<double>(k) * w.hop_s;
    if (ws + w.length_s > t_end + 1e-9 + 1.0 / imus[0]->rate_hz) break;
    bool complete = true;
    for (std::size_t i = 0; i < imus.size() && complete; ++i) {
      const ImuStream& imu = *imus[i];
      const double period = 1.0 / imu.rate_hz;
      const auto it = std::lower_bound(imu.t.begin(), imu.t.end(), ws - 0.5 * period);
      const std::size_t first = static_cast<std::size_t>(it - imu.t.begin());
      const int frames = extractor.window_frames(static_cast<int>(i));
      if (first + static_cast<std::size_t>(frames) > imu.num_frames()) {
        complete = false;
        break;
      }
      const double span = imu.t[first + static_cast<std::size_t>(frames) - 1] - imu.t[first];
      // The first frame must be at the window start (not after a gap) and the frames must not
      // span a gap.
      if (imu.t[first] > ws + 0.5 * period || span > w.length_s + 0.5 * period) {
        complete = false;
        break;
      }
      slices[i] = {imu.frame(first), frames, imu.layout.num_channels()};
    }
    if (!complete) continue;
    Status st = extractor.Compute(slices, row);
    if (!st.ok()) {
      return InvalidArgument("window at t=" + std::to_string(ws) + " s: " + st.message());
    }
    out.features.values.insert(out.features.values.end(), row.begin(), row.end());
    ++out.features.rows;
    out.start_s.push_back(ws);
    out.end_s.push_back(ws + w.length_s);
    std::string label;
    for (const Label& l : session.labels) {
      if (l.start <= ws + 1e-6 && l.end >= ws + w.length_s - 1e-6) {
        label = l.activity;
        break;
      }
    }
    out.labels.push_back(std::move(label));
  }
  out.features.cols = nf;
  return out;
}

int Dataset::ClassIndex(std::string_view name) const {
  for (std::size_t i = 0; i < class_names.size(); ++i) {
    if (class_names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int Dataset::GroupIndex(std::string_view name) const {
  for (std::size_t i = 0; i < group_names.size(); ++i) {
    if (group_names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

Status Dataset::Append(const SessionWindows& windows, const std::vector<std::string>& names,
                       std::string_view group_name) {
  if (feature_names.empty() && x.rows == 0) {
    feature_names = names;
    x.cols = static_cast<int>(names.size());
  } else if (names != feature_names) {
    return InvalidArgument("feature names differ from the data set's");
  }
  if (windows.features.cols != x.cols && windows.features.rows > 0) {
    return InvalidArgument("feature count differs from the data set's");
  }
  int g = GroupIndex(group_name);
  if (g < 0) {
    group_names.emplace_back(group_name);
    g = static_cast<int>(group_names.size()) - 1;
  }
  const int session_index = session.empty() ? 0 : session.back() + 1;
  for (int r = 0; r < windows.features.rows; ++r) {
    const std::string& label = windows.labels[static_cast<std::size_t>(r)];
    if (label.empty()) continue;
    int c = ClassIndex(label);
    if (c < 0) {
      class_names.push_back(label);
      c = static_cast<int>(class_names.size()) - 1;
    }
    x.values.insert(x.values.end(), windows.features.row(r), windows.features.row(r) + x.cols);
    ++x.rows;
    y.push_back(c);
    group.push_back(g);
    start_s.push_back(windows.start_s[static_cast<std::size_t>(r)]);
    session.push_back(session_index);
  }
  return Status::Ok();
}

std::vector<int> Dataset::RowsOfGroup(int g) const {
  std::vector<int> rows;
  for (int r = 0; r < x.rows; ++r) {
    if (group[static_cast<std::size_t>(r)] == g) rows.push_back(r);
  }
  return rows;
}

std::vector<int> Dataset::RowsNotOfGroup(int g) const {
  std::vector<int> rows;
  for (int r = 0; r < x.rows; ++r) {
    if (group[static_cast<std::size_t>(r)] != g) rows.push_back(r);
  }
  return rows;
}

std::vector<int> SubsampleRows(const Dataset& data, std::span<const int> rows, int per_cell) {
  std::map<std::pair<int, int>, std::vector<int>> cells;
  for (int r : rows) {
    cells[{data.group[static_cast<std::size_t>(r)], data.y[static_cast<std::size_t>(r)]}]
        .push_back(r);
  }
  std::vector<int> out;
  for (auto& [key, members] : cells) {
    std::stable_sort(members.begin(), members.end(), [&](int a, int b) {
      return data.start_s[static_cast<std::size_t>(a)] < data.start_s[static_cast<std::size_t>(b)];
    });
    const int n = static_cast<int>(members.size());
    if (n <= per_cell) {
      out.insert(out.end(), members.begin(), members.end());
      continue;
    }
    for (int i = 0; i < per_cell; ++i) {
      out.push_back(members[static_cast<std::size_t>(
          (static_cast<long>(i) * n) / per_cell)]);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace ambulo::motion::activity
