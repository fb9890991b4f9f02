#include "motion/activity/stream.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace ambulo::motion::activity {

StatusOr<StreamingWindows> StreamingWindows::Create(FeatureExtractor extractor,
                                                    std::vector<int> strides) {
  const std::size_t n = extractor.sensors().size();
  if (strides.size() != n) return InvalidArgument("one stride per sensor is needed");
  std::vector<Buffer> buffers(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int need = extractor.sensors()[i].has_mag ? 9 : 6;
    if (strides[i] < need) {
      return InvalidArgument("sensor '" + extractor.sensors()[i].id + "': frames of " +
                             std::to_string(strides[i]) + " values are too short");
    }
    buffers[i].stride = strides[i];
  }
  return StreamingWindows(std::move(extractor), std::move(buffers));
}

StreamingWindows::StreamingWindows(FeatureExtractor extractor, std::vector<Buffer> buffers)
    : extractor_(std::move(extractor)), buffers_(std::move(buffers)) {
  slices_.resize(buffers_.size());
  row_.resize(static_cast<std::size_t>(extractor_.num_features()));
}

Status StreamingWindows::Push(int sensor, std::span<const double> t, std::span<const float> values) {
  if (sensor < 0 || sensor >= static_cast<int>(buffers_.size())) {
    return InvalidArgument("unknown sensor index " + std::to_string(sensor));
  }
  Buffer& b = buffers_[static_cast<std::size_t>(sensor)];
  const std::string& id = extractor_.sensors()[static_cast<std::size_t>(sensor)].id;
  if (values.size() != t.size() * static_cast<std::size_t>(b.stride)) {
    return InvalidArgument("sensor '" + id + "': " + std::to_string(values.size()) + " values for " +
                           std::to_string(t.size()) + " frames of " + std::to_string(b.stride));
  }
  double last = b.t.empty() ? -1e300 : b.t.back();
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i])) return InvalidArgument("sensor '" + id + "': t is not finite");
    if (t[i] < last) {
      return InvalidArgument("sensor '" + id + "': t decreases at t=" + std::to_string(t[i]) +
                             " s (frames must arrive in time order)");
    }
    last = t[i];
  }
  if (t.empty()) return Status::Ok();
  if (!b.any) {
    b.any = true;
    b.first_t = t[0];
  }
  b.t.insert(b.t.end(), t.begin(), t.end());
  b.values.insert(b.values.end(), values.begin(), values.end());
  return Status::Ok();
}

std::size_t StreamingWindows::buffered_frames() const {
  std::size_t n = 0;
  for (const Buffer& b : buffers_) n += b.t.size() - b.begin;
  return n;
}

void StreamingWindows::DropBefore(double t_needed) {
  for (std::size_t i = 0; i < buffers_.size(); ++i) {
    Buffer& b = buffers_[i];
    const double period = 1.0 / extractor_.sensors()[i].rate_hz;
    const double keep_from = t_needed - 0.5 * period;
    // Keep the last frame at least, so that time order can still be checked.
    while (b.begin + 1 < b.t.size() && b.t[b.begin] < keep_from) ++b.begin;
    if (b.begin > 4096 && b.begin * 2 > b.t.size()) {
      b.t.erase(b.t.begin(), b.t.begin() + static_cast<std::ptrdiff_t>(b.begin));
      b.values.erase(b.values.begin(),
                     b.values.begin() + static_cast<std::ptrdiff_t>(b.begin * static_cast<std::size_t>(b.stride)));
      b.begin = 0;
    }
  }
}

Status StreamingWindows::Poll(bool end_of_stream, const EmitFn& emit) {
  if (done_) return Status::Ok();
  double t0 = -1e300, t_end = 1e300;
  for (std::size_t i = 0; i < buffers_.size(); ++i) {
    const Buffer& b = buffers_[i];
    if (!b.any) {
      if (end_of_stream) {
        done_ = true;
        return FailedPrecondition("sensor '" + extractor_.sensors()[i].id + "' has no frames");
      }
      return Status::Ok();
    }
    t0 = std::max(t0, b.first_t);
    t_end = std::min(t_end, b.t.back());
  }
  const WindowParams& w = extractor_.window();
  const double rate0 = extractor_.sensors()[0].rate_hz;
  for (;; ++next_window_) {
    const double ws = t0 + static_cast<double>(next_window_) * w.hop_s;
    // The batch extraction stops at the first window past the common end of the streams.
    if (ws + w.length_s > t_end + 1e-9 + 1.0 / rate0) {
      if (end_of_stream) done_ = true;
      return Status::Ok();
    }
    bool complete = true, decided = true;
    for (std::size_t i = 0; i < buffers_.size(); ++i) {
      const Buffer& b = buffers_[i];
      const double period = 1.0 / extractor_.sensors()[i].rate_hz;
      const auto it = std::lower_bound(b.t.begin() + static_cast<std::ptrdiff_t>(b.begin), b.t.end(),
                                       ws - 0.5 * period);
      const std::size_t first = static_cast<std::size_t>(it - b.t.begin());
      const std::size_t frames = static_cast<std::size_t>(extractor_.window_frames(static_cast<int>(i)));
      if (first + frames > b.t.size()) {
        decided = false;  // unless another sensor already shows a gap
        continue;
      }
      if (b.t[first] > ws + 0.5 * period || b.t[first + frames - 1] - b.t[first] > w.length_s + 0.5 * period) {
        complete = false;
        break;
      }
      slices_[i] = {b.values.data() + first * static_cast<std::size_t>(b.stride),
                    static_cast<int>(frames), b.stride};
    }
    if (complete && !decided) {
      if (!end_of_stream) return Status::Ok();
      complete = false;
    }
    if (complete) {
      Status st = extractor_.Compute(slices_, row_);
      if (!st.ok()) {
        done_ = true;
        return InvalidArgument("window at t=" + std::to_string(ws) + " s: " + st.message());
      }
      emit(ws, ws + w.length_s, row_);
      ++emitted_;
    }
    DropBefore(t0 + static_cast<double>(next_window_ + 1) * w.hop_s);
  }
}

}  // namespace ambulo::motion::activity
