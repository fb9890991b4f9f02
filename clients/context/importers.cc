#include "clients/context/importers.h"

#include <lzma.h>
#include <openssl/sha.h>
#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "storage/format/session_dir.h"

namespace ambulo::cli::context {

namespace fs = std::filesystem;
using motion::InvalidArgument;
using motion::Status;
using motion::StatusOr;

namespace {

StatusOr<std::string> ReadPlain(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return motion::NotFound(file.string() + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

StatusOr<std::string> ReadGzip(const fs::path& file) {
  gzFile gz = gzopen(file.c_str(), "rb");
  if (gz == nullptr) return motion::NotFound(file.string() + ": cannot open");
  std::string out;
  char buf[1 << 16];
  int n = 0;
  while ((n = gzread(gz, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  const bool bad = n < 0;
  gzclose(gz);
  if (bad) return motion::DataLoss(file.string() + ": corrupt gzip stream");
  return out;
}

StatusOr<std::string> ReadXz(const fs::path& file) {
  AMBULO_ASSIGN_OR_RETURN(std::string packed, ReadPlain(file));
  lzma_stream strm = LZMA_STREAM_INIT;
  if (lzma_stream_decoder(&strm, UINT64_MAX, 0) != LZMA_OK) {
    return motion::Internal("liblzma: cannot start decoder");
  }
  std::string out;
  char buf[1 << 16];
  strm.next_in = reinterpret_cast<const std::uint8_t*>(packed.data());
  strm.avail_in = packed.size();
  lzma_ret ret = LZMA_OK;
  while (ret == LZMA_OK) {
    strm.next_out = reinterpret_cast<std::uint8_t*>(buf);
    strm.avail_out = sizeof buf;
    ret = lzma_code(&strm, LZMA_FINISH);
    out.append(buf, sizeof buf - strm.avail_out);
  }
  lzma_end(&strm);
  if (ret != LZMA_STREAM_END) return motion::DataLoss(file.string() + ": corrupt xz stream");
  return out;
}

std::vector<std::string_view> Split(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    std::size_t p = line.find(sep, start);
    out.push_back(line.substr(start, p == std::string_view::npos ? std::string_view::npos : p - start));
    if (p == std::string_view::npos) break;
    start = p + 1;
  }
  return out;
}

std::vector<std::string_view> Lines(std::string_view text) {
  std::vector<std::string_view> out;
  for (std::string_view l : Split(text, '\n')) {
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    if (!l.empty()) out.push_back(l);
  }
  return out;
}

// NaN for "", "nan", "NaN"; otherwise the number or an error.
bool ParseNumber(std::string_view s, double* out) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  if (s.empty() || s == "nan" || s == "NaN") {
    *out = std::nan("");
    return true;
  }
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size();
}

Status BadValue(const fs::path& file, std::size_t line, std::string_view what) {
  return InvalidArgument(file.filename().string() + ":" + std::to_string(line) + ": " +
                         std::string(what));
}

motion::SessionMeta Meta(std::string_view name, std::string patient, std::int64_t start_unix_s,
                         std::string tz) {
  motion::SessionMeta m;
  m.session_id = NameUuid(name);
  m.patient_id = std::move(patient);
  m.device_id = m.patient_id;
  m.start_time_unix_us = start_unix_s * 1000000;
  m.start_time = storage::format::FormatRfc3339(m.start_time_unix_us);
  m.timezone = std::move(tz);
  return m;
}

}  // namespace

StatusOr<std::string> ReadMaybeCompressed(const fs::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".gz") return ReadGzip(file);
  if (ext == ".xz") return ReadXz(file);
  return ReadPlain(file);
}

std::string NameUuid(std::string_view name) {
  unsigned char h[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(name.data()), name.size(), h);
  h[6] = static_cast<unsigned char>((h[6] & 0x0f) | 0x50);
  h[8] = static_cast<unsigned char>((h[8] & 0x3f) | 0x80);
  std::string out;
  char hex[3];
  for (int i = 0; i < 16; ++i) {
    if (i == 4 || i == 6 || i == 8 || i == 10) out += '-';
    std::snprintf(hex, sizeof hex, "%02x", h[i]);
    out += hex;
  }
  return out;
}

StatusOr<std::vector<ImportedSession>> ImportUciWifi(const fs::path& dir) {
  const fs::path file = dir / "wifi_localization.tsv";
  AMBULO_ASSIGN_OR_RETURN(std::string text, ReadMaybeCompressed(file));
  std::vector<std::string_view> lines = Lines(text);
  ImportedSession out;
  out.synthetic_clock = true;
  out.session.meta = Meta("uci-wifi", "uci", 946684800, "UTC");  // 2000-01-01, not a real time
  for (std::size_t i = 1; i < lines.size(); ++i) {  // line 1 is the GitHub copy's header
    std::vector<std::string_view> f = Split(lines[i], '\t');
    if (f.size() < 8) return BadValue(file, i + 1, "expected 8 TAB-separated columns");
    const double t = static_cast<double>(i - 1);
    for (int j = 0; j < 7; ++j) {
      double v = 0;
      if (!ParseNumber(f[j], &v) || !std::isfinite(v)) return BadValue(file, i + 1, "bad RSSI");
      char bssid[18];
      std::snprintf(bssid, sizeof bssid, "02:00:00:00:00:%02x", j + 1);
      out.session.wifi.push_back({t, bssid, static_cast<float>(v)});
    }
    double room = 0;
    if (!ParseNumber(f[7], &room) || room < 1 || room > 4) return BadValue(file, i + 1, "bad room");
    out.session.labels.push_back({t, t + 1.0, "unknown", "room" + std::to_string(static_cast<int>(room))});
  }
  if (out.session.labels.empty()) return motion::FailedPrecondition(file.string() + ": no rows");
  return std::vector<ImportedSession>{std::move(out)};
}

StatusOr<std::vector<ImportedSession>> ImportUjiIndoorLoc(const fs::path& dir,
                                                          std::string_view target) {
  if (target != "building" && target != "floor" && target != "building_floor") {
    return InvalidArgument("ujiindoorloc target must be building, floor or building_floor, not '" +
                           std::string(target) + "'");
  }
  fs::path file = dir / "validationData.csv.xz";
  if (!fs::exists(file)) file = dir / "validationData.csv";
  AMBULO_ASSIGN_OR_RETURN(std::string text, ReadMaybeCompressed(file));
  std::vector<std::string_view> lines = Lines(text);
  if (lines.empty()) return BadValue(file, 1, "empty file");
  std::vector<std::string_view> header = Split(lines[0], ',');
  std::map<std::string, int, std::less<>> col;
  for (std::size_t j = 0; j < header.size(); ++j) {
    std::string_view h = header[j];
    if (h.size() >= 2 && h.front() == '"') h = h.substr(1, h.size() - 2);
    col[std::string(h)] = static_cast<int>(j);
  }
  for (const char* need : {"FLOOR", "BUILDINGID", "PHONEID", "TIMESTAMP", "WAP001"}) {
    if (!col.count(need)) return BadValue(file, 1, std::string("missing column ") + need);
  }
  struct Row {
    double ts;
    int floor, building;
    std::vector<std::pair<int, float>> waps;
  };
  std::map<int, std::vector<Row>> by_phone;
  int num_waps = 0;
  for (const auto& [name, j] : col) num_waps += name.starts_with("WAP") ? 1 : 0;
  const int wap0 = col["WAP001"];
  for (std::size_t i = 1; i < lines.size(); ++i) {
    std::vector<std::string_view> f = Split(lines[i], ',');
    if (f.size() < header.size()) return BadValue(file, i + 1, "too few columns");
    Row r;
    double v = 0;
    if (!ParseNumber(f[col["TIMESTAMP"]], &r.ts) || !std::isfinite(r.ts)) return BadValue(file, i + 1, "bad TIMESTAMP");
    if (!ParseNumber(f[col["FLOOR"]], &v) || !std::isfinite(v)) return BadValue(file, i + 1, "bad FLOOR");
    r.floor = static_cast<int>(v);
    if (!ParseNumber(f[col["BUILDINGID"]], &v) || !std::isfinite(v)) return BadValue(file, i + 1, "bad BUILDINGID");
    r.building = static_cast<int>(v);
    if (!ParseNumber(f[col["PHONEID"]], &v) || !std::isfinite(v)) return BadValue(file, i + 1, "bad PHONEID");
    const int phone = static_cast<int>(v);
    for (int j = 0; j < num_waps; ++j) {
      if (!ParseNumber(f[wap0 + j], &v) || !std::isfinite(v)) return BadValue(file, i + 1, "bad RSSI");
      if (v < 100) r.waps.emplace_back(j, static_cast<float>(v));  // +100 = not detected
    }
    by_phone[phone].push_back(std::move(r));
  }
  std::vector<ImportedSession> out;
  for (auto& [phone, rows] : by_phone) {
    std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.ts < b.ts; });
    const auto start = static_cast<std::int64_t>(std::floor(rows.front().ts));
    ImportedSession s;
    s.session.meta = Meta("ujiindoorloc-phone" + std::to_string(phone), "phone" + std::to_string(phone),
                          start, "Europe/Madrid");
    double prev = -1;
    for (const Row& r : rows) {
      double t = r.ts - static_cast<double>(start);
      if (t <= prev) t = prev + 0.001;
      prev = t;
      for (auto [j, rssi] : r.waps) {
        char bssid[18];  // WAPnnn as a locally administered MAC: 02:00:00:00:0n:nn
        std::snprintf(bssid, sizeof bssid, "02:00:00:00:%02x:%02x", (j + 1) >> 8, (j + 1) & 0xff);
        s.session.wifi.push_back({t, bssid, rssi});
      }
      std::string ctx = target == "building" ? "b" + std::to_string(r.building)
                        : target == "floor"  ? "f" + std::to_string(r.floor)
                                             : "b" + std::to_string(r.building) + "_f" + std::to_string(r.floor);
      s.session.labels.push_back({t, t + 0.001, "unknown", ctx});
    }
    out.push_back(std::move(s));
  }
  return out;
}

StatusOr<std::vector<ImportedSession>> ImportExtraSensory(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 23 && name.ends_with(".features_labels.csv.gz")) files.push_back(e.path());
  }
  if (ec) return motion::NotFound(dir.string() + ": " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.empty()) return motion::NotFound(dir.string() + ": no *.features_labels.csv.gz files");
  const std::vector<std::pair<std::string, std::vector<std::string>>> contexts = {
      {"home", {"label:LOC_home"}},         {"workplace", {"label:LOC_main_workplace"}},
      {"school", {"label:AT_SCHOOL", "label:IN_CLASS"}}, {"car", {"label:IN_A_CAR"}},
      {"bus", {"label:ON_A_BUS"}},          {"gym", {"label:AT_THE_GYM"}},
      {"restaurant", {"label:FIX_restaurant"}}, {"outside", {"label:OR_outside"}}};
  const std::vector<std::pair<std::string, std::string>> activities = {
      {"lying_down", "label:LYING_DOWN"}, {"sitting", "label:SITTING"},
      {"standing", "label:OR_standing"},  {"walking", "label:FIX_walking"},
      {"running", "label:FIX_running"},   {"cycling", "label:BICYCLING"}};
  std::vector<ImportedSession> out;
  for (const fs::path& file : files) {
    AMBULO_ASSIGN_OR_RETURN(std::string text, ReadMaybeCompressed(file));
    std::vector<std::string_view> lines = Lines(text);
    if (lines.size() < 2) return BadValue(file, 1, "no rows");
    std::vector<std::string_view> header = Split(lines[0], ',');
    std::map<std::string, int, std::less<>> col;
    for (std::size_t j = 0; j < header.size(); ++j) col[std::string(header[j])] = static_cast<int>(j);
    if (!col.count("timestamp")) return BadValue(file, 1, "missing column timestamp");
    std::vector<int> audio_cols;
    motion::AudioFeatures audio;
    for (const char* stat : {"mean", "std"}) {
      for (int i = 0; i < 13; ++i) {
        const std::string src = "audio_naive:mfcc" + std::to_string(i) + ":" + stat;
        if (!col.count(src)) return BadValue(file, 1, "missing column " + src);
        audio_cols.push_back(col[src]);
        audio.names.push_back("mfcc" + std::to_string(i) + "_" + stat);
      }
    }
    auto label_on = [&](const std::vector<std::string_view>& f, const std::string& name) {
      auto it = col.find(name);
      if (it == col.end()) return false;
      double v = 0;
      return ParseNumber(f[it->second], &v) && v == 1.0;
    };
    const std::string user = file.filename().string().substr(0, file.filename().string().find('.'));
    ImportedSession s;
    double start = 0;
    std::vector<float> row(audio_cols.size());
    for (std::size_t i = 1; i < lines.size(); ++i) {
      std::vector<std::string_view> f = Split(lines[i], ',');
      if (f.size() < header.size()) return BadValue(file, i + 1, "too few columns");
      double ts = 0;
      if (!ParseNumber(f[col["timestamp"]], &ts) || !std::isfinite(ts)) {
        return BadValue(file, i + 1, "bad timestamp");
      }
      if (i == 1) {
        start = std::floor(ts);
        s.session.meta = Meta("extrasensory-" + user, user, static_cast<std::int64_t>(start),
                              "America/Los_Angeles");
      }
      const double t = ts - start;
      if (!s.session.labels.empty() && t < s.session.labels.back().start) {
        return BadValue(file, i + 1, "timestamps go backwards");
      }
      bool all = true;
      for (std::size_t j = 0; j < audio_cols.size(); ++j) {
        double v = 0;
        if (!ParseNumber(f[audio_cols[j]], &v)) return BadValue(file, i + 1, "bad audio value");
        all = all && std::isfinite(v);
        row[j] = static_cast<float>(v);
      }
      if (all && (audio.t.empty() || t > audio.t.back())) {
        audio.t.push_back(t);
        audio.values.insert(audio.values.end(), row.begin(), row.end());
      }
      std::string ctx;
      int applying = 0;
      for (const auto& [name, sources] : contexts) {
        bool on = false;
        for (const std::string& src : sources) on = on || label_on(f, src);
        if (on) {
          ++applying;
          ctx = name;
        }
      }
      if (applying != 1) continue;
      std::string act = "unknown";
      int acts = 0;
      for (const auto& [name, src] : activities) {
        if (label_on(f, src)) {
          ++acts;
          act = name;
        }
      }
      if (acts != 1) act = "unknown";
      s.session.labels.push_back({t, t + 60.0, act, ctx});
    }
    if (!audio.t.empty()) s.session.audio = std::move(audio);
    out.push_back(std::move(s));
  }
  return out;
}

Status WriteImportedSession(const ImportedSession& s, const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return motion::Internal(dir.string() + ": cannot create: " + ec.message());
  auto write = [&](const std::string& name, const std::string& text) -> Status {
    std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) return motion::Internal((dir / name).string() + ": write failed");
    return Status::Ok();
  };
  nlohmann::json meta = nlohmann::json::parse(storage::format::SessionJsonText(s.session.meta));
  if (s.synthetic_clock) meta["synthetic_clock"] = true;
  AMBULO_RETURN_IF_ERROR(write("session.json", meta.dump(2) + "\n"));
  for (const motion::ImuStream& imu : s.session.imus) {
    fs::create_directories(dir / "imu", ec);
    AMBULO_RETURN_IF_ERROR(write("imu/" + imu.sensor_id + ".csv", storage::format::ImuCsvText(imu)));
  }
  if (!s.session.wifi.empty()) {
    AMBULO_RETURN_IF_ERROR(write("wifi.csv", storage::format::WifiCsvText(s.session.wifi)));
  }
  if (s.session.audio) {
    AMBULO_RETURN_IF_ERROR(write("audio.csv", storage::format::AudioCsvText(*s.session.audio)));
  }
  if (!s.session.labels.empty()) {
    AMBULO_RETURN_IF_ERROR(write("labels.csv", storage::format::LabelsCsvText(s.session.labels)));
  }
  return Status::Ok();
}

StatusOr<ImportedSession> ReadContextSession(const fs::path& dir) {
  ImportedSession s;
  AMBULO_ASSIGN_OR_RETURN(std::string meta_text, ReadPlain(dir / "session.json"));
  nlohmann::json j = nlohmann::json::parse(meta_text, nullptr, false);
  auto meta = storage::format::ParseSessionJson(meta_text);
  if (meta.ok()) {
    s.session.meta = std::move(meta).value();
  } else if (j.is_object() && j.contains("sensors") && j["sensors"].is_array() &&
             j["sensors"].empty()) {
    // A context-only session (no IMU): ParseSessionJson insists on a sensor, so read the fields
    // context needs here. See the report: the format should allow zero IMUs for such sessions.
    auto field = [&](const char* key) -> std::string {
      return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
    };
    s.session.meta.format = field("format");
    s.session.meta.session_id = field("session_id");
    s.session.meta.patient_id = field("patient_id");
    s.session.meta.device_id = field("device_id");
    s.session.meta.start_time = field("start_time");
    s.session.meta.timezone = field("timezone").empty() ? "UTC" : field("timezone");
    if (s.session.meta.format != motion::kSessionFormatV1 || s.session.meta.patient_id.empty()) {
      return InvalidArgument((dir / "session.json").string() +
                             ": not an ambulo-session/1 file with a patient_id");
    }
    auto t = storage::format::ParseRfc3339(s.session.meta.start_time);
    if (!t.ok()) {
      return InvalidArgument((dir / "session.json").string() + ": start_time: " + t.status().message());
    }
    s.session.meta.start_time_unix_us = *t;
  } else {
    return Status(meta.status().code(), (dir / "session.json").string() + ": " + meta.status().message());
  }
  s.synthetic_clock = j.is_object() && j.value("synthetic_clock", false);
  auto prefix = [&](const Status& st, const char* file) {
    return Status(st.code(), (dir / file).string() + ": " + st.message());
  };
  if (fs::exists(dir / "wifi.csv")) {
    AMBULO_ASSIGN_OR_RETURN(std::string text, ReadPlain(dir / "wifi.csv"));
    auto w = storage::format::ParseWifiCsv(text);
    if (!w.ok()) return prefix(w.status(), "wifi.csv");
    s.session.wifi = std::move(w).value();
  }
  if (fs::exists(dir / "audio.csv")) {
    AMBULO_ASSIGN_OR_RETURN(std::string text, ReadPlain(dir / "audio.csv"));
    auto a = storage::format::ParseAudioCsv(text);
    if (!a.ok()) return prefix(a.status(), "audio.csv");
    s.session.audio = std::move(a).value();
  }
  if (fs::exists(dir / "labels.csv")) {
    AMBULO_ASSIGN_OR_RETURN(std::string text, ReadPlain(dir / "labels.csv"));
    auto l = storage::format::ParseLabelsCsv(text);
    if (!l.ok()) return prefix(l.status(), "labels.csv");
    s.session.labels = std::move(l).value();
  }
  return s;
}

}  // namespace ambulo::cli::context
