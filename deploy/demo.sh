#!/usr/bin/env bash
# The main job: install what is missing, build, start the local stack (PostgreSQL in
# ./.ambulo/pg, the gateway and every service), simulate a few patients, upload their sessions
# as their home devices would, and print where to look. Idempotent: a running stack is reused
# and uploads of sessions the server already holds are skipped chunk by chunk.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${AMBULO_BUILD_DIR:-$ROOT/build}
DATA_DIR=${AMBULO_DATA_DIR:-$ROOT/.ambulo}
PATIENTS=${AMBULO_DEMO_PATIENTS:-3}
PY=/usr/bin/python3

bash "$ROOT/deploy/install-deps.sh"
bash "$ROOT/deploy/build.sh"

AMBULO="$BUILD/bin/ambulo"
GATEWAY=$("$AMBULO" up --data-dir "$DATA_DIR")
echo "demo: gateway at $GATEWAY" >&2

DEMO="$DATA_DIR/demo"
"$AMBULO" simulate "$DEMO/sessions" --patients "$PATIENTS" --days 1 --seed 7 >/dev/null

mkdir -p "$DEMO/devices"
for dir in "$DEMO"/sessions/*/*/; do
  patient=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["patient_id"])' "$dir/session.json")
  tokfile="$DEMO/devices/$patient.json"
  if [ ! -s "$tokfile" ]; then
    "$AMBULO" device add --patient "$patient" --gateway "$GATEWAY" --data-dir "$DATA_DIR" --json > "$tokfile.tmp"
    mv "$tokfile.tmp" "$tokfile"
  fi
  token=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["token"])' "$tokfile")
  "$AMBULO" upload "$dir" --gateway "$GATEWAY" --token "$token" --json
done

cat <<MSG

Ambulo is running.
  gateway (gRPC):   $GATEWAY
  stack state:      $DATA_DIR/stack.json   (ports of every process, metrics endpoints)
  logs:             $DATA_DIR/logs/
  uploaded:         $DEMO/sessions/ (one directory per session)
  check a session:  $AMBULO status <session-id> --data-dir $DATA_DIR
  stop everything:  $AMBULO down --data-dir $DATA_DIR
MSG
