#!/usr/bin/env bash
# Configures and builds Ambulo into build/ (Release with debug info, 2 jobs). Idempotent.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${AMBULO_BUILD_DIR:-$ROOT/build}
JOBS=${AMBULO_JOBS:-2}
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$BUILD" -j"$JOBS"
