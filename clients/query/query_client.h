// A client of ambulo.v1.QueryService over gRPC or over the gateway's HTTP JSON API, for the CLI
// (and tests): one Call per method name, request and response as messages.
#pragma once

#include <memory>
#include <string>

#include <google/protobuf/message.h>

#include "motion/core/status.h"

namespace ambulo::cli::query {

struct Endpoint {
  std::string grpc_address;  // host:port; used when http_url is empty
  std::string http_url;      // e.g. http://127.0.0.1:8080
  std::string token;         // user bearer token
  double timeout_s = 30.0;
};

// Calls QueryService/<method> ("ListPatients", ...). `response` must be the method's response
// type. Errors carry the server's code and message.
motion::Status Call(const Endpoint& endpoint, const std::string& method,
                    const google::protobuf::Message& request, google::protobuf::Message* response);

// Calls repeatedly, following page.next_page_token, and merges every page into `response`
// (repeated fields appended; the final page token is cleared). `request` must have a `page`
// field (PageRequest).
motion::Status CallAllPages(const Endpoint& endpoint, const std::string& method,
                            const google::protobuf::Message& request,
                            google::protobuf::Message* response);

// RFC 3339 UTC ("2026-12-01T08:00:00Z", optional fraction) or an integer of unix microseconds.
motion::StatusOr<std::int64_t> ParseTimeMicros(const std::string& text);

}  // namespace ambulo::cli::query
