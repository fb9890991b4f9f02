#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "services/common/config.h"
#include "services/common/health_client.h"
#include "services/common/log.h"
#include "services/common/status_convert.h"

extern char** environ;

namespace ambulo::services {
namespace {

namespace fs = std::filesystem;

TEST(Config, EnvironmentNamesFollowFlags) {
  EXPECT_EQ(EnvName("metrics-port"), "AMBULO_METRICS_PORT");
  EXPECT_EQ(EnvName("database-url"), "AMBULO_DATABASE_URL");
}

TEST(Config, EnvironmentFillsUnsetFlagsAndFlagsWin) {
  ::setenv("AMBULO_RUNTIME_TEST_PORT", "7001", 1);
  ::setenv("AMBULO_RUNTIME_TEST_NAME", "from-env", 1);
  CLI::App app;
  int port = 0;
  std::string name;
  app.add_option("--runtime-test-port", port);
  app.add_option("--runtime-test-name", name);
  BindEnvironment(app);
  const char* argv[] = {"prog", "--runtime-test-name", "from-flag"};
  app.parse(3, const_cast<char**>(argv));
  EXPECT_EQ(port, 7001);
  EXPECT_EQ(name, "from-flag");
  ::unsetenv("AMBULO_RUNTIME_TEST_PORT");
  ::unsetenv("AMBULO_RUNTIME_TEST_NAME");
}

TEST(Log, WritesOneJsonObjectPerLine) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const int saved = dup(STDERR_FILENO);
  dup2(fds[1], STDERR_FILENO);
  SetLogName("runtime_test");
  LogInfo("hello \"world\"\n", {{"n", std::int64_t{3}}, {"x", 0.5}, {"ok", true}, {"s", std::string("a\tb")}});
  LogDebug("hidden at info level");
  dup2(saved, STDERR_FILENO);
  close(saved);
  close(fds[1]);
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  ASSERT_FALSE(out.empty());
  ASSERT_EQ(out.back(), '\n');
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["msg"], "hello \"world\"\n");
  EXPECT_EQ(j["level"], "info");
  EXPECT_EQ(j["logger"], "runtime_test");
  EXPECT_EQ(j["n"], 3);
  EXPECT_EQ(j["x"], 0.5);
  EXPECT_EQ(j["ok"], true);
  EXPECT_EQ(j["s"], "a\tb");
  EXPECT_TRUE(j["ts"].get<std::string>().ends_with("Z"));
}

TEST(StatusConvert, MapsCanonicalCodesToHttp) {
  using C = motion::StatusCode;
  EXPECT_EQ(ToHttpStatus(C::kInvalidArgument), 400);
  EXPECT_EQ(ToHttpStatus(C::kUnauthenticated), 401);
  EXPECT_EQ(ToHttpStatus(C::kPermissionDenied), 403);
  EXPECT_EQ(ToHttpStatus(C::kResourceExhausted), 429);
  EXPECT_EQ(ToHttpStatus(C::kResourceExhausted, /*too_large=*/true), 413);
  const auto g = ToGrpcStatus(motion::InvalidArgument("bad"));
  EXPECT_EQ(g.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(g.error_message(), "bad");
}

// Each service binary starts, reports SERVING on the health service (overall and by name),
// serves Prometheus text on /metrics, and exits 0 on SIGTERM.
class ServiceBinary : public ::testing::TestWithParam<std::pair<std::string, std::string>> {};

TEST_P(ServiceBinary, ServesHealthAndMetricsAndStopsOnSigterm) {
  const auto& [binary, health_name] = GetParam();
  const fs::path dir = fs::temp_directory_path() / ("ambulo-runtime-" + binary + "-" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path port_file = dir / "ports.json";
  std::string exe = std::string(AMBULO_BIN_DIR) + "/" + binary;
  std::vector<std::string> args = {exe, "--port", "0", "--metrics-port", "0", "--port-file",
                                   port_file.string(), "--log-level", "warn"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ), 0) << exe;

  nlohmann::json ports;
  for (int i = 0; i < 200 && !fs::exists(port_file); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(fs::exists(port_file)) << binary << " did not write its port file";
  {
    std::ifstream in(port_file);
    ports = nlohmann::json::parse(in);
  }
  const std::string addr = "127.0.0.1:" + std::to_string(ports["grpc"].get<int>());
  EXPECT_TRUE(WaitHealthy(addr, "", std::chrono::seconds(5)).ok());
  EXPECT_TRUE(CheckHealth(addr, health_name).ok());
  EXPECT_FALSE(CheckHealth(addr, "no.such.Service").ok());

  httplib::Client http("127.0.0.1", ports["metrics"].get<int>());
  // Make one counted RPC first so the request counter family has a sample.
  (void)CheckHealth(addr, health_name);
  auto res = http.Get("/metrics");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_NE(res->body.find("ambulo_grpc_requests_total"), std::string::npos) << res->body;

  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(
    AllServices, ServiceBinary,
    ::testing::Values(std::make_pair("ambulo-context", "ambulo.v1.ContextService"),
                      std::make_pair("ambulo-activity", "ambulo.v1.ActivityService"),
                      std::make_pair("ambulo-calibration", "ambulo.v1.CalibrationService"),
                      std::make_pair("ambulo-trajectory", "ambulo.v1.TrajectoryService")),
    [](const auto& param_info) { return param_info.param.first.substr(7); });

}  // namespace
}  // namespace ambulo::services
