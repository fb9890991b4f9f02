// `ambulo models add|list|activate`, `ambulo reprocess`, `ambulo prescribe` (issue 7).
//
// These are operator commands on the database (there is no RPC for them): each takes
// --database-url (or AMBULO_DATABASE_URL), defaulting to the local stack's database
// (--data-dir, default $AMBULO_DATA_DIR or ./.ambulo, as `ambulo up` wrote it).
//
//   ambulo models add <kind> <model.pb> [--patient P] [--activate] [--version V]
//       stores an ambulo.v1.Model file (as `ambulo train activity|context -o` write it; a file
//       that is not one is stored as a raw payload); prints the model id.
//   ambulo models list [--kind K] [--json]
//   ambulo models activate <model-id>
//   ambulo reprocess --patient P | --study S [--from T] [--to T]   (RFC 3339 session start times)
//       re-queues the sessions' process_session jobs; workers recompute them with the current
//       models, replacing the previous results.
//   ambulo prescribe --patient P --activity A --minutes M   (M <= 0 removes the prescription)
#pragma once

#include <CLI/CLI.hpp>

namespace ambulo::cli::pipeline {

void RegisterPipelineCommands(CLI::App& app);

}  // namespace ambulo::cli::pipeline
