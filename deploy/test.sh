#!/usr/bin/env bash
# Installs dependencies, builds, and runs the whole test suite (ctest). Tests that need
# PostgreSQL start their own throwaway clusters; real-data tests read $AMBULO_DATA
# (default ../shared/data next to the repository).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${AMBULO_BUILD_DIR:-$ROOT/build}
bash "$ROOT/deploy/install-deps.sh"
bash "$ROOT/deploy/build.sh"
export AMBULO_DATA=${AMBULO_DATA:-$(cd "$ROOT/.." && pwd)/shared/data}
cd "$BUILD"
ctest --output-on-failure --timeout 600 -j1 "$@"
