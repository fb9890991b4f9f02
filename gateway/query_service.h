// ambulo.v1.QueryService over gRPC and as HTTP JSON, both thin translators over QueryApi.
//
// gRPC: `authorization: Bearer <user token>` metadata on every call.
// HTTP (protobuf's JSON mapping, lowerCamelCase field names; int64 values are JSON strings as
// the mapping prescribes):
//   POST /v1/QueryService/<Method>   body: the request message as JSON (empty body = {}),
//                                    response: the response message as JSON (default values
//                                    included). Methods: ListPatients, GetTimeline,
//                                    GetDailySummaries, ListAlerts, GetSession, GetCohort, WhoAmI.
//   GET  /v1/whoami                  {"user": ..., "role": ..., "studies": [...], "userId": ...}
// Errors: {"error": {"code": "PERMISSION_DENIED", "message": "..."}} with HTTP 400 (bad request
// or JSON), 401, 403, 404, 429 (rate limit), 500, 503.
//
// Thread-safety: safe to call from gRPC's and httplib's thread pools.
#pragma once

#include "ambulo/v1/query.grpc.pb.h"
#include "gateway/gateway_metrics.h"
#include "gateway/query_api.h"

namespace httplib {
class Server;
}

namespace ambulo::gateway {

class QueryServiceImpl final : public ambulo::v1::QueryService::Service {
 public:
  explicit QueryServiceImpl(QueryApi* api) : api_(api) {}

  grpc::Status ListPatients(grpc::ServerContext* context,
                            const ambulo::v1::ListPatientsRequest* request,
                            ambulo::v1::ListPatientsResponse* response) override;
  grpc::Status GetTimeline(grpc::ServerContext* context,
                           const ambulo::v1::GetTimelineRequest* request,
                           ambulo::v1::GetTimelineResponse* response) override;
  grpc::Status GetDailySummaries(grpc::ServerContext* context,
                                 const ambulo::v1::GetDailySummariesRequest* request,
                                 ambulo::v1::GetDailySummariesResponse* response) override;
  grpc::Status ListAlerts(grpc::ServerContext* context,
                          const ambulo::v1::ListAlertsRequest* request,
                          ambulo::v1::ListAlertsResponse* response) override;
  grpc::Status GetSession(grpc::ServerContext* context,
                          const ambulo::v1::GetSessionRequest* request,
                          ambulo::v1::SessionDetail* response) override;
  grpc::Status GetCohort(grpc::ServerContext* context, const ambulo::v1::GetCohortRequest* request,
                         ambulo::v1::GetCohortResponse* response) override;
  grpc::Status WhoAmI(grpc::ServerContext* context, const ambulo::v1::WhoAmIRequest* request,
                      ambulo::v1::WhoAmIResponse* response) override;

 private:
  QueryApi* api_;
};

// Registers the HTTP routes above on `server`. `api` and `metrics` (may be null) must outlive it.
void AddQueryRoutes(httplib::Server& server, QueryApi* api, GatewayMetrics* metrics);

}  // namespace ambulo::gateway
