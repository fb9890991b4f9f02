#include "clients/query/query_client.h"

#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <httplib.h>

#include <chrono>
#include <cstdlib>
#include <ctime>

#include <nlohmann/json.hpp>

#include "ambulo/v1/query.grpc.pb.h"

namespace ambulo::cli::query {
namespace {

namespace v1 = ambulo::v1;
using motion::Status;
using motion::StatusCode;

Status FromGrpc(const grpc::Status& s) {
  if (s.ok()) return Status::Ok();
  return Status(static_cast<StatusCode>(s.error_code()), s.error_message());
}

template <typename Req, typename Resp, typename Fn>
Status Invoke(v1::QueryService::Stub& stub, const Endpoint& e, const google::protobuf::Message& req,
              google::protobuf::Message* resp, Fn fn) {
  grpc::ClientContext ctx;
  if (!e.token.empty()) ctx.AddMetadata("authorization", "Bearer " + e.token);
  ctx.set_deadline(std::chrono::system_clock::now() +
                   std::chrono::milliseconds(static_cast<long>(e.timeout_s * 1000)));
  return FromGrpc((stub.*fn)(&ctx, static_cast<const Req&>(req), static_cast<Resp*>(resp)));
}

Status CallGrpc(const Endpoint& e, const std::string& method,
                const google::protobuf::Message& req, google::protobuf::Message* resp) {
  auto stub = v1::QueryService::NewStub(
      grpc::CreateChannel(e.grpc_address, grpc::InsecureChannelCredentials()));
  using S = v1::QueryService::Stub;
  if (method == "ListPatients")
    return Invoke<v1::ListPatientsRequest, v1::ListPatientsResponse>(*stub, e, req, resp,
                                                                     &S::ListPatients);
  if (method == "GetTimeline")
    return Invoke<v1::GetTimelineRequest, v1::GetTimelineResponse>(*stub, e, req, resp,
                                                                   &S::GetTimeline);
  if (method == "GetDailySummaries")
    return Invoke<v1::GetDailySummariesRequest, v1::GetDailySummariesResponse>(
        *stub, e, req, resp, &S::GetDailySummaries);
  if (method == "ListAlerts")
    return Invoke<v1::ListAlertsRequest, v1::ListAlertsResponse>(*stub, e, req, resp,
                                                                 &S::ListAlerts);
  if (method == "GetSession")
    return Invoke<v1::GetSessionRequest, v1::SessionDetail>(*stub, e, req, resp, &S::GetSession);
  if (method == "GetCohort")
    return Invoke<v1::GetCohortRequest, v1::GetCohortResponse>(*stub, e, req, resp, &S::GetCohort);
  if (method == "WhoAmI")
    return Invoke<v1::WhoAmIRequest, v1::WhoAmIResponse>(*stub, e, req, resp, &S::WhoAmI);
  return Status(StatusCode::kInvalidArgument, "unknown QueryService method " + method);
}

StatusCode CodeFromName(const std::string& name) {
  for (int c = 0; c <= 16; ++c) {
    if (name == motion::StatusCodeName(static_cast<StatusCode>(c))) return static_cast<StatusCode>(c);
  }
  return StatusCode::kUnknown;
}

Status CallHttp(const Endpoint& e, const std::string& method,
                const google::protobuf::Message& req, google::protobuf::Message* resp) {
  std::string body;
  auto st = google::protobuf::util::MessageToJsonString(req, &body);
  if (!st.ok()) return motion::Internal(std::string(st.message()));
  httplib::Client client(e.http_url);
  client.set_read_timeout(static_cast<time_t>(e.timeout_s), 0);
  httplib::Headers headers;
  if (!e.token.empty()) headers.emplace("Authorization", "Bearer " + e.token);
  auto r = client.Post(("/v1/QueryService/" + method).c_str(), headers, body, "application/json");
  if (!r) {
    return Status(StatusCode::kUnavailable,
                  "HTTP " + e.http_url + ": " + httplib::to_string(r.error()));
  }
  if (r->status != 200) {
    auto j = nlohmann::json::parse(r->body, nullptr, false);
    if (!j.is_discarded() && j.contains("error") && j["error"].is_object()) {
      return Status(CodeFromName(j["error"].value("code", "UNKNOWN")),
                    j["error"].value("message", ""));
    }
    return Status(StatusCode::kUnknown, "HTTP " + std::to_string(r->status) + ": " + r->body);
  }
  google::protobuf::util::JsonParseOptions opts;
  opts.ignore_unknown_fields = true;  // a newer server may add fields
  st = google::protobuf::util::JsonStringToMessage(r->body, resp, opts);
  if (!st.ok()) return motion::Internal("response is not JSON of the message: " + std::string(st.message()));
  return Status::Ok();
}

}  // namespace

Status Call(const Endpoint& endpoint, const std::string& method,
            const google::protobuf::Message& request, google::protobuf::Message* response) {
  response->Clear();
  return endpoint.http_url.empty() ? CallGrpc(endpoint, method, request, response)
                                   : CallHttp(endpoint, method, request, response);
}

Status CallAllPages(const Endpoint& endpoint, const std::string& method,
                    const google::protobuf::Message& request, google::protobuf::Message* response) {
  std::unique_ptr<google::protobuf::Message> req(request.New());
  req->CopyFrom(request);
  std::unique_ptr<google::protobuf::Message> page(response->New());
  response->Clear();
  const auto* req_page_field = req->GetDescriptor()->FindFieldByName("page");
  const auto* resp_page_field = response->GetDescriptor()->FindFieldByName("page");
  for (int i = 0; i < 100000; ++i) {
    AMBULO_RETURN_IF_ERROR(Call(endpoint, method, *req, page.get()));
    std::string next;
    if (resp_page_field != nullptr) {
      const auto& pr = static_cast<const v1::PageResponse&>(
          page->GetReflection()->GetMessage(*page, resp_page_field));
      next = pr.next_page_token();
    }
    response->MergeFrom(*page);
    if (next.empty() || req_page_field == nullptr) break;
    auto* preq = static_cast<v1::PageRequest*>(req->GetReflection()->MutableMessage(req.get(), req_page_field));
    preq->set_page_token(next);
  }
  if (resp_page_field != nullptr) response->GetReflection()->ClearField(response, resp_page_field);
  return Status::Ok();
}

motion::StatusOr<std::int64_t> ParseTimeMicros(const std::string& text) {
  auto bad = [&] {
    return motion::InvalidArgument("'" + text +
                                   "' is neither RFC 3339 UTC (2026-12-01T08:00:00Z) nor unix µs");
  };
  if (text.empty()) return bad();
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (*end == '\0') return static_cast<std::int64_t>(v);
  std::tm tm{};
  const char* rest = strptime(text.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
  if (rest == nullptr) return bad();
  std::int64_t micros = 0;
  if (*rest == '.') {
    ++rest;
    int digits = 0;
    while (*rest >= '0' && *rest <= '9') {
      if (digits < 6) micros = micros * 10 + (*rest - '0');
      ++digits;
      ++rest;
    }
    if (digits == 0) return bad();
    for (int d = digits; d < 6; ++d) micros *= 10;
  }
  if (std::string(rest) != "Z" && std::string(rest) != "+00:00") return bad();
  return static_cast<std::int64_t>(timegm(&tm)) * 1000000 + micros;
}

}  // namespace ambulo::cli::query
