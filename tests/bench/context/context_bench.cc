// context_bench: context classifications (60 s windows) per second on one core, for the thesis
// committee (time kNN + Wi-Fi kNN + audio AdaBoost, α-weighted vote) and, measured in the same
// run on the same windows:
//   - baseline_forest: the all-features random forest (motion/context/baseline.h);
//   - baseline_wifi_euclidean_knn: a plain Wi-Fi kNN (raw dBm, Euclidean, unweighted), the
//     textbook fingerprinting classifier;
//   - service_inprocess: ContextServiceImpl::ClassifyRequest (proto in, proto out: conversion,
//     windowing, committee, posteriors, schedule) without the network;
//   - service_grpc: the Classify RPC over loopback to an in-process server, one caller.
// Rates are windows per CPU second of the whole process (pinned to one CPU, so client and server
// threads share that core) and per wall-clock second; ratios use CPU time.
//
// Not a test: run `build/bin/context_bench [--users N --days N --seconds S] [--root DIR]` (see
// docs/evaluation-context.md). The process pins itself to one CPU. Training data: the synthetic
// world of tests/services/context/world.h (per user: 3 places, 6 labelled hours a day, a Wi-Fi
// scan every 20 s, audio every 10 s); the test day is a held-out day of every user.
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include "clients/context/dataset.h"
#include "clients/context/importers.h"
#include "motion/context/baseline.h"
#include "motion/context/committee.h"
#include "motion/context/members.h"
#include "motion/context/windows.h"
#include "services/common/server.h"
#include "services/context/context_service.h"
#include "storage/format/context_model.h"
#include "storage/format/local_time.h"
#include "tests/services/context/world.h"

namespace {

namespace mc = ambulo::motion::context;
namespace v1 = ambulo::v1;
using Clock = std::chrono::steady_clock;

struct Rate {
  double per_cpu_s = 0;   // windows per second of process CPU time (the process is on one CPU)
  double per_wall_s = 0;  // windows per wall-clock second (lower when the CPU is shared)
  long long windows = 0;
};

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Repeats `run` (which classifies `windows_per_run` windows) for at least `min_s` CPU seconds.
Rate Measure(const std::function<void()>& run, long long windows_per_run, double min_s) {
  run();  // warm-up (and model cache fill for the service)
  Rate r;
  const auto w0 = Clock::now();
  const double c0 = ProcessCpuSeconds();
  double cpu = 0;
  do {
    run();
    r.windows += windows_per_run;
    cpu = ProcessCpuSeconds() - c0;
  } while (cpu < min_s);
  const double wall = std::chrono::duration<double>(Clock::now() - w0).count();
  r.per_cpu_s = static_cast<double>(r.windows) / cpu;
  r.per_wall_s = static_cast<double>(r.windows) / wall;
  return r;
}

template <typename T>
T OrDie(ambulo::motion::StatusOr<T> v, const char* what) {
  if (!v.ok()) {
    std::fprintf(stderr, "%s: %s\n", what, v.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(v).value();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("context classifications per second on one core, with baselines");
  int users = 4, days = 5;
  double seconds = 2.0;
  app.add_option("--users", users, "users in the synthetic world")->capture_default_str();
  app.add_option("--days", days, "training days per user")->capture_default_str();
  app.add_option("--seconds", seconds, "minimum time per measurement")->capture_default_str();
  std::string root;
  app.add_option("--root", root,
                 "instead: a folder of session directories (e.g. `ambulo import extrasensory`); trains "
                 "on every labelled window and classifies them all (committee and forest only)");
  std::string extrasensory;
  app.add_option("--extrasensory", extrasensory, "as --root, on the ExtraSensory folder itself (imported in memory)");
  CLI11_PARSE(app, argc, argv);

  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(0, &one);
  const bool pinned = sched_setaffinity(0, sizeof(one), &one) == 0;

  if (!root.empty() || !extrasensory.empty()) {
    std::vector<ambulo::cli::context::ImportedSession> sessions;
    if (!extrasensory.empty()) {
      sessions = OrDie(ambulo::cli::context::ImportExtraSensory(extrasensory), "extrasensory");
      root = extrasensory;
    } else {
      for (const auto& dir : OrDie(ambulo::cli::FindSessionDirs(root), "root")) {
        sessions.push_back(OrDie(ambulo::cli::context::ReadContextSession(dir), "session"));
      }
    }
    const auto wd = OrDie(ambulo::cli::context::BuildWindows(sessions, {}), "windows");
    const mc::ContextModel model = OrDie(mc::TrainContextModel(wd.data, mc::ContextParams{}), "train");
    mc::ContextData unlabelled = wd.data;
    unlabelled.labels.clear();
    const long long n = static_cast<long long>(wd.data.windows.size());
    const Rate committee =
        Measure([&] { (void)OrDie(mc::ClassifyContext(model, unlabelled), "classify"); }, n, seconds);
    const mc::BaselineModel forest = OrDie(mc::TrainBaseline(wd.data, mc::ContextParams{}, mc::ForestParams{}), "rf");
    const Rate rf = Measure([&] { (void)OrDie(mc::PredictBaseline(forest, unlabelled), "rf"); }, n, seconds);
    std::printf("{\"pinned_one_cpu\": %s, \"root\": \"%s\", \"windows\": %lld,\n", pinned ? "true" : "false",
                root.c_str(), n);
    std::printf("  \"committee\": {\"windows_per_cpu_s\": %.0f, \"windows_per_wall_s\": %.0f},\n",
                committee.per_cpu_s, committee.per_wall_s);
    std::printf("  \"baseline_forest\": {\"windows_per_cpu_s\": %.0f, \"windows_per_wall_s\": %.0f, "
                "\"ratio_to_committee\": %.3f}\n}\n",
                rf.per_cpu_s, rf.per_wall_s, rf.per_cpu_s / committee.per_cpu_s);
    return 0;
  }

  const auto train_sessions = ambulo::testing::MakeWorldSessions({.users = users, .days = days, .seed = 11});
  const auto test_sessions = ambulo::testing::MakeWorldSessions({.users = users, .days = 1, .seed = 99});

  v1::TrainContextResponse trained =
      OrDie(ambulo::services::context::TrainContext(ambulo::testing::TrainRequest(train_sessions, "", 1)), "train");
  const mc::ContextModel model = OrDie(ambulo::storage::format::ContextModelFromProto(trained.model()), "model");

  // The same windows the service classifies: whole test days, 60 s windows, local clock.
  mc::ContextData train_data, test_data;
  auto windows_of = [](const std::vector<ambulo::motion::Session>& ss, bool labelled, mc::ContextData& out) {
    out.audio_names = ss[0].audio->names;
    for (std::size_t i = 0; i < ss.size(); ++i) {
      const auto& s = ss[i];
      const double t0 = static_cast<double>(s.meta.start_time_unix_us) * 1e-6;
      const mc::LocalTimeFn clock = [&](double x) -> std::optional<mc::TimeOfDay> {
        const auto c = ambulo::storage::format::LocalTimeAt(t0 + x, s.meta.timezone);
        return mc::TimeOfDay{c.seconds_of_day, c.day_of_week};
      };
      const auto st = labelled ? mc::AppendLabelledWindows(s, static_cast<int>(i), 60, true, clock, out)
                               : mc::AppendSpanWindows(s, static_cast<int>(i), 0, 86400, 60, clock, out);
      if (!st.ok()) {
        std::fprintf(stderr, "windows: %s\n", st.ToString().c_str());
        std::exit(1);
      }
    }
  };
  windows_of(train_sessions, true, train_data);
  windows_of(test_sessions, false, test_data);
  const long long n = static_cast<long long>(test_data.windows.size());

  const Rate committee = Measure([&] { (void)OrDie(mc::ClassifyContext(model, test_data), "classify"); }, n, seconds);

  mc::ContextParams params;
  const mc::BaselineModel forest =
      OrDie(mc::TrainBaseline(train_data, params, mc::ForestParams{}), "baseline");
  const Rate baseline_forest =
      Measure([&] { (void)OrDie(mc::PredictBaseline(forest, test_data), "baseline"); }, n, seconds);

  // Plain Wi-Fi kNN: raw dBm, Euclidean, k = 3, unweighted, trained on the same windows.
  std::vector<std::string> classes = model.classes;
  std::vector<mc::WifiScan> scans;
  std::vector<int> labels;
  for (std::size_t i = 0; i < train_data.windows.size(); ++i) {
    if (!train_data.windows[i].wifi) continue;
    scans.push_back(*train_data.windows[i].wifi);
    labels.push_back(static_cast<int>(std::lower_bound(classes.begin(), classes.end(), train_data.labels[i]) -
                                      classes.begin()));
  }
  mc::WifiKnnParams plain;
  plain.representation = mc::WifiRepresentation::kRaw;
  plain.distance = mc::WifiDistance::kEuclidean;
  plain.distance_weighted = false;
  const mc::WifiKnnModel knn =
      OrDie(mc::TrainWifiKnn(scans, labels, static_cast<int>(classes.size()), plain), "knn");
  const Rate baseline_knn = Measure(
      [&] {
        for (const mc::ContextWindow& w : test_data.windows) (void)mc::PredictWifiKnn(knn, w);
      },
      n, seconds);

  // The service, in process and over gRPC: one request per test day (1440 windows).
  ambulo::services::context::ContextServiceImpl service;
  std::vector<v1::ClassifyContextRequest> requests;
  for (const auto& s : test_sessions) {
    v1::ClassifyContextRequest req;
    *req.mutable_model() = trained.model();
    *req.mutable_observations() = ambulo::testing::Observations(s);
    req.mutable_observations()->set_end_s(86400);
    requests.push_back(std::move(req));
  }
  const Rate inprocess = Measure(
      [&] {
        for (const auto& req : requests) (void)OrDie(service.ClassifyRequest(req), "service");
      },
      n, seconds);

  ambulo::services::ServerOptions server_options;
  server_options.name = "ambulo.v1.ContextService";
  ambulo::services::GrpcServer server(server_options, nullptr);
  server.AddService(&service, "ambulo.v1.ContextService");
  const int port = OrDie(server.Start(), "server");
  auto stub = v1::ContextService::NewStub(
      grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
  const Rate grpc_rate = Measure(
      [&] {
        for (const auto& req : requests) {
          grpc::ClientContext ctx;
          v1::ClassifyContextResponse resp;
          const grpc::Status st = stub->Classify(&ctx, req, &resp);
          if (!st.ok()) {
            std::fprintf(stderr, "rpc: %s\n", st.error_message().c_str());
            std::exit(1);
          }
        }
      },
      n, seconds);
  server.Shutdown();

  std::printf("{\"pinned_one_cpu\": %s, \"train_windows\": %zu, \"test_windows\": %lld, \"model_bytes\": %zu,\n",
              pinned ? "true" : "false", train_data.windows.size(), n, trained.model().payload().size());
  auto line = [&](const char* name, const Rate& r, bool last) {
    std::printf("  \"%s\": {\"windows_per_cpu_s\": %.0f, \"windows_per_wall_s\": %.0f, "
                "\"ratio_to_committee\": %.3f}%s\n",
                name, r.per_cpu_s, r.per_wall_s, r.per_cpu_s / committee.per_cpu_s, last ? "" : ",");
  };
  line("committee", committee, false);
  line("baseline_forest", baseline_forest, false);
  line("baseline_wifi_euclidean_knn", baseline_knn, false);
  line("service_inprocess", inprocess, false);
  line("service_grpc", grpc_rate, true);
  std::printf("}\n");
  return 0;
}
