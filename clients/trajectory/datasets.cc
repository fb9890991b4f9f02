#include "clients/trajectory/datasets.h"

#include <lzma.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string_view>

#include "storage/format/session_dir.h"

namespace ambulo::cli::trajectory {
namespace {

namespace fs = std::filesystem;
using motion::Status;
using motion::StatusOr;

StatusOr<std::string> DecompressXz(const std::string& in, const fs::path& file) {
  lzma_stream strm = LZMA_STREAM_INIT;
  if (lzma_stream_decoder(&strm, UINT64_MAX, LZMA_CONCATENATED) != LZMA_OK) {
    return motion::Internal("lzma decoder init failed");
  }
  std::string out;
  std::vector<std::uint8_t> buf(1 << 16);
  strm.next_in = reinterpret_cast<const std::uint8_t*>(in.data());
  strm.avail_in = in.size();
  lzma_ret ret = LZMA_OK;
  while (true) {
    strm.next_out = buf.data();
    strm.avail_out = buf.size();
    ret = lzma_code(&strm, LZMA_FINISH);
    out.append(reinterpret_cast<const char*>(buf.data()), buf.size() - strm.avail_out);
    if (ret == LZMA_STREAM_END) break;
    if (ret != LZMA_OK) {
      lzma_end(&strm);
      return motion::DataLoss(file.string() + ": xz decoding failed (code " +
                              std::to_string(static_cast<int>(ret)) + ")");
    }
  }
  lzma_end(&strm);
  return out;
}

// Splits `text` into lines (without '\n' / '\r').
std::vector<std::string_view> Lines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!line.empty()) lines.push_back(line);
    pos = end + 1;
  }
  return lines;
}

// Parses the comma-separated numbers of one line ("nan" allowed).
Status ParseNumbers(std::string_view line, std::vector<double>& out, const fs::path& file,
                    std::size_t line_no) {
  out.clear();
  std::size_t pos = 0;
  std::string cell;
  while (pos <= line.size()) {
    std::size_t end = line.find(',', pos);
    if (end == std::string_view::npos) end = line.size();
    cell.assign(line.substr(pos, end - pos));
    char* stop = nullptr;
    const double v = std::strtod(cell.c_str(), &stop);
    if (cell.empty() || stop != cell.c_str() + cell.size()) {
      return motion::InvalidArgument(file.string() + ":" + std::to_string(line_no) +
                                     ": column " + std::to_string(out.size() + 1) +
                                     ": not a number: '" + cell + "'");
    }
    out.push_back(v);
    pos = end + 1;
  }
  return Status::Ok();
}

std::string Stem(const fs::path& file) {
  std::string name = file.filename().string();
  for (std::string_view suffix : {".xz", ".csv"}) {
    if (name.size() > suffix.size() && name.ends_with(suffix)) {
      name.resize(name.size() - suffix.size());
    }
  }
  return name;
}

}  // namespace

StatusOr<std::string> ReadFileMaybeXz(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return motion::NotFound("cannot open " + file.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string bytes = ss.str();
  if (file.extension() == ".xz") return DecompressXz(bytes, file);
  return bytes;
}

StatusOr<BroadTrial> ReadBroadTrial(const fs::path& file) {
  AMBULO_ASSIGN_OR_RETURN(std::string text, ReadFileMaybeXz(file));
  const std::vector<std::string_view> lines = Lines(text);
  if (lines.size() < 2) return motion::InvalidArgument(file.string() + ": no data rows");
  const std::string_view expected =
      "imu_acc_x,imu_acc_y,imu_acc_z,imu_gyr_x,imu_gyr_y,imu_gyr_z,imu_mag_x,imu_mag_y,"
      "imu_mag_z,opt_quat_w,opt_quat_x,opt_quat_y,opt_quat_z,opt_pos_x,opt_pos_y,opt_pos_z,"
      "movement";
  if (lines[0] != expected) {
    return motion::InvalidArgument(file.string() + ":1: unexpected header (not a BROAD trial)");
  }
  BroadTrial trial;
  trial.name = Stem(file);
  motion::ImuStream& imu = trial.imu;
  imu.sensor_id = "imu";
  imu.location = "right_wrist";
  imu.rate_hz = kBroadRateHz;
  imu.layout.has_mag = true;
  const std::size_t n = lines.size() - 1;
  imu.t.reserve(n);
  imu.data.reserve(n * 9);
  trial.reference.reserve(n);
  trial.position_m.reserve(n);
  trial.movement.reserve(n);
  std::vector<double> v;
  for (std::size_t i = 0; i < n; ++i) {
    AMBULO_RETURN_IF_ERROR(ParseNumbers(lines[i + 1], v, file, i + 2));
    if (v.size() != 17) {
      return motion::InvalidArgument(file.string() + ":" + std::to_string(i + 2) + ": expected " +
                                     "17 columns, got " + std::to_string(v.size()));
    }
    imu.t.push_back(static_cast<double>(i) / kBroadRateHz);
    for (int c = 0; c < 9; ++c) imu.data.push_back(static_cast<float>(v[static_cast<std::size_t>(c)]));
    trial.reference.emplace_back(v[9], v[10], v[11], v[12]);
    trial.position_m.emplace_back(v[13], v[14], v[15]);
    trial.movement.push_back(v[16] != 0.0 ? 1 : 0);
  }
  return trial;
}

StatusOr<std::vector<fs::path>> ListBroadTrials(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return motion::NotFound(dir.string() + " is not a directory");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 3 && std::isdigit(static_cast<unsigned char>(name[0])) &&
        std::isdigit(static_cast<unsigned char>(name[1])) && name[2] == '_' &&
        (name.ends_with(".csv") || name.ends_with(".csv.xz"))) {
      files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) return motion::NotFound(dir.string() + ": no BROAD trial files (NN_*.csv.xz)");
  return files;
}

StatusOr<motion::ImuStream> ReadXioWalk(const fs::path& file) {
  AMBULO_ASSIGN_OR_RETURN(std::string text, ReadFileMaybeXz(file));
  const std::vector<std::string_view> lines = Lines(text);
  if (lines.size() < 2) return motion::InvalidArgument(file.string() + ": no data rows");
  if (!lines[0].starts_with("Time (s),Gyroscope X (deg/s)")) {
    return motion::InvalidArgument(file.string() + ":1: unexpected header (not an x-io CSV)");
  }
  motion::ImuStream imu;
  imu.sensor_id = "foot";
  imu.location = "right_foot";
  imu.rate_hz = 400.0;
  constexpr double kDeg = std::numbers::pi / 180.0;
  std::vector<double> v;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    AMBULO_RETURN_IF_ERROR(ParseNumbers(lines[i], v, file, i + 1));
    if (v.size() < 7) {
      return motion::InvalidArgument(file.string() + ":" + std::to_string(i + 1) +
                                     ": expected 7 columns");
    }
    imu.t.push_back(v[0]);
    for (int c = 0; c < 3; ++c) {
      imu.data.push_back(static_cast<float>(v[static_cast<std::size_t>(4 + c)] * motion::kStandardGravity));
    }
    for (int c = 0; c < 3; ++c) imu.data.push_back(static_cast<float>(v[static_cast<std::size_t>(1 + c)] * kDeg));
  }
  return imu;
}

motion::Session BroadSession(const BroadTrial& trial) {
  motion::Session s;
  s.meta.session_id = "";
  s.meta.patient_id = "broad";
  s.meta.device_id = "myon-aktos-t";
  s.meta.start_time = "2021-01-01T00:00:00Z";
  s.meta.start_time_unix_us = 1609459200000000LL;
  s.meta.timezone = "Europe/Berlin";
  motion::SensorInfo info;
  info.id = trial.imu.sensor_id;
  info.location = trial.imu.location;
  info.rate_hz = trial.imu.rate_hz;
  info.file = "imu/" + info.id + ".csv";
  s.meta.sensors.push_back(info);
  s.imus.push_back(trial.imu);
  return s;
}

Status WriteBroadReference(const BroadTrial& trial, const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir / "reference", ec);
  if (ec) return motion::Internal("cannot create " + (dir / "reference").string());
  std::ofstream out(dir / "reference" / "orientation.csv", std::ios::trunc);
  if (!out) return motion::Internal("cannot write reference/orientation.csv in " + dir.string());
  out << "t,qw,qx,qy,qz,movement\n";
  char buf[256];
  for (std::size_t i = 0; i < trial.reference.size(); ++i) {
    const Eigen::Quaterniond& q = trial.reference[i];
    std::snprintf(buf, sizeof(buf), "%.17g,%.17g,%.17g,%.17g,%.17g,%d\n", trial.imu.t[i], q.w(),
                  q.x(), q.y(), q.z(), static_cast<int>(trial.movement[i]));
    out << buf;
  }
  if (!out) return motion::Internal("write failed: reference/orientation.csv");
  return Status::Ok();
}

StatusOr<OrientationReference> ReadOrientationReference(const fs::path& session_dir) {
  const fs::path file = session_dir / "reference" / "orientation.csv";
  AMBULO_ASSIGN_OR_RETURN(std::string text, ReadFileMaybeXz(file));
  const std::vector<std::string_view> lines = Lines(text);
  if (lines.empty() || !lines[0].starts_with("t,qw,qx,qy,qz")) {
    return motion::InvalidArgument(file.string() + ":1: expected header t,qw,qx,qy,qz");
  }
  const bool has_movement = lines[0].starts_with("t,qw,qx,qy,qz,movement");
  OrientationReference ref;
  std::vector<double> v;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    AMBULO_RETURN_IF_ERROR(ParseNumbers(lines[i], v, file, i + 1));
    if (v.size() < 5) {
      return motion::InvalidArgument(file.string() + ":" + std::to_string(i + 1) +
                                     ": expected at least 5 columns");
    }
    ref.t.push_back(v[0]);
    ref.q.emplace_back(v[1], v[2], v[3], v[4]);
    ref.movement.push_back(has_movement && v.size() > 5 ? (v[5] != 0.0 ? 1 : 0) : 1);
  }
  return ref;
}

namespace {

std::vector<std::string> SplitCells(std::string_view line) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos <= line.size()) {
    std::size_t end = line.find(',', pos);
    if (end == std::string_view::npos) end = line.size();
    out.emplace_back(line.substr(pos, end - pos));
    pos = end + 1;
  }
  return out;
}

double ToDouble(const std::string& cell, bool* ok) {
  char* stop = nullptr;
  const double v = std::strtod(cell.c_str(), &stop);
  *ok = !cell.empty() && stop == cell.c_str() + cell.size();
  return v;
}

}  // namespace

StatusOr<std::vector<motion::ImuStream>> ReadGaitmapImu(const fs::path& file) {
  AMBULO_ASSIGN_OR_RETURN(std::string text, ReadFileMaybeXz(file));
  const std::vector<std::string_view> lines = Lines(text);
  if (lines.size() < 3) return motion::InvalidArgument(file.string() + ": no data rows");
  const std::vector<std::string> sensors = SplitCells(lines[0]), axes = SplitCells(lines[1]);
  if (sensors.size() != axes.size() || sensors.size() < 7) {
    return motion::InvalidArgument(file.string() + ":1-2: expected a two-row gaitmap header");
  }
  const char* kAxes[6] = {"acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z"};
  std::vector<motion::ImuStream> out;
  std::vector<std::array<int, 6>> cols;
  for (const char* name : {"left_sensor", "right_sensor"}) {
    std::array<int, 6> c{};
    for (int a = 0; a < 6; ++a) {
      c[static_cast<std::size_t>(a)] = -1;
      for (std::size_t k = 1; k < sensors.size(); ++k) {
        if (sensors[k] == name && axes[k] == kAxes[a]) c[static_cast<std::size_t>(a)] = static_cast<int>(k);
      }
      if (c[static_cast<std::size_t>(a)] < 0) {
        return motion::InvalidArgument(file.string() + ": no column " + name + "/" + kAxes[a]);
      }
    }
    motion::ImuStream imu;
    imu.sensor_id = name;
    imu.location = std::string(name) == "left_sensor" ? "left_foot" : "right_foot";
    imu.rate_hz = kGaitmapRateHz;
    out.push_back(std::move(imu));
    cols.push_back(c);
  }
  const double deg = std::numbers::pi / 180.0;
  for (std::size_t i = 2; i < lines.size(); ++i) {
    const std::vector<std::string> cells = SplitCells(lines[i]);
    if (cells.size() != sensors.size()) {
      return motion::InvalidArgument(file.string() + ":" + std::to_string(i + 1) + ": expected " +
                                     std::to_string(sensors.size()) + " columns");
    }
    bool ok = true;
    const double index = ToDouble(cells[0], &ok);
    if (!ok) return motion::InvalidArgument(file.string() + ":" + std::to_string(i + 1) + ": bad index");
    for (std::size_t s = 0; s < out.size(); ++s) {
      out[s].t.push_back(index / kGaitmapRateHz);
      for (int a = 0; a < 6; ++a) {
        const double v = ToDouble(cells[static_cast<std::size_t>(cols[s][static_cast<std::size_t>(a)])], &ok);
        if (!ok) {
          return motion::InvalidArgument(file.string() + ":" + std::to_string(i + 1) + ": column " +
                                         kAxes[a] + ": not a number");
        }
        out[s].data.push_back(static_cast<float>(a < 3 ? v : v * deg));
      }
    }
  }
  return out;
}

StatusOr<std::vector<GaitmapStride>> ReadGaitmapStrides(const fs::path& dir) {
  AMBULO_ASSIGN_OR_RETURN(std::string events, ReadFileMaybeXz(dir / "stride_events_sample.csv"));
  fs::path pos_file = dir / "position_sample.csv.xz";
  if (!fs::exists(pos_file)) pos_file = dir / "position_sample.csv";
  AMBULO_ASSIGN_OR_RETURN(std::string positions, ReadFileMaybeXz(pos_file));
  std::vector<GaitmapStride> strides;
  const std::vector<std::string_view> el = Lines(events);
  if (el.empty() || el[0].rfind("s_id,foot,start,end", 0) != 0) {
    return motion::InvalidArgument("stride_events_sample.csv:1: expected s_id,foot,start,end,...");
  }
  for (std::size_t i = 1; i < el.size(); ++i) {
    const std::vector<std::string> c = SplitCells(el[i]);
    bool a = true, b = true, d = true;
    GaitmapStride s;
    s.s_id = static_cast<int>(ToDouble(c[0], &a));
    s.sensor = c.size() > 1 ? c[1] + "_sensor" : "";
    s.start = c.size() > 3 ? static_cast<long>(ToDouble(c[2], &b)) : 0;
    s.end = c.size() > 3 ? static_cast<long>(ToDouble(c[3], &d)) : 0;
    if (c.size() < 4 || !a || !b || !d || s.end <= s.start) {
      return motion::InvalidArgument("stride_events_sample.csv:" + std::to_string(i + 1) +
                                     ": bad stride row");
    }
    strides.push_back(std::move(s));
  }
  const std::vector<std::string_view> pl = Lines(positions);
  for (std::size_t i = 1; i < pl.size(); ++i) {
    const std::vector<std::string> c = SplitCells(pl[i]);
    bool ok[5] = {true, true, true, true, true};
    if (c.size() < 6) return motion::InvalidArgument(pos_file.string() + ":" + std::to_string(i + 1) + ": expected 6 columns");
    const int sid = static_cast<int>(ToDouble(c[1], &ok[0]));
    const double x = ToDouble(c[3], &ok[1]), y = ToDouble(c[4], &ok[2]), z = ToDouble(c[5], &ok[3]);
    if (!ok[0] || !ok[1] || !ok[2] || !ok[3]) {
      return motion::InvalidArgument(pos_file.string() + ":" + std::to_string(i + 1) + ": not a number");
    }
    for (GaitmapStride& s : strides) {
      if (s.s_id == sid && s.sensor == c[0]) {
        s.reference_m.emplace_back(x, y, z);
        break;
      }
    }
  }
  return strides;
}

}  // namespace ambulo::cli::trajectory
