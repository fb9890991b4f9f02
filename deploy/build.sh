#!/usr/bin/env bash
# Configures and builds Ambulo into build/ (Release with debug info, 2 jobs). Idempotent.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${AMBULO_BUILD_DIR:-$ROOT/build}
JOBS=${AMBULO_JOBS:-2}
LAUNCHER=()
if command -v ccache >/dev/null 2>&1; then
  # Paths relative to the checkout, so that other checkouts and the container builder
  # (deploy/containers.sh) hit the same cache entries.
  export CCACHE_BASEDIR="$ROOT" CCACHE_NOHASHDIR=true
  LAUNCHER=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo "${LAUNCHER[@]}" >/dev/null
cmake --build "$BUILD" -j"$JOBS"
