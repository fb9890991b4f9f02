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
# The containerized integration test (label `containers`: container images, compose stack,
# ~10 min with a warm cache, needs root for dockerd) runs only when asked:
# AMBULO_TEST_CONTAINERS=1 bash deploy/test.sh, or `ctest -L containers` in build/.
if [ "${AMBULO_TEST_CONTAINERS:-0}" = 1 ]; then
  ctest --output-on-failure --timeout 2400 -j1 "$@"
else
  ctest --output-on-failure --timeout 600 -j1 -LE containers "$@"
fi
