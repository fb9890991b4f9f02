#include "clients/query/commands.h"

#include <google/protobuf/util/json_util.h>

#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "ambulo/v1/query.pb.h"
#include "clients/command_util.h"
#include "clients/query/query_client.h"
#include "storage/db/audit.h"
#include "storage/db/auth.h"
#include "storage/db/connection.h"

namespace ambulo::cli::query {
namespace {

namespace fs = std::filesystem;
namespace db = storage::db;
namespace v1 = ambulo::v1;
using json = nlohmann::ordered_json;

// Where the local stack lives (as `ambulo up`): --data-dir, else $AMBULO_DATA_DIR, else ./.ambulo.
fs::path DataDir(const std::string& flag) {
  if (!flag.empty()) return fs::absolute(flag);
  if (const char* e = std::getenv("AMBULO_DATA_DIR"); e != nullptr && *e != '\0') {
    return fs::absolute(e);
  }
  return fs::absolute(".ambulo");
}

motion::StatusOr<json> StackJson(const fs::path& dir) {
  const fs::path file = dir / "stack.json";
  auto text = ReadFile(file);
  if (!text.ok()) {
    return motion::FailedPrecondition("no local stack at " + dir.string() +
                                      " (run `ambulo up` or pass the address)");
  }
  json j = json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return motion::FailedPrecondition(file.string() + " is not a JSON object");
  }
  return j;
}

struct DbOpts {
  std::string database_url;
  std::string data_dir;
  bool json = false;
};

void AddDbOptions(CLI::App* cmd, DbOpts& o) {
  cmd->add_option("--database-url", o.database_url,
                  "libpq connection string (default: the local stack's)");
  cmd->add_option("--data-dir", o.data_dir, "stack data directory (default $AMBULO_DATA_DIR or ./.ambulo)");
  cmd->add_flag("--json", o.json, "print JSON");
}

std::unique_ptr<db::Connection> Connect(const DbOpts& o) {
  std::string url = o.database_url;
  if (url.empty()) {
    json j = OrFail(StackJson(DataDir(o.data_dir)));
    if (j.contains("postgres") && j["postgres"].is_object()) {
      url = j["postgres"].value("database_url", "");
    }
    if (url.empty()) Fail(motion::FailedPrecondition("stack.json names no database"));
  }
  return OrFail(db::Connection::Open(url));
}

struct QueryOpts {
  std::string gateway;
  std::string http;
  std::string token;
  std::string data_dir;
  bool json = false;
  bool all = false;
  std::uint32_t page_size = 0;
  std::string page_token;
};

void AddQueryOptions(CLI::App* cmd, QueryOpts& o, bool paged) {
  cmd->add_option("--gateway", o.gateway, "gateway gRPC address host:port (default: the local stack's)");
  cmd->add_option("--http", o.http, "use the HTTP JSON API at this URL (e.g. http://127.0.0.1:8080)");
  cmd->add_option("--token", o.token, "user token (default $AMBULO_TOKEN, else the stack's admin token)");
  cmd->add_option("--data-dir", o.data_dir, "stack data directory (default $AMBULO_DATA_DIR or ./.ambulo)");
  cmd->add_flag("--json", o.json, "print the response as JSON (protobuf JSON mapping)");
  if (paged) {
    cmd->add_flag("--all", o.all, "follow page tokens and print every row");
    cmd->add_option("--page-size", o.page_size, "rows per page (0 = server default)");
    cmd->add_option("--page-token", o.page_token, "continue from a previous response's token");
  }
}

Endpoint ResolveEndpoint(const QueryOpts& o) {
  Endpoint e;
  e.token = o.token;
  if (e.token.empty()) {
    if (const char* t = std::getenv("AMBULO_TOKEN"); t != nullptr) e.token = t;
  }
  const bool need_stack = e.token.empty() || (o.gateway.empty() && o.http.empty());
  json stack;
  fs::path dir = DataDir(o.data_dir);
  if (need_stack) stack = OrFail(StackJson(dir));
  if (e.token.empty()) {
    std::string token = OrFail(ReadFile(dir / "admin.token"));
    while (!token.empty() && (token.back() == '\n' || token.back() == '\r')) token.pop_back();
    e.token = token;
  }
  e.http_url = o.http;
  e.grpc_address = o.gateway;
  if (e.http_url.empty() && e.grpc_address.empty()) e.grpc_address = stack.value("gateway", "");
  if (e.http_url.empty() && e.grpc_address.empty()) {
    Fail(motion::FailedPrecondition("the local stack has no gateway; run `ambulo up`"));
  }
  return e;
}

template <typename Req>
void SetPage(Req& req, const QueryOpts& o) {
  req.mutable_page()->set_page_size(o.page_size);
  req.mutable_page()->set_page_token(o.page_token);
}

std::string ToJson(const google::protobuf::Message& m, bool pretty) {
  std::string out;
  google::protobuf::util::JsonPrintOptions p;
  p.always_print_primitive_fields = true;
  p.add_whitespace = pretty;
  (void)google::protobuf::util::MessageToJsonString(m, &out, p);
  return out;
}

std::string Rfc3339(std::int64_t us) {
  const std::time_t s = static_cast<std::time_t>(us / 1000000 - (us % 1000000 < 0 ? 1 : 0));
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Runs one query command: call (all pages if asked), print.
void Run(const QueryOpts& o, const std::string& method, const google::protobuf::Message& req,
         google::protobuf::Message* resp, const std::function<void()>& human) {
  const Endpoint e = ResolveEndpoint(o);
  motion::Status st = o.all ? CallAllPages(e, method, req, resp) : Call(e, method, req, resp);
  if (!st.ok()) Fail(st);
  if (o.json) {
    std::cout << ToJson(*resp, false) << "\n";
  } else {
    human();
  }
}

void RegisterUser(CLI::App& app) {
  CLI::App* user = Parent(app, "user", "manage user accounts (clinicians, researchers, admins)");
  {
    struct Opts {
      DbOpts db;
      std::string name, role;
      std::vector<std::string> studies;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = user->add_subcommand("add", "create a user and print its token (shown once)");
    cmd->add_option("--name", o->name, "user name")->required();
    cmd->add_option("--role", o->role, "admin | clinician | researcher")->required();
    cmd->add_option("--study", o->studies, "study the user may read (repeatable; created if missing)");
    AddDbOptions(cmd, o->db);
    cmd->callback([o] {
      auto role = db::ParseRole(o->role);
      if (!role) {
        Fail(motion::InvalidArgument("--role: '" + o->role +
                                     "' is not one of admin, clinician, researcher"));
      }
      auto conn = Connect(o->db);
      auto creds = OrFail(db::CreateUser(*conn, o->name, *role, o->studies));
      if (o->db.json) {
        std::cout << json{{"user_id", creds.user_id}, {"name", o->name}, {"role", o->role},
                          {"studies", o->studies}, {"token", creds.token}}
                         .dump()
                  << "\n";
      } else {
        std::cout << "user " << creds.user_id << " (" << o->name << ", " << o->role << ")\n"
                  << "token (shown once): " << creds.token << "\n";
      }
    });
  }
  {
    auto o = std::make_shared<std::pair<DbOpts, std::int64_t>>();
    CLI::App* cmd = user->add_subcommand("disable", "disable a user; its token stops working");
    cmd->add_option("user-id", o->second, "user id")->required();
    AddDbOptions(cmd, o->first);
    cmd->callback([o] {
      auto conn = Connect(o->first);
      if (motion::Status st = db::DisableUser(*conn, o->second); !st.ok()) Fail(st);
      std::cout << (o->first.json ? json{{"user_id", o->second}, {"disabled", true}}.dump()
                                  : "user " + std::to_string(o->second) + " disabled")
                << "\n";
    });
  }
  {
    struct Opts {
      DbOpts db;
      std::int64_t user_id = 0;
      std::vector<std::string> studies;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = user->add_subcommand("grant", "give a user access to studies");
    cmd->add_option("user-id", o->user_id, "user id")->required();
    cmd->add_option("--study", o->studies, "study (repeatable)")->required();
    AddDbOptions(cmd, o->db);
    cmd->callback([o] {
      auto conn = Connect(o->db);
      for (const auto& s : o->studies) {
        if (motion::Status st = db::GrantStudy(*conn, o->user_id, s); !st.ok()) Fail(st);
      }
      std::cout << (o->db.json ? json{{"user_id", o->user_id}, {"studies", o->studies}}.dump()
                               : "granted")
                << "\n";
    });
  }
}

void RegisterStudy(CLI::App& app) {
  CLI::App* study = Parent(app, "study", "manage studies and their patients");
  {
    struct Opts {
      DbOpts db;
      std::string id, name;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = study->add_subcommand("add", "create a study (idempotent)");
    cmd->add_option("study", o->id, "study id")->required();
    cmd->add_option("--name", o->name, "display name (default: the id)");
    AddDbOptions(cmd, o->db);
    cmd->callback([o] {
      auto conn = Connect(o->db);
      if (motion::Status st = db::EnsureStudy(*conn, o->id, o->name); !st.ok()) Fail(st);
      std::cout << (o->db.json ? json{{"study_id", o->id}}.dump() : "study " + o->id) << "\n";
    });
  }
  {
    struct Opts {
      DbOpts db;
      std::string id;
      std::vector<std::string> patients;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = study->add_subcommand("enroll", "enroll existing patients in a study");
    cmd->add_option("study", o->id, "study id")->required();
    cmd->add_option("--patient", o->patients, "patient id (repeatable)")->required();
    AddDbOptions(cmd, o->db);
    cmd->callback([o] {
      auto conn = Connect(o->db);
      auto tx = OrFail(db::Transaction::Begin(*conn));
      if (motion::Status st = db::EnsureStudy(*conn, o->id); !st.ok()) Fail(st);
      for (const auto& p : o->patients) {
        motion::Status st = db::EnrollPatient(*conn, o->id, p);
        if (st.code() == motion::StatusCode::kFailedPrecondition) {
          Fail(motion::NotFound("--patient: unknown patient '" + p + "'"));
        }
        if (!st.ok()) Fail(st);
      }
      if (motion::Status st = tx.Commit(); !st.ok()) Fail(st);
      std::cout << (o->db.json ? json{{"study_id", o->id}, {"enrolled", o->patients}}.dump()
                               : "enrolled " + std::to_string(o->patients.size()) +
                                     " patient(s) in " + o->id)
                << "\n";
    });
  }
}

void RegisterAudit(CLI::App& app) {
  struct Opts {
    DbOpts db;
    std::string patient, actor, since;
    int limit = 1000;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand("audit", "list audit log entries (who read what, when)");
  cmd->add_option("--patient", o->patient, "only entries about this patient (real id)");
  cmd->add_option("--actor", o->actor, "only entries of this actor (e.g. user:3)");
  cmd->add_option("--since", o->since, "only entries at or after (RFC 3339 UTC or unix µs)");
  cmd->add_option("--limit", o->limit, "at most this many entries")->capture_default_str();
  AddDbOptions(cmd, o->db);
  cmd->callback([o] {
    db::AuditFilter f;
    f.patient_id = o->patient;
    f.actor = o->actor;
    if (!o->since.empty()) f.since_us = OrFail(ParseTimeMicros(o->since));
    f.limit = o->limit;
    auto conn = Connect(o->db);
    auto entries = OrFail(db::ListAudit(*conn, f));
    if (o->db.json) {
      json arr = json::array();
      for (const auto& e : entries) {
        json detail = json::parse(e.detail_json, nullptr, false);
        arr.push_back({{"audit_id", e.audit_id}, {"at", Rfc3339(e.at_us)}, {"at_unix_us", e.at_us},
                       {"actor", e.actor}, {"action", e.action}, {"patient_id", e.patient_id},
                       {"study_id", e.study_id},
                       {"detail", detail.is_discarded() ? json(e.detail_json) : detail}});
      }
      std::cout << json{{"entries", arr}}.dump() << "\n";
    } else {
      for (const auto& e : entries) {
        std::cout << Rfc3339(e.at_us) << "  " << e.actor << "  " << e.action << "  "
                  << (e.patient_id.empty() ? "-" : e.patient_id) << "  "
                  << (e.study_id.empty() ? "-" : e.study_id) << "  " << e.detail_json << "\n";
      }
    }
  });
}

void RegisterQuery(CLI::App& app) {
  CLI::App* q = app.add_subcommand("query", "read results through the gateway's QueryService");
  q->require_subcommand(1);
  {
    auto o = std::make_shared<std::pair<QueryOpts, std::string>>();
    CLI::App* cmd = q->add_subcommand("patients", "the patients of a study, today's summary, open alerts");
    cmd->add_option("--study", o->second, "study id")->required();
    AddQueryOptions(cmd, o->first, true);
    cmd->callback([o] {
      v1::ListPatientsRequest req;
      req.set_study_id(o->second);
      SetPage(req, o->first);
      v1::ListPatientsResponse resp;
      Run(o->first, "ListPatients", req, &resp, [&] {
        for (const auto& p : resp.patients()) {
          double today = 0;
          for (const auto& m : p.today().minutes()) today += m.minutes();
          std::cout << p.patient_id() << "  " << p.timezone() << "  last upload "
                    << (p.last_upload_unix_us() ? Rfc3339(p.last_upload_unix_us()) : "-")
                    << "  today " << today << " min  open alerts " << p.open_alerts_size() << "\n";
        }
        if (!resp.page().next_page_token().empty()) {
          std::cout << "next page: --page-token " << resp.page().next_page_token() << "\n";
        }
      });
    });
  }
  {
    struct Opts {
      QueryOpts q;
      std::string patient, from, to;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = q->add_subcommand("timeline", "a patient's activity bouts and contexts");
    cmd->add_option("--patient", o->patient, "patient id (pseudonym for researchers)")->required();
    cmd->add_option("--from", o->from, "start (RFC 3339 UTC or unix µs)")->required();
    cmd->add_option("--to", o->to, "end, exclusive")->required();
    AddQueryOptions(cmd, o->q, true);
    cmd->callback([o] {
      v1::GetTimelineRequest req;
      req.set_patient_id(o->patient);
      req.mutable_range()->set_start_unix_us(OrFail(ParseTimeMicros(o->from)));
      req.mutable_range()->set_end_unix_us(OrFail(ParseTimeMicros(o->to)));
      SetPage(req, o->q);
      v1::GetTimelineResponse resp;
      Run(o->q, "GetTimeline", req, &resp, [&] {
        std::cout << resp.patient_id() << " (" << resp.timezone() << ")\n";
        for (const auto& b : resp.bouts()) {
          std::cout << "  " << Rfc3339(b.start_unix_us()) << " .. " << Rfc3339(b.end_unix_us())
                    << "  " << b.activity() << "  [" << b.context() << "]\n";
        }
        for (const auto& c : resp.contexts()) {
          std::cout << "  context " << Rfc3339(c.start_unix_us()) << " .. "
                    << Rfc3339(c.end_unix_us()) << "  " << c.context() << "\n";
        }
      });
    });
  }
  {
    struct Opts {
      QueryOpts q;
      std::string patient, from, to;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = q->add_subcommand("daily", "a patient's daily summaries (minutes per activity per context)");
    cmd->add_option("--patient", o->patient, "patient id (pseudonym for researchers)")->required();
    cmd->add_option("--from", o->from, "first day YYYY-MM-DD (patient's zone)")->required();
    cmd->add_option("--to", o->to, "last day, inclusive")->required();
    AddQueryOptions(cmd, o->q, true);
    cmd->callback([o] {
      v1::GetDailySummariesRequest req;
      req.set_patient_id(o->patient);
      req.set_from_day(o->from);
      req.set_to_day(o->to);
      SetPage(req, o->q);
      v1::GetDailySummariesResponse resp;
      Run(o->q, "GetDailySummaries", req, &resp, [&] {
        for (const auto& s : resp.summaries()) {
          std::cout << s.day() << " (" << s.timezone() << ")";
          for (const auto& m : s.minutes()) {
            std::cout << "  " << m.context() << "/" << m.activity() << " " << m.minutes();
          }
          std::cout << "\n";
        }
      });
    });
  }
  {
    struct Opts {
      QueryOpts q;
      std::string study, patient, state;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = q->add_subcommand("alerts", "alerts of a study or patient, newest first");
    cmd->add_option("--study", o->study, "study id");
    cmd->add_option("--patient", o->patient, "patient id (pseudonym for researchers)");
    cmd->add_option("--state", o->state, "open | acknowledged | closed");
    AddQueryOptions(cmd, o->q, true);
    cmd->callback([o] {
      v1::ListAlertsRequest req;
      req.set_study_id(o->study);
      req.set_patient_id(o->patient);
      req.set_state(o->state);
      SetPage(req, o->q);
      v1::ListAlertsResponse resp;
      Run(o->q, "ListAlerts", req, &resp, [&] {
        for (const auto& a : resp.alerts()) {
          std::cout << Rfc3339(a.at_unix_us()) << "  " << a.patient_id() << "  " << a.kind()
                    << "  " << a.state() << "  " << a.message() << "\n";
        }
      });
    });
  }
  {
    auto o = std::make_shared<std::pair<QueryOpts, std::string>>();
    CLI::App* cmd = q->add_subcommand("session", "a session's status, data quality, calibration, trajectory");
    cmd->add_option("session-id", o->second, "session UUID")->required();
    AddQueryOptions(cmd, o->first, false);
    cmd->callback([o] {
      v1::GetSessionRequest req;
      req.set_session_id(o->second);
      v1::SessionDetail resp;
      Run(o->first, "GetSession", req, &resp, [&] { std::cout << ToJson(resp, true) << "\n"; });
    });
  }
  {
    struct Opts {
      QueryOpts q;
      std::string study, from, to;
    };
    auto o = std::make_shared<Opts>();
    CLI::App* cmd = q->add_subcommand("cohort", "per day and activity: minutes over the study's patients");
    cmd->add_option("--study", o->study, "study id")->required();
    cmd->add_option("--from", o->from, "first day YYYY-MM-DD")->required();
    cmd->add_option("--to", o->to, "last day, inclusive")->required();
    AddQueryOptions(cmd, o->q, true);
    cmd->callback([o] {
      v1::GetCohortRequest req;
      req.set_study_id(o->study);
      req.set_from_day(o->from);
      req.set_to_day(o->to);
      SetPage(req, o->q);
      v1::GetCohortResponse resp;
      Run(o->q, "GetCohort", req, &resp, [&] {
        for (const auto& d : resp.days()) {
          std::cout << d.day() << "  " << d.activity() << "  n=" << d.patients() << "  mean "
                    << d.mean_minutes() << "  median " << d.median_minutes() << "  IQR "
                    << d.q1_minutes() << ".." << d.q3_minutes() << " min\n";
        }
      });
    });
  }
  {
    auto o = std::make_shared<QueryOpts>();
    CLI::App* cmd = q->add_subcommand("whoami", "the caller's name, role and studies");
    AddQueryOptions(cmd, *o, false);
    cmd->callback([o] {
      v1::WhoAmIRequest req;
      v1::WhoAmIResponse resp;
      Run(*o, "WhoAmI", req, &resp, [&] {
        std::cout << resp.user() << " (" << resp.role() << ")";
        for (const auto& s : resp.studies()) std::cout << " " << s;
        std::cout << "\n";
      });
    });
  }
}

}  // namespace

void RegisterQueryCommands(CLI::App& app) {
  RegisterUser(app);
  RegisterStudy(app);
  RegisterAudit(app);
  RegisterQuery(app);
}

}  // namespace ambulo::cli::query
