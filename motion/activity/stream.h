// The real-time moving-window queue (thesis ch. 2, the Android app's queue): IMU frames arrive
// per sensor in time order, and each window is emitted as soon as the data decide it.
//
// The windows are exactly those of ExtractSessionWindows on the whole recording (same starts,
// same frames, same features): a window starting at t0 + k·hop (t0 = the latest first timestamp
// of the sensors) is emitted once every sensor holds its window_frames frames from the first frame
// at or after start − half a period, and skipped when that frame is more than half a period after
// the start or the frames span more than the window plus half a period (a gap). The stream ends where the batch extraction would stop. Frames that
// no later window can use are dropped, so memory stays bounded by about one window per sensor.
//
// Not thread-safe; allocation happens only when frames are appended.
#pragma once

#include <functional>
#include <span>
#include <vector>

#include "motion/activity/features.h"
#include "motion/core/status.h"

namespace ambulo::motion::activity {

class StreamingWindows {
 public:
  // `extractor` defines the sensors (extractor.sensors() order), their rates and the window;
  // `strides[i]` is the number of floats per frame of sensor i (its ImuLayout::num_channels()).
  static StatusOr<StreamingWindows> Create(FeatureExtractor extractor, std::vector<int> strides);

  // Appends frames of sensor `sensor` (index into extractor().sensors()): t.size() frames of
  // strides[sensor] floats. Timestamps must be finite and non-decreasing, also across calls.
  Status Push(int sensor, std::span<const double> t, std::span<const float> values);

  // Emits every window decided by the frames so far (all remaining ones when `end_of_stream`),
  // in time order: emit(start_s, end_s, features). A non-finite value inside a window →
  // InvalidArgument naming the window time; at the end of the stream a sensor without frames →
  // FailedPrecondition.
  using EmitFn = std::function<void(double start_s, double end_s, std::span<const float> features)>;
  Status Poll(bool end_of_stream, const EmitFn& emit);

  const FeatureExtractor& extractor() const { return extractor_; }
  long windows_emitted() const { return emitted_; }
  // Frames currently buffered over all sensors (for tests of the bound).
  std::size_t buffered_frames() const;

 private:
  struct Buffer {
    int stride = 0;
    std::vector<double> t;
    std::vector<float> values;
    std::size_t begin = 0;  // first live frame
    double first_t = 0;
    bool any = false;
  };
  StreamingWindows(FeatureExtractor extractor, std::vector<Buffer> buffers);
  void DropBefore(double t_needed);

  FeatureExtractor extractor_;
  std::vector<Buffer> buffers_;
  std::vector<WindowSlice> slices_;
  std::vector<float> row_;
  long next_window_ = 0;
  long emitted_ = 0;
  bool done_ = false;
};

}  // namespace ambulo::motion::activity
