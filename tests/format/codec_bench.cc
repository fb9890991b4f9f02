// Chunk codec benchmark (not a test): encode/decode throughput in IMU frames/s on one core and
// stored bytes per frame, beside plain zstd (same level) of the raw bytes of the same chunks,
// measured in the same run. Usage: codec_bench [frames_per_chunk] [chunks]
#include <zstd.h>

#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "storage/format/chunk_codec.h"
#include "storage/format/proto_convert.h"
#include "storage/format/session_dir.h"
#include "tests/format/imu_testdata.h"

namespace {

using ambulo::storage::format::DecodeChunk;
using ambulo::storage::format::EncodeChunk;
using ambulo::storage::format::testdata::ImuSimOptions;
using ambulo::storage::format::testdata::RealisticImuBlock;
// CPU time of this thread: the machine is shared, and wall time would mostly measure the other
// processes; thread CPU time is what one core spends on the work.
struct Clock {
  using time_point = double;
  static double now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
};

double Seconds(double a, double b) { return b - a; }

struct Result {
  double encode_s = 0, decode_s = 0, bytes = 0;
  double base_encode_s = 0, base_decode_s = 0, base_bytes = 0;
  bool exact = true;
};

int Run(const char* name, ImuSimOptions opt, std::size_t chunks, bool print = true) {
  std::vector<ambulo::v1::ChunkPayload> payloads(chunks);
  const std::size_t frames_per_chunk = opt.frames;
  for (std::size_t c = 0; c < chunks; ++c) {
    opt.t0 = static_cast<double>(c * frames_per_chunk) / opt.rate_hz;
    opt.seed = 1000 + c;
    *payloads[c].mutable_imu() = RealisticImuBlock(opt);
  }
  const int nc = payloads[0].imu().values_size() / payloads[0].imu().t_size();
  Result r;
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  ZSTD_DCtx* dctx = ZSTD_createDCtx();
  ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, 3);
  std::vector<char> raw, comp, back;
  for (const auto& p : payloads) {
    // Ours.
    auto t0 = Clock::now();
    auto enc = EncodeChunk(p);
    auto t1 = Clock::now();
    if (!enc.ok()) {
      std::fprintf(stderr, "encode failed: %s\n", enc.status().ToString().c_str());
      return 1;
    }
    auto dec = DecodeChunk(*enc);
    auto t2 = Clock::now();
    if (!dec.ok()) {
      std::fprintf(stderr, "decode failed: %s\n", dec.status().ToString().c_str());
      return 1;
    }
    r.exact = r.exact && dec->SerializeAsString() == p.SerializeAsString();
    r.encode_s += Seconds(t0, t1);
    r.decode_s += Seconds(t1, t2);
    r.bytes += static_cast<double>(enc->size());

    // Baseline: zstd of the raw bytes (float64 t, then float32 values).
    const auto& b = p.imu();
    const std::size_t tb = static_cast<std::size_t>(b.t_size()) * 8;
    const std::size_t vb = static_cast<std::size_t>(b.values_size()) * 4;
    raw.resize(tb + vb);
    t0 = Clock::now();
    std::memcpy(raw.data(), b.t().data(), tb);
    std::memcpy(raw.data() + tb, b.values().data(), vb);
    comp.resize(ZSTD_compressBound(raw.size()));
    const std::size_t cs = ZSTD_compress2(cctx, comp.data(), comp.size(), raw.data(), raw.size());
    t1 = Clock::now();
    back.resize(raw.size());
    const std::size_t ds = ZSTD_decompressDCtx(dctx, back.data(), back.size(), comp.data(), cs);
    t2 = Clock::now();
    if (ZSTD_isError(cs) || ZSTD_isError(ds) || ds != raw.size()) return 1;
    r.base_encode_s += Seconds(t0, t1);
    r.base_decode_s += Seconds(t1, t2);
    r.base_bytes += static_cast<double>(cs);
  }
  ZSTD_freeCCtx(cctx);
  ZSTD_freeDCtx(dctx);
  if (!print) return r.exact ? 0 : 1;
  const double frames = static_cast<double>(frames_per_chunk * chunks);
  const double raw32 = (1.0 + nc) * 4.0;
  std::printf(
      "%-28s ch=%2d  codec: %6.2f B/frame (%4.1f%% of raw f32 %2.0f B)  enc %6.1f M/s  dec %6.1f M/s  "
      "enc+dec %6.1f M/s  exact=%s\n",
      name, nc, r.bytes / frames, 100.0 * r.bytes / frames / raw32, raw32, frames / r.encode_s / 1e6,
      frames / r.decode_s / 1e6, frames / (r.encode_s + r.decode_s) / 1e6, r.exact ? "yes" : "NO");
  std::printf(
      "%-28s        zstd-3 raw: %6.2f B/frame  enc %6.1f M/s  dec %6.1f M/s  enc+dec %6.1f M/s  "
      "-> codec is %.2fx smaller, %.2fx the enc+dec speed\n",
      "", r.base_bytes / frames, frames / r.base_encode_s / 1e6, frames / r.base_decode_s / 1e6,
      frames / (r.base_encode_s + r.base_decode_s) / 1e6, r.base_bytes / r.bytes,
      (r.base_encode_s + r.base_decode_s) / (r.encode_s + r.decode_s));
  return r.exact ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t frames = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 10000;
  const std::size_t chunks = argc > 2 ? std::strtoul(argv[2], nullptr, 10) : 100;
  std::printf("chunks of %zu frames x %zu chunks per case, one thread, rates in thread CPU time\n", frames, chunks);
  int rc = 0;
  ImuSimOptions o;
  o.frames = frames;
  rc |= Run("warm-up", o, 3, false);  // first-touch page faults and buffer growth
  rc |= Run("acc+gyro 100Hz regular", o, chunks);
  ImuSimOptions j = o;
  j.jitter = true;
  rc |= Run("acc+gyro 100Hz jittered", j, chunks);
  ImuSimOptions f = o;
  f.float_step = true;
  rc |= Run("acc+gyro float-step", f, chunks);
  ImuSimOptions m = o;
  m.has_mag = true;
  rc |= Run("acc+gyro+mag", m, chunks);
  ImuSimOptions q = m;
  q.has_quat = true;
  rc |= Run("acc+gyro+mag+quat", q, chunks);
  // CSV reader and writer on the same kind of data, for scale.
  ImuSimOptions c = o;
  c.frames = 200000;
  auto imu = ambulo::storage::format::FromProto(RealisticImuBlock(c), "right_wrist", 100.0);
  if (!imu.ok()) return 1;
  double t0 = Clock::now();
  const std::string text = ambulo::storage::format::ImuCsvText(*imu);
  double t1 = Clock::now();
  auto back = ambulo::storage::format::ParseImuCsv(text, "imu/right_wrist.csv");
  double t2 = Clock::now();
  if (!back.ok() || back->t != imu->t || back->data != imu->data) return 1;
  std::printf("imu csv (6 ch, %zu frames, %.1f B/frame): write %.2f M frames/s, parse %.2f M frames/s\n",
              c.frames, static_cast<double>(text.size()) / static_cast<double>(c.frames),
              static_cast<double>(c.frames) / (t1 - t0) / 1e6, static_cast<double>(c.frames) / (t2 - t1) / 1e6);
  return rc;
}
