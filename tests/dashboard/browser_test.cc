// End-to-end browser test of the clinician dashboard (issue 7, point 5): the real stack
// (`ambulo up` in a temp dir: PostgreSQL, gateway, the four services, the pipeline worker),
// models trained and activated with the CLI, a study and a clinician, simulated sessions uploaded
// with the CLI and processed by the worker; then headless Chromium, driven by drive.mjs through
// playwright-core, signs in, opens a patient and reports what the page rendered. The test
// compares that with the query API (HTTP JSON, the same calls the page makes, with independent
// day math) and keeps the screenshots in AMBULO_DASHBOARD_OUT.
//
// Every missing part (a binary, the bundled page, Chromium, playwright-core, a CLI command, the
// query API, the worker's results) is a test failure with the reason, never a skip.
#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/cli/subprocess.h"

namespace ambulo::dashboard {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using cli::testing::Child;
using cli::testing::RunResult;
using cli::testing::Slurp;

const fs::path kBinDir = AMBULO_BIN_DIR;
const fs::path kWebDir = AMBULO_WEB_DIR;
const fs::path kNodeModules = AMBULO_NODE_MODULES;
const fs::path kDriver = AMBULO_DASHBOARD_DRIVER;
const fs::path kOutDir = AMBULO_DASHBOARD_OUT;
const std::string kNode = AMBULO_NODE;
const std::string kChromium = AMBULO_CHROMIUM;

constexpr char kZone[] = "America/Los_Angeles";
constexpr char kStudy[] = "ward-7";
constexpr char kOtherStudy[] = "ward-9";
constexpr char kPatient[] = "P0001";
constexpr int kPatients = 2;
constexpr int kDays = 2;

// ---- calendar math in a zone, with the C library (independent of the page's Intl code) -----

class ZoneScope {
 public:
  explicit ZoneScope(const char* zone) {
    if (const char* old = std::getenv("TZ")) old_ = old, had_ = true;
    ::setenv("TZ", zone, 1);
    ::tzset();
  }
  ~ZoneScope() {
    if (had_) ::setenv("TZ", old_.c_str(), 1);
    else ::unsetenv("TZ");
    ::tzset();
  }

 private:
  std::string old_;
  bool had_ = false;
};

std::string LocalDay(std::time_t t, const char* zone) {
  ZoneScope z(zone);
  std::tm tm{};
  ::localtime_r(&t, &tm);
  char buf[16];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
  return buf;
}

std::string AddDays(const std::string& day, int n) {
  std::tm tm{};
  tm.tm_year = std::stoi(day.substr(0, 4)) - 1900;
  tm.tm_mon = std::stoi(day.substr(5, 2)) - 1;
  tm.tm_mday = std::stoi(day.substr(8, 2)) + n;
  tm.tm_hour = 12;
  const std::time_t t = ::timegm(&tm);
  std::tm out{};
  ::gmtime_r(&t, &out);
  char buf[16];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", &out);
  return buf;
}

// Unix µs of local midnight starting `day` in `zone`.
std::int64_t LocalMidnightUs(const std::string& day, const char* zone) {
  ZoneScope z(zone);
  std::tm tm{};
  tm.tm_year = std::stoi(day.substr(0, 4)) - 1900;
  tm.tm_mon = std::stoi(day.substr(5, 2)) - 1;
  tm.tm_mday = std::stoi(day.substr(8, 2));
  tm.tm_isdst = -1;
  return static_cast<std::int64_t>(std::mktime(&tm)) * 1000000;
}

// ---- the query API over HTTP JSON, as the page calls it ---------------------------------------

struct HttpReply {
  int status = 0;
  json body;
  std::string raw;
};

class QueryHttp {
 public:
  QueryHttp(int port, std::string token) : client_("127.0.0.1", port), token_(std::move(token)) {
    client_.set_read_timeout(30, 0);
  }

  HttpReply Call(const std::string& method, const json& request) {
    auto r = client_.Post(("/v1/QueryService/" + method).c_str(),
                          {{"Authorization", "Bearer " + token_}}, request.dump(), "application/json");
    return Reply(r);
  }
  HttpReply Get(const std::string& path) {
    auto r = client_.Get(path.c_str(), {{"Authorization", "Bearer " + token_}});
    return Reply(r);
  }

  // Every page of `method`, concatenating the arrays named `field`.
  json All(const std::string& method, json request, const std::string& field) {
    json out = json::array();
    std::string token;
    for (int n = 0; n < 100; ++n) {
      request["page"] = {{"pageSize", 500}, {"pageToken", token}};
      HttpReply r = Call(method, request);
      EXPECT_EQ(r.status, 200) << method << " " << request.dump() << " -> " << r.raw;
      if (r.status != 200) return out;
      for (const json& e : r.body.value(field, json::array())) out.push_back(e);
      token = r.body.contains("page") ? r.body["page"].value("nextPageToken", "") : "";
      if (token.empty()) return out;
    }
    ADD_FAILURE() << method << ": more than 100 pages";
    return out;
  }

 private:
  static HttpReply Reply(const httplib::Result& r) {
    HttpReply out;
    if (!r) {
      out.raw = "no response (" + httplib::to_string(r.error()) + ")";
      return out;
    }
    out.status = r->status;
    out.raw = r->body;
    out.body = json::parse(r->body, nullptr, false);
    return out;
  }

  httplib::Client client_;
  std::string token_;
};

double TotalMinutes(const json& summary) {
  double total = 0;
  for (const json& m : summary.value("minutes", json::array())) total += m.value("minutes", 0.0);
  return total;
}

std::int64_t Int64(const json& j, const char* key) {
  if (!j.contains(key)) return 0;
  const json& v = j[key];
  return v.is_string() ? std::stoll(v.get<std::string>()) : v.get<std::int64_t>();
}

// ---- the test -------------------------------------------------------------------------------

class DashboardBrowserTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* b : {"ambulo", "ambulo-gateway", "ambulo-worker", "ambulo-context",
                          "ambulo-activity", "ambulo-calibration", "ambulo-trajectory"}) {
      ASSERT_TRUE(fs::exists(kBinDir / b)) << "missing " << (kBinDir / b) << ": build that target";
    }
    ASSERT_TRUE(fs::exists(kWebDir / "index.html"))
        << "missing " << (kWebDir / "index.html") << ": build the ambulo_dashboard target";
    ASSERT_FALSE(kChromium.empty()) << "chromium was not found at configure time (apt-get install chromium)";
    ASSERT_TRUE(fs::exists(kChromium)) << "missing " << kChromium;
    ASSERT_TRUE(fs::exists(kNodeModules / "playwright-core" / "package.json"))
        << "missing playwright-core in " << kNodeModules << ": build the ambulo_dashboard target";
    dir_ = fs::temp_directory_path() / ("ambulo-dashboard-test-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::create_directories(kOutDir);
    for (const char* f : {"study.png", "patient.png", "session.png", "trajectory.png",
                          "forbidden.png", "failure.png", "result.json"}) {
      fs::remove(kOutDir / f);
    }
  }

  void TearDown() override {
    if (up_) {
      const RunResult r = Ambulo({"down", "--data-dir", (dir_ / "stack").string()});
      EXPECT_EQ(r.exit_code, 0) << r.err;
    }
    if (!HasFailure()) {
      fs::remove_all(dir_);
    } else if (!dir_.empty()) {
      std::cerr << "kept " << dir_ << " (stack logs in stack/logs/)\n";
    }
  }

  RunResult Ambulo(std::vector<std::string> args) {
    args.insert(args.begin(), (kBinDir / "ambulo").string());
    return cli::testing::Run(args, dir_, "ambulo");
  }

  // Runs `ambulo args...`, expecting exit 0; returns stdout.
  std::string MustAmbulo(const std::vector<std::string>& args) {
    const RunResult r = Ambulo(args);
    std::string cmd = "ambulo";
    for (const auto& a : args) cmd += " " + a;
    EXPECT_EQ(r.exit_code, 0) << cmd << "\nstdout: " << r.out << "\nstderr: " << r.err;
    return r.exit_code == 0 ? r.out : "";
  }

  fs::path Stack() const { return dir_ / "stack"; }

  // Prints how long the test has run at the end of each phase (stderr).
  void Phase(const char* name) const {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    std::fprintf(stderr, "[dashboard test] %6.1f s  %s\n", s, name);
  }
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();

  fs::path dir_;
  bool up_ = false;
};

TEST_F(DashboardBrowserTest, SignInOpenPatientChartsShowUploadedData) {
  // 1. The stack.
  const std::string up = MustAmbulo({"up", "--data-dir", Stack().string(), "--port", "0", "--json",
                                     "--log-level", "warn"});
  ASSERT_FALSE(up.empty());
  up_ = true;
  const json stack = json::parse(up, nullptr, false);
  ASSERT_TRUE(stack.is_object()) << up;
  int http_port = 0;
  int grpc_port = 0;
  bool has_worker = false;
  for (const json& p : stack.value("processes", json::array())) {
    if (p.value("binary", "") == "ambulo-gateway") {
      http_port = p.value("http", 0);
      grpc_port = p.value("grpc", 0);
    }
    if (p.value("binary", "") == "ambulo-worker") has_worker = true;
  }
  ASSERT_GT(http_port, 0) << "no gateway HTTP port in " << up;
  ASSERT_TRUE(has_worker) << "`ambulo up` started no ambulo-worker: nothing would process uploads. " << up;
  const std::string gateway = "127.0.0.1:" + std::to_string(grpc_port);
  const std::string base_url = "http://127.0.0.1:" + std::to_string(http_port) + "/";
  Phase("stack up");

  // The page itself is served by the gateway.
  {
    httplib::Client c("127.0.0.1", http_port);
    auto r = c.Get("/");
    ASSERT_TRUE(r) << "gateway HTTP " << http_port << " not answering";
    ASSERT_EQ(r->status, 200) << "GET / -> " << r->status << " " << r->body.substr(0, 200);
    EXPECT_NE(r->body.find("assets/app.js"), std::string::npos) << r->body.substr(0, 400);
  }

  // 2. Models for the worker: trained with the CLI on simulated labelled sessions, activated.
  const std::string today = LocalDay(std::time(nullptr), kZone);
  const std::string first_day = AddDays(today, -kDays);  // the last simulated day is yesterday
  {
    const fs::path train = dir_ / "train";
    MustAmbulo({"simulate", train.string(), "--patients", "3", "--days", "1", "--seed", "5",
                "--sensors", "2", "--session-minutes", "2", "--sessions-per-day", "3",
                "--start-date", AddDays(today, -20), "--timezone", kZone});
    // `train context` reads the session directories directly under its root: link them there.
    const fs::path flat = dir_ / "train-flat";
    fs::create_directories(flat);
    for (const auto& patient : fs::directory_iterator(train)) {
      for (const auto& session : fs::directory_iterator(patient.path())) {
        fs::create_directory_symlink(session.path(), flat / (patient.path().filename().string() + "_" +
                                                             session.path().filename().string()));
      }
    }
    MustAmbulo({"train", "context", flat.string(), "-o", (dir_ / "context.pb").string()});
    MustAmbulo({"train", "activity", train.string(), "-o", (dir_ / "activity.pb").string()});
    ASSERT_FALSE(HasFailure()) << "training the models failed";
    MustAmbulo({"models", "add", "context", (dir_ / "context.pb").string(), "--activate",
                "--data-dir", Stack().string()});
    MustAmbulo({"models", "add", "activity", (dir_ / "activity.pb").string(), "--activate",
                "--data-dir", Stack().string()});
    ASSERT_FALSE(HasFailure()) << "adding the models failed";
  }

  Phase("models trained and active");

  // 3. A study the clinician sees, one they do not, and the clinician.
  MustAmbulo({"study", "add", kStudy, "--data-dir", Stack().string()});
  MustAmbulo({"study", "add", kOtherStudy, "--data-dir", Stack().string()});
  const std::string user_out = MustAmbulo({"user", "add", "--name", "dr-lee", "--role", "clinician",
                                           "--study", kStudy, "--data-dir", Stack().string(),
                                           "--json"});
  ASSERT_FALSE(HasFailure());
  std::string token;
  {
    const json j = json::parse(user_out, nullptr, false);
    ASSERT_TRUE(j.is_object() && j.contains("token")) << "`ambulo user add --json` printed " << user_out;
    token = j["token"].get<std::string>();
  }
  ASSERT_FALSE(token.empty());
  QueryHttp api(http_port, token);
  {
    HttpReply me = api.Get("/v1/whoami");
    ASSERT_EQ(me.status, 200) << me.raw;
    EXPECT_EQ(me.body.value("user", ""), "dr-lee") << me.raw;
  }

  Phase("study and clinician");

  // 4. Patients' home devices upload simulated sessions.
  const fs::path sessions_root = dir_ / "sessions";
  const std::string sim_out = MustAmbulo({"simulate", sessions_root.string(), "--patients",
                                      std::to_string(kPatients), "--days", std::to_string(kDays),
                                      "--seed", "11", "--sensors", "2", "--session-minutes", "1.5",
                                      "--sessions-per-day", "2", "--start-date", first_day,
                                      "--timezone", kZone});
  ASSERT_FALSE(HasFailure());
  std::vector<std::string> session_ids;
  std::map<std::string, std::string> device_tokens;  // patient -> device token
  for (int p = 1; p <= kPatients; ++p) {
    char id[8];
    std::snprintf(id, sizeof id, "P%04d", p);
    const std::string dev = MustAmbulo({"device", "add", "--patient", id, "--study", kStudy,
                                        "--timezone", kZone, "--gateway", gateway, "--data-dir",
                                        Stack().string(), "--json"});
    const json d = json::parse(dev, nullptr, false);
    ASSERT_TRUE(d.is_object() && d.contains("token")) << dev;
    device_tokens[id] = d["token"].get<std::string>();
    MustAmbulo({"study", "enroll", kStudy, "--patient", id, "--data-dir", Stack().string()});
    for (const auto& e : fs::directory_iterator(sessions_root / id)) {
      MustAmbulo({"upload", e.path().string(), "--gateway", gateway,
                                          "--token", d["token"].get<std::string>(), "--json"});
      session_ids.push_back(e.path().filename().string());
    }
  }
  ASSERT_FALSE(HasFailure());
  ASSERT_EQ(session_ids.size(), static_cast<std::size_t>(kPatients * kDays * 2)) << sim_out;

  // A chapter-5 rehab session (wrist IMU + hand tracker) of the first patient: the worker
  // reconstructs its trajectory.
  std::string hand_session;
  {
    const fs::path hand = dir_ / "hand";
    MustAmbulo({"simulate-hand", hand.string(), "--repetitions", "2", "--seed", "3"});
    ASSERT_FALSE(HasFailure());
    const json meta = json::parse(Slurp(hand / "session.json"), nullptr, false);
    ASSERT_TRUE(meta.is_object() && meta.value("patient_id", "") == kPatient) << Slurp(hand / "session.json");
    hand_session = meta.value("session_id", "");
    MustAmbulo({"upload", hand.string(), "--gateway", gateway, "--token", device_tokens[kPatient], "--json"});
    ASSERT_FALSE(HasFailure());
    session_ids.push_back(hand_session);
  }

  Phase("sessions uploaded");

  // 5. Wait until the worker has processed every session.
  {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(240);
    std::set<std::string> pending(session_ids.begin(), session_ids.end());
    std::string last;
    while (!pending.empty() && std::chrono::steady_clock::now() < deadline) {
      for (auto it = pending.begin(); it != pending.end();) {
        HttpReply r = api.Call("GetSession", {{"sessionId", *it}});
        ASSERT_EQ(r.status, 200) << "GetSession " << *it << ": " << r.raw;
        // The latest processing job's state (jobState), else the combined status.
        const std::string status = r.body.value("jobState", r.body.value("status", ""));
        ASSERT_NE(status, "failed") << "session " << *it << " failed: " << r.raw;
        last = *it + ": " + r.raw.substr(0, 300);
        it = status == "done" ? pending.erase(it) : std::next(it);
      }
      if (!pending.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    ASSERT_TRUE(pending.empty()) << pending.size() << " sessions not processed in time; last: " << last;
  }

  Phase("sessions processed");

  // 6. What the page must show, from the API with this test's own day math.
  const json recent = api.All("GetDailySummaries",
                              {{"patientId", kPatient}, {"fromDay", AddDays(today, -29)}, {"toDay", today}},
                              "summaries");
  std::string day;
  for (const json& s : recent) {
    if (TotalMinutes(s) > 0 && s.value("day", "") > day) day = s.value("day", "");
  }
  ASSERT_FALSE(day.empty()) << "no daily summary with minutes for " << kPatient << ": " << recent.dump();
  EXPECT_GE(day, first_day);
  const std::int64_t day_start = LocalMidnightUs(day, kZone);
  const std::int64_t day_end = LocalMidnightUs(AddDays(day, 1), kZone);
  json bouts = json::array(), contexts = json::array();
  {
    std::string page_token;
    for (int n = 0; n < 100; ++n) {
      HttpReply r = api.Call("GetTimeline", {{"patientId", kPatient},
                                             {"range", {{"startUnixUs", std::to_string(day_start)},
                                                        {"endUnixUs", std::to_string(day_end)}}},
                                             {"page", {{"pageSize", 1000}, {"pageToken", page_token}}}});
      ASSERT_EQ(r.status, 200) << r.raw;
      for (const json& b : r.body.value("bouts", json::array())) bouts.push_back(b);
      for (const json& c : r.body.value("contexts", json::array())) contexts.push_back(c);
      page_token = r.body.contains("page") ? r.body["page"].value("nextPageToken", "") : "";
      if (page_token.empty()) break;
    }
  }
  ASSERT_GT(bouts.size(), 0u) << "the worker wrote no activity bout for " << kPatient << " on " << day;
  std::map<std::string, double> week_total;
  for (const json& s : api.All("GetDailySummaries",
                               {{"patientId", kPatient}, {"fromDay", AddDays(day, -6)}, {"toDay", day}},
                               "summaries")) {
    week_total[s.value("day", "")] = TotalMinutes(s);
  }
  std::size_t hand_points = 0;
  {
    HttpReply r = api.Call("GetSession", {{"sessionId", hand_session}});
    ASSERT_EQ(r.status, 200) << r.raw;
    // The page plots every trajectory with a path, in order; the first one's point count.
    for (const json& t : r.body.value("trajectories", json::array())) {
      const std::size_t values = t.value("xyzM", json::array()).size();
      if (values >= 3) {
        hand_points = values / 3;
        break;
      }
    }
    ASSERT_GT(hand_points, 1u) << "the worker stored no trajectory for the hand-tracker session "
                               << hand_session << ": " << r.raw.substr(0, 600);
  }
  bool any_trajectory = false;
  for (const std::string& id : session_ids) {
    HttpReply r = api.Call("GetSession", {{"sessionId", id}});
    if (r.body.value("patientId", "") != kPatient) continue;
    const std::int64_t start = Int64(r.body, "startUnixUs");
    if (start < day_start || start >= day_end) continue;
    for (const json& t : r.body.value("trajectories", json::array())) {
      any_trajectory = any_trajectory || t.value("xyzM", json::array()).size() >= 3;
    }
  }

  Phase("expected data read from the API");

  // 7. The browser.
  const json config = {{"baseUrl", base_url},           {"token", token},
                       {"badToken", "not-a-token-0000"}, {"study", kStudy},
                       {"forbiddenStudy", kOtherStudy},  {"patient", kPatient},
                       {"trajectorySession", hand_session},
                       {"chromium", kChromium},          {"nodeModules", kNodeModules.string()},
                       {"outDir", kOutDir.string()}};
  const fs::path config_file = dir_ / "drive.json";
  std::ofstream(config_file) << config.dump(2);
  const RunResult drive = cli::testing::Run({kNode, kDriver.string(), config_file.string()}, dir_, "drive");
  const json page = json::parse(drive.out, nullptr, false);
  ASSERT_TRUE(page.is_object()) << "drive.mjs exit " << drive.exit_code << "\nstdout: " << drive.out
                                << "\nstderr: " << drive.err;
  ASSERT_EQ(drive.exit_code, 0) << "the page did not get through: " << page.value("failure", "")
                                << "\nsee " << (kOutDir / "failure.png") << "\nstderr: " << drive.err;
  EXPECT_TRUE(page["pageErrors"].empty()) << page["pageErrors"].dump();

  Phase("browser run");

  // Sign-in: a wrong token is refused on the form; the right one lands on the (only) study.
  EXPECT_NE(page.value("badTokenMessage", "").find("not accepted"), std::string::npos) << page.dump();
  EXPECT_EQ(page.value("studyHeading", ""), std::string("Study ") + kStudy);
  EXPECT_NE(page.value("who", "").find("dr-lee"), std::string::npos);
  std::set<std::string> listed;
  for (const json& row : page["patients"]) listed.insert(row[0].get<std::string>());
  EXPECT_EQ(listed, (std::set<std::string>{"P0001", "P0002"}));

  // The patient's day: the latest day with data, every bout and segment in the tables and drawn.
  EXPECT_EQ(page.value("day", ""), day);
  EXPECT_EQ(page["bouts"].size(), bouts.size());
  EXPECT_EQ(page["contexts"].size(), contexts.size());
  std::multiset<std::string> want_acts, got_acts;
  for (const json& b : bouts) want_acts.insert(b.value("activity", "unknown"));
  for (const json& row : page["bouts"]) got_acts.insert(row[2].get<std::string>());
  EXPECT_EQ(got_acts, want_acts);
  ASSERT_TRUE(page.value("timelineDrawn", false)) << "no timeline chart";
  EXPECT_GT(page["timelineCanvas"].value("colored", 0), 200) << page["timelineCanvas"].dump();
  EXPECT_NE(page.value("timelineLabel", "").find(std::to_string(bouts.size()) + " activity bouts"),
            std::string::npos);

  // The week: seven days ending on that day, totals equal to the daily summaries.
  ASSERT_TRUE(page.value("weekDrawn", false)) << "no week chart";
  EXPECT_GT(page["weekCanvas"].value("colored", 0), 500) << page["weekCanvas"].dump();
  ASSERT_EQ(page["week"].size(), 7u);
  int days_with_data = 0;
  for (const json& row : page["week"]) {
    const std::string d = row[0].get<std::string>();
    const double shown = std::stod(row[row.size() - 1].get<std::string>());
    EXPECT_NEAR(shown, week_total.count(d) ? week_total[d] : 0.0, 0.051) << d;
    days_with_data += shown > 0;
  }
  EXPECT_GE(days_with_data, 2) << "both simulated days should be in the week chart";

  // A session of that day opens; its trajectory is plotted when it has one.
  EXPECT_FALSE(page["sessions"].empty());
  EXPECT_EQ(page.value("sessionStatus", ""), "done");
  if (any_trajectory) {
    EXPECT_GT(page.value("trajectoryCharts", 0), 0);
    EXPECT_GT(page["trajectoryCanvas"].value("colored", 0), 50);
  }

  // Zoomed to the recorded hours, the same bars are wider (unless the results span the day).
  {
    std::int64_t lo = day_end, hi = day_start;
    for (const json* list : {&bouts, &contexts}) {
      for (const json& x : *list) {
        lo = std::min(lo, std::max(day_start, Int64(x, "startUnixUs")));
        hi = std::max(hi, std::min(day_end, Int64(x, "endUnixUs")));
      }
    }
    const double span_h = std::ceil((hi - day_start) / 3.6e9) - std::floor((lo - day_start) / 3.6e9);
    const int whole = page["timelineCanvas"].value("colored", 0);
    const int zoomed = page["timelineZoomedCanvas"].value("colored", 0);
    if (span_h <= (day_end - day_start) / 3.6e9 - 2) {
      EXPECT_GT(zoomed, whole) << "results span " << span_h << " h";
    } else {
      EXPECT_GE(zoomed, whole) << "results span " << span_h << " h";
    }
  }

  // The hand-tracker session's path is plotted.
  EXPECT_GE(page.value("trajectorySessionCharts", 0), 1);
  EXPECT_GT(page["trajectorySessionCanvas"].value("colored", 0), 50) << page.dump();
  EXPECT_NE(page.value("trajectorySessionLabel", "").find(std::to_string(hand_points) + " points"),
            std::string::npos)
      << page.value("trajectorySessionLabel", "") << " vs " << hand_points << " points";

  // Error states: another study -> "no access"; a token refused later -> back to sign-in.
  EXPECT_EQ(page.value("forbiddenCode", ""), "PERMISSION_DENIED");
  EXPECT_NE(page.value("forbiddenHeading", "").find("No access to this study"), std::string::npos);
  EXPECT_EQ(page.value("expiredHash", ""), "#/signin");
  EXPECT_FALSE(page.value("expiredNotice", "").empty());

  for (const char* shot : {"study.png", "patient.png", "session.png", "trajectory.png"}) {
    EXPECT_TRUE(fs::exists(kOutDir / shot)) << shot;
    if (fs::exists(kOutDir / shot)) {
      EXPECT_GT(fs::file_size(kOutDir / shot), 10000u) << shot;
    }
  }
  std::cerr << "screenshots in " << kOutDir << "; " << bouts.size() << " bouts, "
            << contexts.size() << " context segments on " << day << "\n";
}

}  // namespace
}  // namespace ambulo::dashboard
