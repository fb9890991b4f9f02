#include "clients/calibration/data_io.h"

#include <lzma.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

namespace ambulo::cli::calibration {

motion::StatusOr<std::string> ReadWholeFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return motion::NotFound("cannot open " + file.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string raw = ss.str();
  if (file.extension() != ".xz") return raw;
  lzma_stream strm = LZMA_STREAM_INIT;
  if (lzma_stream_decoder(&strm, UINT64_MAX, LZMA_CONCATENATED) != LZMA_OK)
    return motion::Internal("lzma: decoder init failed");
  std::string out;
  std::vector<std::uint8_t> buf(1 << 20);
  strm.next_in = reinterpret_cast<const std::uint8_t*>(raw.data());
  strm.avail_in = raw.size();
  lzma_ret ret = LZMA_OK;
  while (ret == LZMA_OK) {
    strm.next_out = buf.data();
    strm.avail_out = buf.size();
    ret = lzma_code(&strm, strm.avail_in == 0 ? LZMA_FINISH : LZMA_RUN);
    out.append(reinterpret_cast<const char*>(buf.data()), buf.size() - strm.avail_out);
  }
  lzma_end(&strm);
  if (ret != LZMA_STREAM_END) return motion::DataLoss(file.string() + ": corrupt xz data (lzma code " + std::to_string(ret) + ")");
  return out;
}

motion::StatusOr<motion::mocap::MotionTracks> LoadMocap(const std::filesystem::path& asf,
                                                        const std::filesystem::path& amc,
                                                        double frame_rate_hz) {
  AMBULO_ASSIGN_OR_RETURN(std::string asf_text, ReadWholeFile(asf));
  AMBULO_ASSIGN_OR_RETURN(std::string amc_text, ReadWholeFile(amc));
  auto sk = motion::mocap::ParseAsf(asf_text);
  if (!sk.ok()) return motion::Status(sk.status().code(), asf.string() + ": " + sk.status().message());
  auto mo = motion::mocap::ParseAmc(amc_text, *sk);
  if (!mo.ok()) return motion::Status(mo.status().code(), amc.string() + ": " + mo.status().message());
  return motion::mocap::ForwardKinematics(*sk, *mo, frame_rate_hz);
}

motion::StatusOr<BroadTrial> ReadBroad(const std::filesystem::path& file) {
  AMBULO_ASSIGN_OR_RETURN(std::string text, ReadWholeFile(file));
  BroadTrial tr;
  tr.name = file.filename().string();
  tr.name = tr.name.substr(0, tr.name.find('.'));
  std::size_t pos = text.find('\n');
  if (pos == std::string::npos) return motion::DataLoss(file.string() + ": no header");
  std::map<std::string, int> col;
  {
    std::string header = text.substr(0, pos);
    if (!header.empty() && header.back() == '\r') header.pop_back();
    std::stringstream hs(header);
    std::string name;
    int i = 0;
    while (std::getline(hs, name, ',')) col[name] = i++;
  }
  const char* names[] = {"imu_acc_x", "imu_acc_y", "imu_acc_z", "imu_gyr_x", "imu_gyr_y", "imu_gyr_z",
                         "imu_mag_x", "imu_mag_y", "imu_mag_z", "opt_quat_w", "opt_quat_x", "opt_quat_y",
                         "opt_quat_z", "opt_pos_x", "opt_pos_y", "opt_pos_z", "movement"};
  int idx[17];
  for (int k = 0; k < 17; ++k) {
    const auto it = col.find(names[k]);
    if (it == col.end()) return motion::DataLoss(file.string() + ": missing column " + names[k]);
    idx[k] = it->second;
  }
  const int ncol = static_cast<int>(col.size());
  std::vector<double> v(static_cast<std::size_t>(ncol));
  ++pos;
  int line = 1;
  while (pos < text.size()) {
    ++line;
    const char* p = text.c_str() + pos;
    for (int c = 0; c < ncol; ++c) {
      char* end = nullptr;
      v[static_cast<std::size_t>(c)] = std::strtod(p, &end);
      if (end == p) return motion::DataLoss(file.string() + ":" + std::to_string(line) + ": bad number");
      p = end;
      if (c + 1 < ncol) {
        if (*p != ',') return motion::DataLoss(file.string() + ":" + std::to_string(line) + ": expected ','");
        ++p;
      }
    }
    while (*p == '\r') ++p;
    if (*p == '\n') ++p;
    pos = static_cast<std::size_t>(p - text.c_str());
    auto g = [&](int k) { return v[static_cast<std::size_t>(idx[k])]; };
    tr.t.push_back(static_cast<double>(tr.t.size()) / kBroadRateHz);
    tr.acc.emplace_back(g(0), g(1), g(2));
    tr.gyro.emplace_back(g(3), g(4), g(5));
    tr.mag.emplace_back(g(6), g(7), g(8));
    Eigen::Quaterniond q(g(9), g(10), g(11), g(12));
    Eigen::Vector3d x(g(13), g(14), g(15));
    const bool ok = q.coeffs().allFinite() && x.allFinite() && q.norm() > 0.5;
    tr.pose_valid.push_back(ok ? 1 : 0);
    tr.q.push_back(ok ? q.normalized() : Eigen::Quaterniond::Identity());
    tr.pos_m.push_back(ok ? x : Eigen::Vector3d::Zero());
    tr.movement.push_back(g(16) > 0.5 ? 1 : 0);
  }
  return tr;
}

std::vector<std::filesystem::path> BroadTrialFiles(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 3 && std::isdigit(static_cast<unsigned char>(n[0])) && n.find(".csv") != std::string::npos)
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace ambulo::cli::calibration
