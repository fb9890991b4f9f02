#include "services/worker/worker.h"

#include <poll.h>
#include <unistd.h>

#include <chrono>

#include <nlohmann/json.hpp>

#include "motion/clinical/compliance.h"
#include "services/common/log.h"
#include "services/common/metrics.h"
#include "storage/db/results.h"

namespace ambulo::services::worker {
namespace {

namespace db = ambulo::storage::db;
namespace clinical = ambulo::motion::clinical;
using json = nlohmann::ordered_json;
using motion::Status;
using motion::StatusCode;
using motion::StatusOr;
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string StageOf(const std::string& step) { return step.substr(0, step.find('/')); }

// Keeps the lease of one job alive from its own thread and connection; sets `lost` when the
// lease is gone (expired and reclaimed, or the job was requeued).
class Heartbeat {
 public:
  Heartbeat(db::Pool& pool, std::int64_t job_id, std::string worker_id, double lease_s)
      : thread_([this, &pool, job_id, worker_id = std::move(worker_id), lease_s] {
          const auto period = std::chrono::milliseconds(
              static_cast<std::int64_t>(std::max(0.05, lease_s / 3.0) * 1000.0));
          std::unique_lock lock(mu_);
          while (!done_) {
            if (cv_.wait_for(lock, period, [this] { return done_; })) break;
            lock.unlock();
            auto h = pool.Acquire();
            if (h.ok()) {
              Status st = db::Heartbeat(**h, job_id, worker_id, lease_s);
              if (!st.ok() && st.code() != StatusCode::kUnavailable) {
                lost_ = true;
                LogWarn("lease lost", {{"job_id", job_id}, {"error", st.ToString()}});
              }
            }
            lock.lock();
          }
        }) {}
  ~Heartbeat() {
    {
      std::lock_guard lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  const std::atomic<bool>& lost() const { return lost_; }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::atomic<bool> lost_{false};
  std::thread thread_;
};

}  // namespace

std::string DefaultWorkerId() {
  char host[256] = {0};
  if (::gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "worker");
  return std::string(host) + "-" + std::to_string(::getpid());
}

Worker::Worker(WorkerOptions options, prometheus::Registry& registry)
    : options_(std::move(options)),
      pool_(db::PoolOptions{options_.database_url,
                            static_cast<std::size_t>(2 * std::max(1, options_.concurrency) + 2),
                            std::chrono::milliseconds(30000)}),
      stubs_(ServiceStubs::Connect(options_.context_addr, options_.activity_addr,
                                   options_.calibration_addr, options_.trajectory_addr)) {
  if (options_.worker_id.empty()) options_.worker_id = DefaultWorkerId();
  if (options_.concurrency < 1) options_.concurrency = 1;
  jobs_ = &prometheus::BuildCounter()
               .Name("ambulo_worker_jobs_total")
               .Help("Jobs finished by outcome (done, retried, failed, lease_lost)")
               .Register(registry);
  for (const char* o : {"done", "retried", "failed", "lease_lost"}) jobs_->Add({{"outcome", o}});
  job_duration_ = &prometheus::BuildHistogram()
                       .Name("ambulo_worker_job_duration_seconds")
                       .Help("Wall time of one job, claim to commit")
                       .Register(registry)
                       .Add({}, Metrics::LatencyBuckets());
  stage_ = &prometheus::BuildHistogram()
                .Name("ambulo_worker_stage_seconds")
                .Help("Wall time per pipeline stage")
                .Register(registry);
  queue_depth_ = &prometheus::BuildGauge()
                      .Name("ambulo_worker_queue_depth")
                      .Help("Queued process_session jobs")
                      .Register(registry)
                      .Add({});
  oldest_age_ = &prometheus::BuildGauge()
                     .Name("ambulo_worker_oldest_queued_age_seconds")
                     .Help("Age of the oldest eligible queued process_session job")
                     .Register(registry)
                     .Add({});
  busy_ = &prometheus::BuildGauge()
               .Name("ambulo_worker_busy")
               .Help("Job loops currently processing a job")
               .Register(registry)
               .Add({});
}

Worker::~Worker() { Stop(); }

void Worker::Start() {
  stop_ = false;
  for (int i = 0; i < options_.concurrency; ++i) threads_.emplace_back([this] { Loop(); });
  if (options_.listen) threads_.emplace_back([this] { ListenLoop(); });
  threads_.emplace_back([this] { MetricsLoop(); });
  LogInfo("worker started", {{"worker_id", options_.worker_id},
                             {"concurrency", static_cast<std::int64_t>(options_.concurrency)}});
}

void Worker::Stop() {
  stop_ = true;
  Wake();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

void Worker::Wake() {
  {
    std::lock_guard lock(wake_mu_);
    ++wake_seq_;
  }
  wake_cv_.notify_all();
}

void Worker::Loop() {
  while (!stop_) {
    std::uint64_t seen;
    {
      std::lock_guard lock(wake_mu_);
      seen = wake_seq_;
    }
    auto r = RunOne();
    if (!r.ok()) {
      LogWarn("claim failed", {{"error", r.status().ToString()}});
    } else if (*r) {
      continue;  // there may be more
    }
    std::unique_lock lock(wake_mu_);
    wake_cv_.wait_for(lock, std::chrono::milliseconds(static_cast<std::int64_t>(options_.poll_s * 1000)),
                      [&] { return stop_ || wake_seq_ != seen; });
  }
}

void Worker::ListenLoop() {
  std::unique_ptr<db::Connection> conn;
  while (!stop_) {
    if (!conn || conn->IsBroken()) {
      auto c = db::Connection::Open(options_.database_url);
      if (!c.ok() || !(*c)->Exec(std::string("LISTEN ") + db::kJobsNotifyChannel).ok()) {
        conn.reset();
        std::this_thread::sleep_for(std::chrono::seconds(1));
        continue;
      }
      conn = std::move(c).value();
    }
    pollfd pfd{PQsocket(conn->raw()), POLLIN, 0};
    if (::poll(&pfd, 1, 200) > 0) {
      if (PQconsumeInput(conn->raw()) == 0) {
        conn.reset();
        continue;
      }
      bool any = false;
      while (PGnotify* n = PQnotifies(conn->raw())) {
        any = true;
        PQfreemem(n);
      }
      if (any) Wake();
    }
  }
}

void Worker::MetricsLoop() {
  while (!stop_) {
    if (auto h = pool_.Acquire(); h.ok()) {
      if (auto d = db::QueueDepth(**h, kProcessSessionJob); d.ok()) {
        queue_depth_->Set(static_cast<double>(*d));
      }
      if (auto a = db::OldestQueuedAgeSeconds(**h, kProcessSessionJob); a.ok()) oldest_age_->Set(*a);
    }
    for (int i = 0; i < 20 && !stop_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

StatusOr<bool> Worker::RunOne() {
  AMBULO_ASSIGN_OR_RETURN(db::Pool::Handle h, pool_.Acquire());
  AMBULO_ASSIGN_OR_RETURN(std::optional<db::Job> job,
                          db::Claim(*h, options_.worker_id, {kProcessSessionJob}, options_.lease_s));
  if (!job) return false;
  busy_->Increment();
  const auto t0 = Clock::now();
  const std::string outcome = ProcessJob(*job, *h);
  const double secs = Since(t0);
  busy_->Decrement();
  job_duration_->Observe(secs);
  jobs_->Add({{"outcome", outcome}}).Increment();
  return true;
}

std::string Worker::ProcessJob(const db::Job& job, db::Connection& conn) {
  LogInfo("job claimed", {{"job_id", job.job_id},
                          {"session_id", job.session_id},
                          {"attempt", static_cast<std::int64_t>(job.attempts)},
                          {"worker_id", options_.worker_id}});
  const auto t0 = Clock::now();
  std::string result_json = "{}";
  bool permanent = false;
  Status st;
  {
    Heartbeat hb(pool_, job.job_id, options_.worker_id, options_.lease_s);
    st = ProcessAndWrite(job, conn, hb.lost(), &result_json, &permanent);
  }
  if (st.ok()) {
    LogInfo("job done", {{"job_id", job.job_id},
                         {"session_id", job.session_id},
                         {"seconds", Since(t0)},
                         {"worker_id", options_.worker_id}});
    return "done";
  }
  if (st.code() == StatusCode::kFailedPrecondition &&
      st.message().find("lease") != std::string::npos) {
    LogWarn("job abandoned: lease lost", {{"job_id", job.job_id}, {"error", st.ToString()}});
    return "lease_lost";
  }
  // Record why, then fail (retry with backoff) or give up.
  const std::string reason = st.ToString();
  if (conn.InTransaction()) static_cast<void>(conn.Exec("ROLLBACK"));
  static_cast<void>(db::SetJobResult(conn, job.job_id, result_json));
  if (permanent) {
    Status f = db::FailPermanently(conn, job.job_id, options_.worker_id, reason);
    LogError("job failed", {{"job_id", job.job_id}, {"error", reason}, {"retry", false}});
    return f.ok() ? "failed" : "lease_lost";
  }
  auto state = db::Fail(conn, job.job_id, options_.worker_id, reason, options_.retry);
  if (!state.ok()) {
    LogWarn("cannot record failure", {{"job_id", job.job_id}, {"error", state.status().ToString()}});
    return "lease_lost";
  }
  const bool gave_up = *state == "failed";
  (gave_up ? LogError : LogWarn)(gave_up ? "job failed" : "job will retry",
                                 {{"job_id", job.job_id},
                                  {"error", reason},
                                  {"attempt", static_cast<std::int64_t>(job.attempts)},
                                  {"max_attempts", static_cast<std::int64_t>(job.max_attempts)}});
  return gave_up ? "failed" : "retried";
}

Status Worker::ProcessAndWrite(const db::Job& job, db::Connection& conn,
                               const std::atomic<bool>& lease_lost, std::string* result_json,
                               bool* permanent) {
  json timing = json::object();
  if (job.session_id.empty()) {
    *permanent = true;
    return motion::InvalidArgument("process_session job without a session_id");
  }
  // Load.
  const auto t_load = Clock::now();
  std::string raw_meta;
  auto session = LoadStoredSession(conn, job.session_id, &raw_meta);
  if (!session.ok()) {
    *permanent = !IsTransient(session.status().code());
    *result_json = StepsJson({{"load", "error", session.status().ToString(), 0, "", Since(t_load)}});
    return session.status();
  }
  AMBULO_ASSIGN_OR_RETURN(db::SessionOwner owner, db::GetSessionOwner(conn, job.session_id));
  AMBULO_ASSIGN_OR_RETURN(SessionModels models, LoadModels(conn, owner.patient_id));
  timing["load_s"] = Since(t_load);
  stage_->Add({{"stage", "load"}}, Metrics::LatencyBuckets()).Observe(Since(t_load));

  // Compute.
  auto out = ProcessSession(*session, raw_meta, models, stubs_, options_.pipeline);
  if (!out.ok()) return out.status();
  for (const auto& s : out->steps) {
    stage_->Add({{"stage", StageOf(s.step)}}, Metrics::LatencyBuckets()).Observe(s.seconds);
  }
  if (options_.pause_before_commit_s > 0) {
    LogInfo("pausing before commit (testing aid)", {{"job_id", job.job_id}});
    std::this_thread::sleep_for(std::chrono::milliseconds(
        static_cast<std::int64_t>(options_.pause_before_commit_s * 1000.0)));
  }
  if (lease_lost) return motion::FailedPrecondition("lease lost before writing results");
  {
    // Immobility over the patient's timeline: this session plus the bouts just before it.
    const auto& im = options_.pipeline.immobility;
    AMBULO_ASSIGN_OR_RETURN(std::vector<db::ActivityBoutRow> prior,
                            db::BoutsBeforeSession(conn, job.session_id, im.max_still_s + im.max_gap_s));
    for (auto& a : ImmobilityAlerts(prior, out->results.activity_bouts, im)) {
      out->results.alerts.push_back(std::move(a));
    }
  }

  // Write: results, compliance alerts, job result and job done in one transaction.
  const auto t_write = Clock::now();
  AMBULO_ASSIGN_OR_RETURN(db::Transaction tx, db::Transaction::Begin(conn));
  AMBULO_ASSIGN_OR_RETURN(db::ReplaceOutcome rep, db::ReplaceSessionResults(conn, out->results));
  AMBULO_ASSIGN_OR_RETURN(std::vector<db::PrescriptionRow> rx,
                          db::ListPrescriptions(conn, owner.patient_id));
  std::int64_t compliance_alerts = 0;
  if (!rx.empty() && !rep.days.empty()) {
    std::vector<clinical::Prescription> prescriptions;
    for (const auto& p : rx) prescriptions.push_back({p.activity, p.minutes_per_day});
    AMBULO_ASSIGN_OR_RETURN(auto by_day, db::DailyActivitySeconds(conn, owner.patient_id, rep.days));
    std::vector<db::ComplianceAlertRow> alerts;
    for (const std::string& day : rep.days) {
      const auto it = by_day.find(day);
      if (it == by_day.end()) continue;
      for (const auto& r : clinical::CheckCompliance(prescriptions, it->second)) {
        if (r.met) continue;
        char msg[200];
        std::snprintf(msg, sizeof msg, "%s: %.1f of %.0f prescribed minutes on %s", r.activity.c_str(),
                      r.done_min, r.prescribed_min, day.c_str());
        db::ComplianceAlertRow a;
        a.day = day;
        a.severity = "info";
        a.detail_json = json{{"message", msg},
                             {"activity", r.activity},
                             {"prescribed_min", r.prescribed_min},
                             {"done_min", r.done_min},
                             {"fraction", r.fraction},
                             {"day", day}}
                            .dump();
        alerts.push_back(std::move(a));
      }
    }
    compliance_alerts = static_cast<std::int64_t>(alerts.size());
    AMBULO_RETURN_IF_ERROR(db::ReplaceComplianceAlerts(conn, owner.patient_id, rep.days, alerts));
  }
  timing["write_s"] = Since(t_write);
  timing["rows"] = rep.rows_written;
  timing["days"] = rep.days;
  timing["compliance_alerts"] = compliance_alerts;
  timing["worker_id"] = options_.worker_id;
  timing["attempt"] = job.attempts;
  *result_json = StepsJson(out->steps, timing.dump());
  AMBULO_RETURN_IF_ERROR(db::SetJobResult(conn, job.job_id, *result_json));
  AMBULO_RETURN_IF_ERROR(db::Complete(conn, job.job_id, options_.worker_id));
  AMBULO_RETURN_IF_ERROR(tx.Commit());
  stage_->Add({{"stage", "write"}}, Metrics::LatencyBuckets()).Observe(Since(t_write));
  return Status::Ok();
}

}  // namespace ambulo::services::worker
