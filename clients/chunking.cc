#include "clients/chunking.h"

#include <algorithm>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <openssl/evp.h>

#include "ambulo/v1/ingest.pb.h"
#include "storage/format/proto_convert.h"

namespace ambulo::cli {
namespace {

namespace fmt = ambulo::storage::format;

std::string Serialize(const ambulo::v1::ChunkPayload& payload) {
  std::string out;
  {
    google::protobuf::io::StringOutputStream raw(&out);
    google::protobuf::io::CodedOutputStream coded(&raw);
    coded.SetSerializationDeterministic(true);
    payload.SerializeToCodedStream(&coded);
  }
  return out;
}

// Slices rows [begin, end) of a row-major vector with `width` values per row.
template <typename T>
std::vector<T> Rows(const std::vector<T>& v, std::size_t begin, std::size_t end, std::size_t width) {
  return std::vector<T>(v.begin() + static_cast<std::ptrdiff_t>(begin * width),
                        v.begin() + static_cast<std::ptrdiff_t>(end * width));
}

class Planner {
 public:
  explicit Planner(std::size_t rows) : rows_(std::max<std::size_t>(rows, 1)) {}

  void Add(std::string stream, std::size_t rows, const ambulo::v1::ChunkPayload& payload) {
    PlannedChunk c;
    c.seq = plan_.chunks.size();
    c.stream = std::move(stream);
    c.rows = rows;
    c.payload = Serialize(payload);
    c.sha256 = Sha256(c.payload);
    plan_.payload_bytes += c.payload.size();
    plan_.chunks.push_back(std::move(c));
  }

  // Calls fn(begin, end) for consecutive ranges of at most rows_ covering [0, n).
  template <typename Fn>
  void ForRanges(std::size_t n, Fn fn) const {
    for (std::size_t b = 0; b < n; b += rows_) fn(b, std::min(n, b + rows_));
  }

  ChunkPlan Take() { return std::move(plan_); }
  ChunkPlan& plan() { return plan_; }

 private:
  std::size_t rows_;
  ChunkPlan plan_;
};

}  // namespace

std::string Sha256(const std::string& data) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(data.data(), data.size(), md, &len, EVP_sha256(), nullptr);
  return std::string(reinterpret_cast<const char*>(md), len);
}

std::string Hex(const std::string& bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(bytes.size() * 2);
  for (unsigned char c : bytes) {
    out += kDigits[c >> 4];
    out += kDigits[c & 15];
  }
  return out;
}

ChunkPlan PlanChunks(const motion::Session& session, std::size_t chunk_rows) {
  Planner planner(chunk_rows);
  for (const motion::ImuStream& imu : session.imus) {
    planner.plan().imu_frames += imu.num_frames();
    const std::size_t nc = static_cast<std::size_t>(imu.layout.num_channels());
    planner.ForRanges(imu.num_frames(), [&](std::size_t b, std::size_t e) {
      motion::ImuStream part;
      part.sensor_id = imu.sensor_id;
      part.location = imu.location;
      part.rate_hz = imu.rate_hz;
      part.layout = imu.layout;
      part.t.assign(imu.t.begin() + static_cast<std::ptrdiff_t>(b),
                    imu.t.begin() + static_cast<std::ptrdiff_t>(e));
      part.data = Rows(imu.data, b, e, nc);
      ambulo::v1::ChunkPayload p;
      *p.mutable_imu() = fmt::ToProto(part);
      planner.Add("imu/" + imu.sensor_id, e - b, p);
    });
  }
  planner.ForRanges(session.wifi.size(), [&](std::size_t b, std::size_t e) {
    ambulo::v1::ChunkPayload p;
    *p.mutable_wifi() = fmt::ToProto(Rows(session.wifi, b, e, 1));
    planner.Add("wifi", e - b, p);
  });
  if (session.audio) {
    const motion::AudioFeatures& a = *session.audio;
    planner.ForRanges(a.t.size(), [&](std::size_t b, std::size_t e) {
      motion::AudioFeatures part;
      part.names = a.names;
      part.t = Rows(a.t, b, e, 1);
      part.values = Rows(a.values, b, e, a.names.size());
      ambulo::v1::ChunkPayload p;
      *p.mutable_audio() = fmt::ToProto(part);
      planner.Add("audio", e - b, p);
    });
  }
  planner.ForRanges(session.skeleton.size(), [&](std::size_t b, std::size_t e) {
    ambulo::v1::ChunkPayload p;
    *p.mutable_skeleton() = fmt::ToProto(Rows(session.skeleton, b, e, 1));
    planner.Add("skeleton", e - b, p);
  });
  planner.ForRanges(session.hand.size(), [&](std::size_t b, std::size_t e) {
    ambulo::v1::ChunkPayload p;
    *p.mutable_hand() = fmt::ToProto(Rows(session.hand, b, e, 1));
    planner.Add("hand", e - b, p);
  });
  planner.ForRanges(session.labels.size(), [&](std::size_t b, std::size_t e) {
    ambulo::v1::ChunkPayload p;
    for (std::size_t i = b; i < e; ++i) *p.mutable_labels()->add_labels() = fmt::ToProto(session.labels[i]);
    planner.Add("labels", e - b, p);
  });
  return planner.Take();
}

}  // namespace ambulo::cli
