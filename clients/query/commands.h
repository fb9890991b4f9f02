// CLI commands of the query side (issue 7, points 3 and 4):
//
//   ambulo user add --name N --role admin|clinician|researcher [--study S ...]
//                                         creates a user and prints its token (shown once)
//   ambulo user disable ID                disables a user (gateways drop its cached token)
//   ambulo user grant ID --study S ...    gives a user access to studies
//   ambulo study add S [--name NAME]
//   ambulo study enroll S --patient P ...
//   ambulo audit [--patient P] [--actor A] [--since T] [--limit N] [--json]
//   ambulo query patients --study S
//   ambulo query timeline --patient P --from T --to T
//   ambulo query daily --patient P --from YYYY-MM-DD --to YYYY-MM-DD
//   ambulo query alerts --study S [--patient P] [--state open|acknowledged|closed]
//   ambulo query session ID
//   ambulo query cohort --study S --from YYYY-MM-DD --to YYYY-MM-DD
//   ambulo query whoami
//
// user/study/audit work on the database (--database-url, default the local stack's from
// DIR/stack.json). `query` goes through the gateway: gRPC at --gateway host:port (default the
// local stack's), or HTTP JSON at --http URL; the token is --token / $AMBULO_TOKEN, else the local
// stack's admin token. --json prints the response message in protobuf's JSON mapping (the HTTP
// API's format); --all follows page tokens and prints all rows as one response. Times T are
// RFC 3339 UTC ("2026-12-01T08:00:00Z") or unix microseconds.
#pragma once

#include <CLI/CLI.hpp>

namespace ambulo::cli::query {

void RegisterQueryCommands(CLI::App& app);

}  // namespace ambulo::cli::query
