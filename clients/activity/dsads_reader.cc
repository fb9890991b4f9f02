#include "clients/activity/dsads_reader.h"

#include <lzma.h>

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>

#include "motion/activity/dsads.h"

namespace ambulo::cli::activity {

using motion::InvalidArgument;
using motion::Status;
using motion::StatusOr;

motion::StatusOr<std::string> ReadXzFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return motion::NotFound("cannot open " + path.string());
  std::string compressed((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  lzma_stream strm = LZMA_STREAM_INIT;
  if (lzma_stream_decoder(&strm, UINT64_MAX, LZMA_CONCATENATED) != LZMA_OK) {
    return motion::Internal("lzma decoder init failed");
  }
  std::string out;
  std::vector<std::uint8_t> buf(1 << 20);
  strm.next_in = reinterpret_cast<const std::uint8_t*>(compressed.data());
  strm.avail_in = compressed.size();
  lzma_ret ret = LZMA_OK;
  while (ret == LZMA_OK) {
    strm.next_out = buf.data();
    strm.avail_out = buf.size();
    ret = lzma_code(&strm, LZMA_FINISH);
    out.append(reinterpret_cast<const char*>(buf.data()), buf.size() - strm.avail_out);
  }
  lzma_end(&strm);
  if (ret != LZMA_STREAM_END) {
    return motion::DataLoss(path.string() + ": xz data is corrupt (lzma code " +
                            std::to_string(static_cast<int>(ret)) + ")");
  }
  return out;
}

std::string NameUuid(std::string_view name) {
  std::uint64_t h1 = 1469598103934665603ull, h2 = 1099511628211ull * 7919ull;
  for (char c : name) {
    h1 = (h1 ^ static_cast<unsigned char>(c)) * 1099511628211ull;
    h2 = (h2 ^ static_cast<unsigned char>(c)) * 14029467366897019727ull;
  }
  h1 = (h1 & 0xffffffffffff0fffull) | 0x0000000000008000ull;  // version nibble 8
  h2 = (h2 & 0x3fffffffffffffffull) | 0x8000000000000000ull;  // RFC 4122 variant
  char s[40];
  std::snprintf(s, sizeof s, "%08x-%04x-%04x-%04x-%012llx",
                static_cast<unsigned>(h1 >> 32), static_cast<unsigned>((h1 >> 16) & 0xffff),
                static_cast<unsigned>(h1 & 0xffff), static_cast<unsigned>(h2 >> 48),
                static_cast<unsigned long long>(h2 & 0xffffffffffffull));
  return s;
}

motion::StatusOr<std::vector<motion::Session>> ParseDsadsSubject(std::string_view text,
                                                                 std::string_view subject) {
  const auto& names = motion::activity::DsadsActivityNames();
  const auto& units = motion::activity::DsadsUnits();
  constexpr int kValues = 45;
  struct Rec {
    std::vector<float> frames[5];  // per unit: 9 floats per frame
    std::vector<int> segment;
  };
  std::map<int, Rec> by_activity;
  std::size_t pos = text.find('\n');
  if (pos == std::string_view::npos) return InvalidArgument("DSADS file has no header line");
  if (text.substr(0, 8) != "activity") return InvalidArgument("DSADS header does not start with 'activity'");
  int line = 1;
  ++pos;
  double values[kValues + 2];
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    ++line;
    const char* p = text.data() + pos;
    const char* e = text.data() + end;
    if (p == e) {
      pos = end + 1;
      continue;
    }
    for (int i = 0; i < kValues + 2; ++i) {
      auto [next, ec] = std::from_chars(p, e, values[i]);
      if (ec != std::errc() || (i < kValues + 1 && (next == e || *next != ','))) {
        return InvalidArgument("DSADS line " + std::to_string(line) + ": column " +
                               std::to_string(i + 1) + " is not a number");
      }
      p = next + 1;
    }
    const int act = static_cast<int>(values[0]);
    if (act < 1 || act > 19) {
      return InvalidArgument("DSADS line " + std::to_string(line) + ": unknown activity id " +
                             std::to_string(act));
    }
    Rec& rec = by_activity[act];
    rec.segment.push_back(static_cast<int>(values[1]));
    for (int u = 0; u < 5; ++u) {
      const double* v = values + 2 + u * 9;
      for (int k = 0; k < 9; ++k) {
        const double scale = k >= 6 ? kDsadsMagScaleUt : 1.0;
        rec.frames[u].push_back(static_cast<float>(v[k] * scale));
      }
    }
    pos = end + 1;
  }
  std::vector<motion::Session> sessions;
  for (auto& [act, rec] : by_activity) {
    motion::Session s;
    const std::string activity(names[static_cast<std::size_t>(act - 1)]);
    const std::string name = "dsads/" + std::string(subject) + "/" + activity;
    s.meta.session_id = NameUuid(name);
    s.meta.patient_id = std::string(subject);
    s.meta.device_id = "dsads-xsens-mtx";
    s.meta.start_time = "2000-01-01T00:00:00Z";
    s.meta.start_time_unix_us = 946684800LL * 1000000LL;
    s.meta.timezone = "UTC";
    const std::size_t n = rec.segment.size();
    std::vector<double> t(n);
    // Rows are in time order within a segment; segments are consecutive 5-s parts.
    std::map<int, int> row_in_segment;
    for (std::size_t i = 0; i < n; ++i) {
      const int seg = rec.segment[i];
      const int k = row_in_segment[seg]++;
      t[i] = (seg - 1) * 5.0 + k / motion::activity::kDsadsRateHz;
    }
    std::vector<std::size_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return t[a] < t[b]; });
    for (int u = 0; u < 5; ++u) {
      motion::ImuStream imu;
      imu.sensor_id = std::string(units[static_cast<std::size_t>(u)].location);
      imu.location = imu.sensor_id;
      imu.rate_hz = motion::activity::kDsadsRateHz;
      imu.layout.has_mag = true;
      imu.t.reserve(n);
      imu.data.reserve(n * 9);
      for (std::size_t i : order) {
        imu.t.push_back(t[i]);
        imu.data.insert(imu.data.end(), rec.frames[u].begin() + static_cast<std::ptrdiff_t>(i * 9),
                        rec.frames[u].begin() + static_cast<std::ptrdiff_t>(i * 9 + 9));
      }
      s.meta.sensors.push_back({imu.sensor_id, imu.location, imu.rate_hz, "imu/" + imu.sensor_id + ".csv"});
      s.imus.push_back(std::move(imu));
    }
    const double duration = s.imus[0].t.back() + 1.0 / motion::activity::kDsadsRateHz;
    s.labels.push_back({0.0, duration, activity, ""});
    sessions.push_back(std::move(s));
  }
  return sessions;
}

motion::StatusOr<std::vector<motion::Session>> ReadDsadsDir(const std::filesystem::path& dir,
                                                            const std::vector<std::string>& subjects) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return motion::NotFound(dir.string() + " is not a directory");
  std::vector<std::pair<int, std::filesystem::path>> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string fname = entry.path().filename().string();
    if (fname.rfind("dsads_p", 0) != 0 || fname.size() < 15 ||
        fname.substr(fname.size() - 7) != ".csv.xz") {
      continue;
    }
    const std::string subject = fname.substr(6, fname.size() - 6 - 7);
    if (!subjects.empty() && std::find(subjects.begin(), subjects.end(), subject) == subjects.end()) {
      continue;
    }
    files.push_back({std::atoi(subject.c_str() + 1), entry.path()});
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) return motion::NotFound("no dsads_p*.csv.xz files in " + dir.string());
  std::vector<motion::Session> all;
  for (const auto& [num, path] : files) {
    AMBULO_ASSIGN_OR_RETURN(std::string text, ReadXzFile(path));
    AMBULO_ASSIGN_OR_RETURN(std::vector<motion::Session> sessions,
                            ParseDsadsSubject(text, "p" + std::to_string(num)));
    for (motion::Session& s : sessions) all.push_back(std::move(s));
  }
  return all;
}

}  // namespace ambulo::cli::activity
