#!/usr/bin/env bash
# The main job: install what is missing, build, start the local stack (PostgreSQL in
# ./.ambulo/pg, the gateway, every service and one pipeline worker), train and activate models
# from simulated labelled sessions, simulate a few patients, upload their sessions as their home
# devices would, wait until the worker has processed them, and print what was computed.
# Idempotent: a running stack is reused, models are trained once, and uploads of sessions the
# server already holds are skipped chunk by chunk.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${AMBULO_BUILD_DIR:-$ROOT/build}
DATA_DIR=${AMBULO_DATA_DIR:-$ROOT/.ambulo}
PATIENTS=${AMBULO_DEMO_PATIENTS:-3}
STUDY=${AMBULO_DEMO_STUDY:-demo}
PY=/usr/bin/python3

if [ -z "${AMBULO_DEMO_SKIP_BUILD:-}" ]; then
  bash "$ROOT/deploy/install-deps.sh"
  bash "$ROOT/deploy/build.sh"
fi

AMBULO="$BUILD/bin/ambulo"
GATEWAY=$("$AMBULO" up --data-dir "$DATA_DIR")
echo "demo: gateway at $GATEWAY" >&2
DEMO="$DATA_DIR/demo"
mkdir -p "$DEMO/models" "$DEMO/devices"

# 1. Models: trained on simulated labelled sessions (other patients and seed than the demo's),
#    stored in the database and activated. `ambulo models list` shows them.
if ! "$AMBULO" models list --data-dir "$DATA_DIR" --json | "$PY" -c '
import json, sys
active = {m["kind"] for m in json.load(sys.stdin)["models"] if m["active"]}
sys.exit(0 if {"context", "activity"} <= active else 1)'; then
  echo "demo: training models on simulated labelled sessions" >&2
  "$AMBULO" simulate "$DEMO/training" --patients 4 --days 2 --seed 101 --session-minutes 3 >/dev/null
  "$AMBULO" train context "$DEMO/training" -o "$DEMO/models/context.pb" >/dev/null
  "$AMBULO" train activity "$DEMO/training" -o "$DEMO/models/activity.pb" >/dev/null
  "$AMBULO" models add context "$DEMO/models/context.pb" --activate --data-dir "$DATA_DIR" >/dev/null
  "$AMBULO" models add activity "$DEMO/models/activity.pb" --activate --data-dir "$DATA_DIR" >/dev/null
fi
"$AMBULO" models list --data-dir "$DATA_DIR" >&2

# 2. Patients: simulated sessions uploaded by each patient's device (enrolled in the study).
"$AMBULO" simulate "$DEMO/sessions" --patients "$PATIENTS" --days 1 --seed 7 >/dev/null
SESSIONS=()
for dir in "$DEMO"/sessions/*/*/; do
  read -r patient session < <("$PY" -c 'import json,sys; m=json.load(open(sys.argv[1])); print(m["patient_id"], m["session_id"])' "$dir/session.json")
  tokfile="$DEMO/devices/$patient.json"
  if [ ! -s "$tokfile" ]; then
    "$AMBULO" device add --patient "$patient" --study "$STUDY" --gateway "$GATEWAY" --data-dir "$DATA_DIR" --json > "$tokfile.tmp"
    mv "$tokfile.tmp" "$tokfile"
    # Rehab compliance: every demo patient is prescribed 10 minutes of walking a day.
    "$AMBULO" prescribe --patient "$patient" --activity walking_normal --minutes 10 --data-dir "$DATA_DIR" >/dev/null
  fi
  token=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["token"])' "$tokfile")
  "$AMBULO" upload "$dir" --gateway "$GATEWAY" --token "$token" --json >/dev/null
  SESSIONS+=("$session")
done

# 3. Wait until the worker has processed every session (its job is done or failed).
echo "demo: waiting for the pipeline to process ${#SESSIONS[@]} sessions" >&2
for s in "${SESSIONS[@]}"; do
  for _ in $(seq 1 600); do
    state=$("$AMBULO" status "$s" --gateway "$GATEWAY" --data-dir "$DATA_DIR" --json | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["job_state"])')
    [ "$state" = done ] || [ "$state" = failed ] && break
    sleep 0.5
  done
  echo "  session $s: $state" >&2
done

# 4. What was computed. TODO(query): once `ambulo query` lands, show
#    `ambulo query patients --study $STUDY` and `ambulo query daily --patient P --json` here
#    instead of reading the tables directly.
DB_URL=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["postgres"]["database_url"])' "$DATA_DIR/stack.json")
if "$AMBULO" query --help >/dev/null 2>&1; then
  "$AMBULO" query patients --study "$STUDY" --data-dir "$DATA_DIR" || true
fi
psql "$DB_URL" -X -q -P pager=off <<'SQL'
\echo '-- daily summaries (minutes per activity, local day of the patient)'
SELECT patient_id, day, round((recorded_seconds / 60)::numeric, 1) AS recorded_min, sessions,
       (SELECT string_agg(key || ' ' || round((value::text::float8 / 60)::numeric, 1), ', ' ORDER BY value::text::float8 DESC)
          FROM jsonb_each(activity_seconds)) AS activity_min
FROM daily_summaries ORDER BY patient_id, day;
\echo '-- alerts'
SELECT patient_id, kind, severity, state, at, detail->>'message' AS message FROM alerts ORDER BY at;
\echo '-- jobs'
SELECT state, count(*) FROM jobs GROUP BY state;
SQL

cat <<MSG

Ambulo is running.
  gateway (gRPC):   $GATEWAY
  stack state:      $DATA_DIR/stack.json   (ports of every process, metrics endpoints)
  logs:             $DATA_DIR/logs/        (worker.log: one line per job)
  uploaded:         $DEMO/sessions/ (one directory per session)
  models:           $AMBULO models list --data-dir $DATA_DIR
  check a session:  $AMBULO status <session-id> --data-dir $DATA_DIR
  recompute:        $AMBULO reprocess --study $STUDY --data-dir $DATA_DIR
  stop everything:  $AMBULO down --data-dir $DATA_DIR
MSG
