#include "storage/format/session_dir.h"

#include "tests/format/example_session.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>

namespace ambulo::storage::format {
namespace {

namespace fs = std::filesystem;

constexpr const char* kImuHeader = "t,ax,ay,az,gx,gy,gz\n";

// A fresh directory under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = fs::temp_directory_path() /
            ("ambulo_format_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

void WriteText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

// Random finite float bits: any sign, exponent and mantissa, denormals and -0.0 included.
float RandomFiniteFloat(std::mt19937_64& rng) {
  while (true) {
    const float f = std::bit_cast<float>(static_cast<std::uint32_t>(rng()));
    if (std::isfinite(f)) return f;
  }
}

double RandomFiniteDouble(std::mt19937_64& rng) {
  while (true) {
    const double d = std::bit_cast<double>(rng());
    if (std::isfinite(d)) return d;
  }
}

using testdata::ExampleSession;

TEST(SessionDir, WriteThenReadIsLossless) {
  TempDir dir;
  const auto s = ExampleSession(1);
  ASSERT_TRUE(WriteSessionDir(s, dir.path()).ok());
  EXPECT_TRUE(fs::exists(dir.path() / "imu/chest_sensor.csv"));
  auto back = ReadSessionDir(dir.path());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(*back == s);
  // Bitwise, -0.0 included (operator== treats -0.0 == 0.0).
  EXPECT_EQ(std::bit_cast<std::uint32_t>(back->imus[0].data[7]), 0x80000000u);
}

TEST(SessionDir, OptionalStreamsMayBeAbsent) {
  TempDir dir;
  auto s = ExampleSession(2);
  s.wifi.clear();
  s.audio.reset();
  s.skeleton.clear();
  s.hand.clear();
  s.labels.clear();
  ASSERT_TRUE(WriteSessionDir(s, dir.path()).ok());
  EXPECT_FALSE(fs::exists(dir.path() / "wifi.csv"));
  auto back = ReadSessionDir(dir.path());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(*back == s);
}

TEST(SessionDir, ReadReportsMissingImuFile) {
  TempDir dir;
  const auto s = ExampleSession(3);
  ASSERT_TRUE(WriteSessionDir(s, dir.path()).ok());
  fs::remove(dir.path() / "imu/right_wrist.csv");
  auto back = ReadSessionDir(dir.path());
  ASSERT_FALSE(back.ok());
  EXPECT_EQ(back.status().code(), motion::StatusCode::kNotFound);
  EXPECT_NE(back.status().message().find("imu/right_wrist.csv"), std::string::npos) << back.status().message();
}

TEST(SessionDir, ReadReportsBadValueWithFileLineColumn) {
  TempDir dir;
  const auto s = ExampleSession(4);
  ASSERT_TRUE(WriteSessionDir(s, dir.path()).ok());
  WriteText(dir.path() / "hand.csv", "t,x,y,z,confidence\n0,1,2,3,0.5\n1,1,2,3,1.5\n");
  auto back = ReadSessionDir(dir.path());
  ASSERT_FALSE(back.ok());
  EXPECT_EQ(back.status().message(), "hand.csv:3: column confidence: outside [0, 1]");
}

TEST(ImuCsv, RandomFiniteBitsRoundTripExactly) {
  std::mt19937_64 rng(11);
  motion::ImuStream imu;
  imu.layout.has_mag = true;
  double t = RandomFiniteDouble(rng);
  for (int i = 0; i < 2000; ++i) {
    imu.t.push_back(t);
    t = std::nextafter(t, std::numeric_limits<double>::infinity());
    for (int c = 0; c < 9; ++c) imu.data.push_back(RandomFiniteFloat(rng));
  }
  auto back = ParseImuCsv(ImuCsvText(imu), "imu/x.csv");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->data.size(), imu.data.size());
  for (std::size_t i = 0; i < imu.data.size(); ++i) {
    ASSERT_EQ(std::bit_cast<std::uint32_t>(back->data[i]), std::bit_cast<std::uint32_t>(imu.data[i])) << i;
  }
  for (std::size_t i = 0; i < imu.t.size(); ++i) {
    ASSERT_EQ(std::bit_cast<std::uint64_t>(back->t[i]), std::bit_cast<std::uint64_t>(imu.t[i])) << i;
  }
  EXPECT_TRUE(back->layout.has_mag);
  EXPECT_FALSE(back->layout.has_quat);
}

TEST(ImuCsv, RandomTimesRoundTripExactly) {
  std::mt19937_64 rng(12);
  std::vector<double> times;
  for (int i = 0; i < 3000; ++i) times.push_back(RandomFiniteDouble(rng));
  std::sort(times.begin(), times.end());
  motion::ImuStream imu;
  imu.t = times;
  imu.data.assign(times.size() * 6, 0.5f);
  auto back = ParseImuCsv(ImuCsvText(imu), "imu/x.csv");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  for (std::size_t i = 0; i < times.size(); ++i) {
    ASSERT_EQ(std::bit_cast<std::uint64_t>(back->t[i]), std::bit_cast<std::uint64_t>(times[i])) << i;
  }
}

TEST(ImuCsv, DetectsOptionalColumnGroupsAndIgnoresTrailingColumns) {
  const std::string row6 = "0.5,1,2,3,4,5,6";
  auto a = ParseImuCsv(std::string(kImuHeader) + row6 + "\n", "imu/a.csv");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->layout, (motion::ImuLayout{false, false}));
  auto b = ParseImuCsv("t,ax,ay,az,gx,gy,gz,mx,my,mz,temperature\n" + row6 + ",7,8,9,36.6\n", "imu/b.csv");
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->layout, (motion::ImuLayout{true, false}));
  EXPECT_EQ(b->data.size(), 9u);
  auto c = ParseImuCsv("t,ax,ay,az,gx,gy,gz,qw,qx,qy,qz\r\n" + row6 + ",1,0,0,0\r\n", "imu/c.csv");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->layout, (motion::ImuLayout{false, true}));
  EXPECT_EQ(c->data[6], 1.0f);
  auto d = ParseImuCsv("t,ax,ay,az,gx,gy,gz,mx,my,mz,qw,qx,qy,qz\n" + row6 + ",7,8,9,0,0,0,1\n", "imu/d.csv");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->layout, (motion::ImuLayout{true, true}));
  EXPECT_EQ(d->data.size(), 13u);
  auto e = ParseImuCsv(kImuHeader, "imu/e.csv");  // header only: zero frames
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->num_frames(), 0u);
}

struct BadCase {
  const char* name;
  std::string file;   // "imu", "wifi", "audio", "skeleton", "hand", "labels"
  std::string text;
  std::string expected;  // exact message
};

motion::Status ParseAs(const BadCase& c) {
  if (c.file == "imu") return ParseImuCsv(c.text, "imu/right_wrist.csv").status();
  if (c.file == "wifi") return ParseWifiCsv(c.text).status();
  if (c.file == "audio") return ParseAudioCsv(c.text).status();
  if (c.file == "skeleton") return ParseSkeletonCsv(c.text).status();
  if (c.file == "hand") return ParseHandCsv(c.text).status();
  if (c.file == "labels") return ParseLabelsCsv(c.text).status();
  return ParseSessionJson(c.text).status();
}

class BadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadInput, IsRejectedWithFileLineAndColumn) {
  const auto status = ParseAs(GetParam());
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), motion::StatusCode::kInvalidArgument);
  // Exact, except that the JSON syntax case only fixes the prefix (the rest is the parser's text).
  EXPECT_EQ(status.message().substr(0, GetParam().expected.size()), GetParam().expected) << status.message();
}

const std::string kRow = "0.01,0.1,0.2,9.8,0.01,0.02,0.03\n";
const std::string kSkelHeader = "t,joint,x,y,z,qw,qx,qy,qz,tracking,hand_state\n";
const std::string kJson = R"({"format":"ambulo-session/1","session_id":"s1","patient_id":"P1",
"start_time":"2026-12-01T08:00:00Z","sensors":[{"id":"w","location":"LOCATION","rate_hz":100}]})";

std::string JsonWithLocation(const std::string& loc) {
  std::string j = kJson;
  j.replace(j.find("LOCATION"), 8, loc);
  return j;
}

INSTANTIATE_TEST_SUITE_P(
    Readers, BadInput,
    ::testing::Values(
        BadCase{"wrong_header", "imu", "t,ax,ay,accz,gx,gy,gz\n" + kRow,
                "imu/right_wrist.csv:1: column az: wrong header: expected 'az', got 'accz'"},
        BadCase{"missing_column", "imu", "t,ax,ay\n0,1,2\n", "imu/right_wrist.csv:1: column az: missing column"},
        BadCase{"partial_mag_group", "imu", "t,ax,ay,az,gx,gy,gz,mx,my\n",
                "imu/right_wrist.csv:1: column mz: missing column"},
        BadCase{"empty_file", "imu", "", "imu/right_wrist.csv:1: empty file, expected a header row"},
        BadCase{"empty_cell", "imu", std::string(kImuHeader) + kRow + "0.02,0.1,,9.8,0,0,0\n",
                "imu/right_wrist.csv:3: column ay: empty cell"},
        BadCase{"not_a_number", "imu", std::string(kImuHeader) + "0.02,0.1,0.2,9.8,0,0,abc\n",
                "imu/right_wrist.csv:2: column gz: not a number: 'abc'"},
        BadCase{"trailing_garbage", "imu", std::string(kImuHeader) + "0.02,0.1,0.2,9.8x,0,0,0\n",
                "imu/right_wrist.csv:2: column az: not a number: '9.8x'"},
        BadCase{"nan", "imu", std::string(kImuHeader) + "0.02,nan,0.2,9.8,0,0,0\n",
                "imu/right_wrist.csv:2: column ax: not finite: 'nan'"},
        BadCase{"inf_time", "imu", std::string(kImuHeader) + "inf,0.1,0.2,9.8,0,0,0\n",
                "imu/right_wrist.csv:2: column t: not finite: 'inf'"},
        BadCase{"overflow", "imu", std::string(kImuHeader) + "0,1e39,0.2,9.8,0,0,0\n",
                "imu/right_wrist.csv:2: column ax: out of range: '1e39'"},
        BadCase{"time_backwards", "imu", std::string(kImuHeader) + kRow + "0.005,0.1,0.2,9.8,0,0,0\n",
                "imu/right_wrist.csv:3: column t: time goes backwards (0.0050000000000000001 after "
                "0.01)"},
        BadCase{"short_row", "imu", std::string(kImuHeader) + kRow + "0.02,0.1,0.2,9.8,0,0\n",
                "imu/right_wrist.csv:3: column gz: missing value (row has 6 cells, header has 7)"},
        BadCase{"long_row", "imu", std::string(kImuHeader) + "0.02,0.1,0.2,9.8,0,0,0,7\n",
                "imu/right_wrist.csv:2: row has 8 cells, header has 7"},
        BadCase{"empty_row", "imu", std::string(kImuHeader) + kRow + "\n" + kRow,
                "imu/right_wrist.csv:3: empty row"},
        BadCase{"non_unit_quat", "imu", "t,ax,ay,az,gx,gy,gz,qw,qx,qy,qz\n0,1,2,3,4,5,6,1,0.1,0,0\n",
                "imu/right_wrist.csv:2: column qw: quaternion is not unit (norm 1.00499)"},
        BadCase{"bad_bssid", "wifi", "t,bssid,rssi_dbm\n0,aa:bb:cc:dd:ee:ff,-40\n0,aa:bb:cc:dd:ee,-50\n",
                "wifi.csv:3: column bssid: bad bssid 'aa:bb:cc:dd:ee' (expected aa:bb:cc:dd:ee:ff)"},
        BadCase{"bad_bssid_hex", "wifi", "t,bssid,rssi_dbm\n0,aa:bb:cc:dd:ee:fg,-40\n",
                "wifi.csv:2: column bssid: bad bssid 'aa:bb:cc:dd:ee:fg' (expected aa:bb:cc:dd:ee:ff)"},
        BadCase{"wifi_empty_rssi", "wifi", "t,bssid,rssi_dbm\n0,aa:bb:cc:dd:ee:ff,\n",
                "wifi.csv:2: column rssi_dbm: empty cell"},
        BadCase{"audio_no_features", "audio", "t\n0\n", "audio.csv:1: no feature columns after t"},
        BadCase{"audio_duplicate", "audio", "t,a,a\n", "audio.csv:1: column a: duplicate column"},
        BadCase{"audio_nan", "audio", "t,peak_freq_hz\n0,NaN\n", "audio.csv:2: column peak_freq_hz: not finite: 'NaN'"},
        BadCase{"unknown_joint", "skeleton", kSkelHeader + "0,Tail,0,0,0,1,0,0,0,tracked,\n",
                "skeleton.csv:2: column joint: unknown joint 'Tail'"},
        BadCase{"bad_tracking", "skeleton", kSkelHeader + "0,Head,0,0,0,1,0,0,0,seen,\n",
                "skeleton.csv:2: column tracking: bad tracking 'seen' (expected tracked, inferred or not_tracked)"},
        BadCase{"bad_hand_state", "skeleton", kSkelHeader + "0,HandLeft,0,0,0,1,0,0,0,tracked,fist\n",
                "skeleton.csv:2: column hand_state: bad hand_state 'fist' (expected open, closed, lasso, "
                "unknown, not_tracked or empty)"},
        BadCase{"skeleton_non_unit_quat", "skeleton", kSkelHeader + "0,Head,0,0,0,0,0,0,0,tracked,\n",
                "skeleton.csv:2: column qw: quaternion is not unit (norm 0)"},
        BadCase{"skeleton_time_backwards", "skeleton",
                kSkelHeader + "1,Head,0,0,0,1,0,0,0,tracked,\n0.5,Head,0,0,0,1,0,0,0,tracked,\n",
                "skeleton.csv:3: column t: time goes backwards (0.5 after 1)"},
        BadCase{"hand_short_row", "hand", "t,x,y,z,confidence\n0,1,2\n",
                "hand.csv:2: column z: missing value (row has 3 cells, header has 5)"},
        BadCase{"labels_empty_activity", "labels", "start,end,activity,context\n0,1,,home\n",
                "labels.csv:2: column activity: empty cell"},
        BadCase{"labels_end_before_start", "labels", "start,end,activity,context\n2,1,walking_normal,\n",
                "labels.csv:2: column end: end is before start"},
        BadCase{"labels_wrong_header", "labels", "begin,end,activity,context\n",
                "labels.csv:1: column start: wrong header: expected 'start', got 'begin'"},
        BadCase{"json_unknown_location", "json", JsonWithLocation("left_elbow"),
                "session.json: sensors[0].location: unknown location 'left_elbow'"},
        BadCase{"json_missing_patient", "json",
                R"({"format":"ambulo-session/1","session_id":"s1","start_time":"2026-12-01T08:00:00Z","sensors":[]})",
                "session.json: patient_id: missing"},
        BadCase{"json_wrong_format", "json", R"({"format":"ambulo-session/2"})",
                "session.json: format: expected 'ambulo-session/1', got 'ambulo-session/2'"},
        BadCase{"json_bad_rate", "json",
                R"({"format":"ambulo-session/1","session_id":"s","patient_id":"p","start_time":"2026-12-01T08:00:00Z",
"sensors":[{"id":"w","location":"chest","rate_hz":"fast"}]})",
                "session.json: sensors[0].rate_hz: expected a number"},
        BadCase{"json_escaping_file", "json",
                R"({"format":"ambulo-session/1","session_id":"s","patient_id":"p","start_time":"2026-12-01T08:00:00Z",
"sensors":[{"id":"w","location":"chest","rate_hz":50,"file":"../../etc/passwd"}]})",
                "session.json: sensors[0].file: must be a relative path inside the session directory, got "
                "'../../etc/passwd'"},
        BadCase{"json_bad_start_time", "json",
                R"({"format":"ambulo-session/1","session_id":"s","patient_id":"p","start_time":"2026-02-30T08:00:00Z",
"sensors":[{"id":"w","location":"chest","rate_hz":50}]})",
                "session.json: start_time: not an RFC 3339 time (day out of range): '2026-02-30T08:00:00Z'"},
        BadCase{"json_bad_up", "json",
                R"({"format":"ambulo-session/1","session_id":"s","patient_id":"p","start_time":"2026-12-01T08:00:00Z",
"sensors":[{"id":"w","location":"chest","rate_hz":50}],"camera":{"up":[0,1]}})",
                "session.json: camera.up: expected 3 numbers"},
        BadCase{"json_syntax", "json", "{\n\"format\": \"ambulo-session/1\",\n oops}",
                "session.json:3: invalid JSON: "}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(Readers, AllowEmptyHandStateAndContext) {
  auto k = ParseSkeletonCsv(kSkelHeader + "0,Head,0,1,2,1,0,0,0,not_tracked,\n");
  ASSERT_TRUE(k.ok()) << k.status().ToString();
  EXPECT_EQ((*k)[0].hand_state, motion::HandState::kNone);
  EXPECT_EQ((*k)[0].tracking, motion::TrackingState::kNotTracked);
  auto l = ParseLabelsCsv("start,end,activity,context\n0,1,walking_normal,\n");
  ASSERT_TRUE(l.ok()) << l.status().ToString();
  EXPECT_EQ((*l)[0].context, "");
}

TEST(Readers, WifiBssidIsLowerCased) {
  auto w = ParseWifiCsv("t,bssid,rssi_dbm\n0,AA:BB:CC:DD:EE:0F,-40.5\n");
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_EQ((*w)[0].bssid, "aa:bb:cc:dd:ee:0f");
  EXPECT_EQ((*w)[0].rssi_dbm, -40.5f);
}

TEST(SessionJson, DefaultsAndUnknownKeys) {
  auto m = ParseSessionJson(R"({"format":"ambulo-session/1","session_id":"s","patient_id":"p",
    "start_time":"2026-12-01T08:00:00Z","future_key":{"x":1},
    "sensors":[{"id":"w","location":"left_ankle","rate_hz":200,"extra":true}],
    "hand_tracker":{}})");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->sensors[0].file, "imu/w.csv");
  EXPECT_EQ(m->timezone, "UTC");
  EXPECT_FALSE(m->has_camera);
  EXPECT_TRUE(m->has_hand_tracker);
  EXPECT_EQ(m->hand_tracker_up, (std::array<double, 3>{0, 1, 0}));
  EXPECT_EQ(m->start_time_unix_us, 1796112000000000);
  auto again = ParseSessionJson(SessionJsonText(*m));
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_TRUE(*again == *m);
}

TEST(Rfc3339, ParsesFractionsAndOffsets) {
  EXPECT_EQ(*ParseRfc3339("1970-01-01T00:00:00Z"), 0);
  EXPECT_EQ(*ParseRfc3339("2026-12-01T08:00:00Z"), 1796112000000000);
  EXPECT_EQ(*ParseRfc3339("2026-12-01T08:00:00.123456789Z"), 1796112000123456);
  EXPECT_EQ(*ParseRfc3339("2026-12-01T00:00:00-08:00"), 1796112000000000);
  EXPECT_EQ(*ParseRfc3339("2026-12-01 08:00:00z"), 1796112000000000);
  EXPECT_EQ(*ParseRfc3339("2026-12-01T09:30:00+01:30"), 1796112000000000);
  EXPECT_EQ(*ParseRfc3339("1969-12-31T23:59:59.5Z"), -500000);
  EXPECT_EQ(*ParseRfc3339("2024-02-29T00:00:00Z"), 1709164800000000);
  for (const char* bad : {"", "2026-12-01", "2026-12-01T08:00:00", "2026-13-01T08:00:00Z",
                          "2025-02-29T00:00:00Z", "2026-12-01T24:00:00Z", "2026-12-01T08:00:00.Z",
                          "2026-12-01T08:00:00+0800", "2026-12-01T08:00:00Zx", "2026-12-01X08:00:00Z"}) {
    EXPECT_FALSE(ParseRfc3339(bad).ok()) << bad;
  }
}

TEST(Rfc3339, FormatRoundTrips) {
  EXPECT_EQ(FormatRfc3339(1796112000000000), "2026-12-01T08:00:00Z");
  EXPECT_EQ(FormatRfc3339(1796112000250000), "2026-12-01T08:00:00.25Z");
  EXPECT_EQ(FormatRfc3339(-500000), "1969-12-31T23:59:59.5Z");
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<std::int64_t> us(-2000000000000000, 4000000000000000);
  for (int i = 0; i < 1000; ++i) {
    const std::int64_t v = us(rng);
    auto back = ParseRfc3339(FormatRfc3339(v));
    ASSERT_TRUE(back.ok()) << FormatRfc3339(v);
    EXPECT_EQ(*back, v);
  }
}

}  // namespace

namespace testdata {

motion::Session ExampleSession(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  motion::Session s;
  s.meta.session_id = "0f9a4c52-6a55-4c0e-9a8e-2b1d1d3c7e11";
  s.meta.patient_id = "P0001";
  s.meta.device_id = "D0001";
  s.meta.start_time = "2026-12-01T08:00:00.25Z";
  s.meta.start_time_unix_us = 1796112000250000;
  s.meta.timezone = "America/Los_Angeles";
  s.meta.sensors = {{"right_wrist", "right_wrist", 100.0, "imu/right_wrist.csv"},
                    {"chest", "chest", 50.5, "imu/chest_sensor.csv"}};
  s.meta.has_camera = true;
  s.meta.camera_up = {0, 0, 1};
  s.meta.has_hand_tracker = false;

  motion::ImuStream wrist;
  wrist.sensor_id = "right_wrist";
  wrist.location = "right_wrist";
  wrist.rate_hz = 100.0;
  for (int i = 0; i < 500; ++i) {
    wrist.t.push_back(3.0 + i / 100.0);
    for (int c = 0; c < 6; ++c) wrist.data.push_back(static_cast<float>(normal(rng) * std::pow(10.0, c - 3)));
  }
  wrist.data[7] = -0.0f;
  wrist.data[8] = std::numeric_limits<float>::denorm_min();
  wrist.data[9] = std::numeric_limits<float>::max();
  wrist.data[10] = -std::numeric_limits<float>::min();
  motion::ImuStream chest;
  chest.sensor_id = "chest";
  chest.location = "chest";
  chest.rate_hz = 50.5;
  chest.layout = {.has_mag = true, .has_quat = true};
  for (int i = 0; i < 200; ++i) {
    chest.t.push_back(0.5 + i * 0.0198);
    for (int c = 0; c < 9; ++c) chest.data.push_back(static_cast<float>(10 * normal(rng)));
    double q[4], n = 0;
    for (double& v : q) {
      v = normal(rng);
      n += v * v;
    }
    for (double v : q) chest.data.push_back(static_cast<float>(v / std::sqrt(n)));
  }
  s.imus = {wrist, chest};

  for (int scan = 0; scan < 5; ++scan) {
    for (int ap = 0; ap < 3; ++ap) {
      char bssid[18];
      std::snprintf(bssid, sizeof bssid, "0a:1b:2c:3d:4e:%02x", ap * 16 + scan);
      s.wifi.push_back({scan * 10.0, bssid, static_cast<float>(-40 - 10 * ap - 0.5 * scan)});
    }
  }
  motion::AudioFeatures audio;
  audio.names = {"peak_freq_hz", "peak_energy", "avg_power", "total_energy"};
  for (int i = 0; i < 30; ++i) {
    audio.t.push_back(i * 0.128);
    for (int c = 0; c < 4; ++c) audio.values.push_back(static_cast<float>(std::abs(normal(rng)) * 100));
  }
  s.audio = audio;
  for (int f = 0; f < 4; ++f) {
    for (const char* joint : {"SpineBase", "HandLeft", "HandRight"}) {
      motion::SkeletonSample k;
      k.t = f / 30.0;
      k.joint = joint;
      k.position_m = {0.1f * f, 1.2f, 2.5f};
      k.orientation = {0.70710677f, 0.0f, 0.70710677f, 0.0f};
      k.tracking = f == 2 ? motion::TrackingState::kInferred : motion::TrackingState::kTracked;
      k.hand_state = std::string(joint) == "HandLeft" ? motion::HandState::kLasso : motion::HandState::kNone;
      s.skeleton.push_back(k);
    }
  }
  for (int i = 0; i < 10; ++i) s.hand.push_back({-3.25 + i * 0.01, {0.01f * i, 0.2f, -0.3f}, i % 2 ? 1.0f : 0.0f});
  s.labels = {{0.0, 2.5, "walking_normal", "hallway"}, {2.5, 4.0, "sitting_straight", ""}};
  return s;
}

}  // namespace testdata
}  // namespace ambulo::storage::format
