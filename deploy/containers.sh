#!/usr/bin/env bash
# The container flow of Ambulo, without any image registry (docs/deploy.md).
#
#   deploy/containers.sh engine       make sure a container engine answers (starts Debian's dockerd
#                                     by hand when none does); prints `export DOCKER_HOST=...`
#   deploy/containers.sh base         Debian 12 minbase from debootstrap -> localhost/ambulo/base
#                                     (the rootfs tarball is cached between runs)
#   deploy/containers.sh builder      the builder image: build packages + source + ccache, compiles
#                                     the binary targets (-j2)
#   deploy/containers.sh images       one runtime image per binary (+ postgres, prometheus)
#   deploy/containers.sh build        base + builder + images, with timings
#   deploy/containers.sh up | down    the compose stack (deploy/compose.yaml), `up` waits until
#                                     every container is healthy
#   deploy/containers.sh sizes        image sizes
#   deploy/containers.sh engine-stop  stop a dockerd this script started
#
# Environment (all optional):
#   AMBULO_CONTAINER_CACHE  cache directory (debootstrap tarball, dockerd state, build context);
#                           default /var/cache/ambulo-containers as root, else ~/.cache/...
#   AMBULO_IMAGE_TAG        tag of every image (default dev)
#   AMBULO_CCACHE_DIR       ccache directory handed to the builder (default: `ccache -k cache_dir`;
#                           empty = compile everything in the image)
#   AMBULO_CONTAINER_SOURCE worktree (default: tracked + untracked-not-ignored files) | head
#   AMBULO_COMPOSE_PROJECT  compose project name (default ambulo)
#   AMBULO_STACK_TIMEOUT_S  how long `up` waits for health (default 180)
#   AMBULO_*_PORT           the stack's ports (see deploy/compose.yaml)
#   DOCKER_HOST             an engine to use instead of starting one
# Each step logs one JSON line {"step":..,"seconds":..} on stderr and appends it to
# $AMBULO_CONTAINER_REPORT when that is set.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
DEPLOY=$ROOT/deploy
if [ "$(id -u)" = 0 ]; then
  CACHE=${AMBULO_CONTAINER_CACHE:-/var/cache/ambulo-containers}
else
  CACHE=${AMBULO_CONTAINER_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/ambulo-containers}
fi
TAG=${AMBULO_IMAGE_TAG:-dev}
PROJECT=${AMBULO_COMPOSE_PROJECT:-ambulo}
BASE_IMAGE=localhost/ambulo/base:bookworm
BUILDER_IMAGE=localhost/ambulo/builder:$TAG
BINARY_IMAGES=(gateway worker context activity calibration trajectory cli)
SERVICE_IMAGES=(postgres prometheus)
# The Debian 20.10 client talks to Debian's dockerd and still has the classic builder.
DOCKER_BIN=$(command -v /usr/bin/docker || command -v docker || true)
export DOCKER_BUILDKIT=0
mkdir -p "$CACHE"

log() { echo "containers: $*" >&2; }
die() { echo "containers: ERROR: $*" >&2; exit 1; }
now() { date +%s.%N; }
report() {  # report STEP START [extra json fields]
  local seconds line
  seconds=$(awk -v a="$2" -v b="$(now)" 'BEGIN{printf "%.1f", b - a}')
  line="{\"step\":\"$1\",\"seconds\":$seconds${3:+,$3}}"
  echo "$line" >&2
  if [ -n "${AMBULO_CONTAINER_REPORT:-}" ]; then echo "$line" >> "$AMBULO_CONTAINER_REPORT"; fi
}
docker() { "$DOCKER_BIN" "$@"; }

# --- engine -----------------------------------------------------------------------------------

DOCKERD_DIR=$CACHE/dockerd
engine_answers() { [ -n "$DOCKER_BIN" ] && "$DOCKER_BIN" version >/dev/null 2>&1; }

engine() {
  [ -n "$DOCKER_BIN" ] || die "no docker client (apt-get install --no-install-recommends docker.io)"
  if engine_answers; then return 0; fi
  if [ -S "$DOCKERD_DIR/docker.sock" ]; then
    export DOCKER_HOST=unix://$DOCKERD_DIR/docker.sock
    if engine_answers; then return 0; fi
  fi
  [ -x /usr/sbin/dockerd ] || die "no container engine answers and /usr/sbin/dockerd is missing" \
    "(apt-get install --no-install-recommends docker.io)"
  [ "$(id -u)" = 0 ] || die "starting dockerd needs root"
  mkdir -p "$DOCKERD_DIR"
  log "starting dockerd (host networking only: no bridge, no iptables) in $DOCKERD_DIR"
  # The exec root holds unix sockets; keep its path short.
  local exec_root=/run/ambulo-dockerd
  mkdir -p "$exec_root"
  setsid /usr/sbin/dockerd --data-root "$DOCKERD_DIR/data" --exec-root "$exec_root" \
    --pidfile "$DOCKERD_DIR/dockerd.pid" -H "unix://$DOCKERD_DIR/docker.sock" \
    --iptables=false --ip6tables=false --bridge=none --ip-masq=false \
    >"$DOCKERD_DIR/dockerd.log" 2>&1 < /dev/null &
  export DOCKER_HOST=unix://$DOCKERD_DIR/docker.sock
  local i
  for i in $(seq 1 120); do
    if engine_answers; then
      touch "$DOCKERD_DIR/started-by-containers-sh"
      return 0
    fi
    sleep 0.25
  done
  tail -n 20 "$DOCKERD_DIR/dockerd.log" >&2 || true
  die "dockerd did not answer within 30 s (log: $DOCKERD_DIR/dockerd.log)"
}

engine_stop() {
  [ -f "$DOCKERD_DIR/started-by-containers-sh" ] || { log "no dockerd started by this script"; return 0; }
  local pid
  pid=$(cat "$DOCKERD_DIR/dockerd.pid" 2>/dev/null || true)
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill "$pid"
    for _ in $(seq 1 60); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
  fi
  rm -f "$DOCKERD_DIR/started-by-containers-sh"
  log "dockerd stopped"
}

image_exists() { docker image inspect "$1" >/dev/null 2>&1; }

# --- base image -------------------------------------------------------------------------------

BASE_TAR=$CACHE/base-bookworm-minbase-${AMBULO_BASE_SOURCES:-debootstrap}.tar

mirror() {
  local m=""
  if [ -f /etc/apt/sources.list.d/debian.sources ]; then
    m=$(awk '/^URIs:/{print $2; exit}' /etc/apt/sources.list.d/debian.sources)
  fi
  if [ -z "$m" ] && [ -f /etc/apt/sources.list ]; then
    m=$(awk '/^deb /{print $2; exit}' /etc/apt/sources.list)
  fi
  echo "${m:-http://deb.debian.org/debian}"
}

# Turns a debootstrapped rootfs into the cached tarball (no apt lists or caches, no docs).
# Apt sources: AMBULO_BASE_SOURCES=debootstrap (default) keeps debootstrap's `bookworm main`,
# the current point release, which is what a freshly installed host build machine has, so the
# builder compiles with the same headers as the host and its ccache hits; `host` copies the
# host's sources (with bookworm-updates and -security) for images that carry every security fix
# (then expect ccache misses when the host is older, e.g. libc6-dev from -security).
package_rootfs() {
  local rootfs=$1
  if [ "${AMBULO_BASE_SOURCES:-debootstrap}" = host ] && [ -f /etc/apt/sources.list.d/debian.sources ]; then
    cp /etc/apt/sources.list.d/debian.sources "$rootfs/etc/apt/sources.list.d/debian.sources"
    rm -f "$rootfs/etc/apt/sources.list"
  fi
  # Containers have no init: never start daemons from maintainer scripts; no docs or man pages.
  printf '#!/bin/sh\nexit 101\n' > "$rootfs/usr/sbin/policy-rc.d"
  chmod 0755 "$rootfs/usr/sbin/policy-rc.d"
  cat > "$rootfs/etc/dpkg/dpkg.cfg.d/01-ambulo-slim" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
EOF
  rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/log/*.log
  tar -C "$rootfs" --numeric-owner -cf "$BASE_TAR.tmp" .
  mv "$BASE_TAR.tmp" "$BASE_TAR"
}

base() {
  engine
  local t0
  t0=$(now)
  if [ ! -s "$BASE_TAR" ]; then
    command -v debootstrap >/dev/null || die "debootstrap missing (apt-get install debootstrap)"
    local rootfs=$CACHE/rootfs.tmp
    rm -rf "$rootfs"
    log "debootstrap --variant=minbase bookworm from $(mirror) (cached in $BASE_TAR afterwards)"
    debootstrap --variant=minbase bookworm "$rootfs" "$(mirror)" >"$CACHE/debootstrap.log" 2>&1 \
      || { tail -n 20 "$CACHE/debootstrap.log" >&2; die "debootstrap failed ($CACHE/debootstrap.log)"; }
    package_rootfs "$rootfs"
    rm -rf "$rootfs"
    report debootstrap "$t0"
    t0=$(now)
  fi
  if ! image_exists "$BASE_IMAGE"; then
    docker import "$BASE_TAR" "$BASE_IMAGE" >/dev/null
    report base-import "$t0"
  fi
}

# --- builder ----------------------------------------------------------------------------------

CONTEXT=$CACHE/context

host_ccache_dir() {
  if [ -n "${AMBULO_CCACHE_DIR+x}" ]; then echo "$AMBULO_CCACHE_DIR"; return; fi
  if command -v ccache >/dev/null; then ccache -k cache_dir 2>/dev/null || true; fi
}

# The builder's context: src/ (the source without the dashboard, whose build needs Node.js 20,
# which Debian 12 does not have) and ccache/ (hard links into the host's cache when possible).
stage_context() {
  rm -rf "$CONTEXT"
  mkdir -p "$CONTEXT/src" "$CONTEXT/ccache"
  case "${AMBULO_CONTAINER_SOURCE:-worktree}" in
    head) git -C "$ROOT" archive HEAD | tar -x -C "$CONTEXT/src" ;;
    worktree)
      (cd "$ROOT" && git ls-files -z --cached --others --exclude-standard |
         while IFS= read -r -d '' f; do [ -e "$f" ] && printf '%s\0' "$f"; done |
         tar --null -T - -cf -) | tar -x -C "$CONTEXT/src" ;;
    *) die "AMBULO_CONTAINER_SOURCE must be worktree or head" ;;
  esac
  rm -rf "$CONTEXT/src/gateway/web" "$CONTEXT/src/tests/dashboard"
  local var
  : > "$CONTEXT/locale.env"
  for var in LANG LC_ALL LC_CTYPE LC_MESSAGES; do
    if [ -n "${!var+x}" ]; then printf "%s='%s'\n" "$var" "${!var}" >> "$CONTEXT/locale.env"; fi
  done
  local cc
  cc=$(host_ccache_dir)
  if [ -n "$cc" ] && [ -d "$cc" ]; then
    cp -al "$cc/." "$CONTEXT/ccache/" 2>/dev/null || cp -a "$cc/." "$CONTEXT/ccache/"
    rm -f "$CONTEXT/ccache/ccache.conf"
  fi
  echo "$(du -sm "$CONTEXT/src" | cut -f1) $(du -sm "$CONTEXT/ccache" | cut -f1)"
}

# The binary targets the staged source has; a binary whose folder is missing (e.g. the worker
# before it landed) is left out loudly, and so is its image.
builder_targets() {
  local targets="ambulo-gateway ambulo-context ambulo-activity ambulo-calibration ambulo-trajectory ambulo-health-probe ambulo"
  if [ -f "$CONTEXT/src/services/worker/CMakeLists.txt" ]; then
    targets="$targets ambulo-worker"
  else
    log "WARNING: the source has no services/worker: no ambulo-worker binary, no worker image"
  fi
  echo "$targets"
}

builder() {
  base
  local t0 sizes
  t0=$(now)
  sizes=$(stage_context)
  report builder-context "$t0" "\"src_mb\":${sizes% *},\"ccache_mb\":${sizes#* }"
  local targets
  targets=$(builder_targets)
  t0=$(now)
  docker build --network host -f "$DEPLOY/docker/builder.Dockerfile" --build-arg "BASE=$BASE_IMAGE" \
    --build-arg "TARGETS=$targets" -t "$BUILDER_IMAGE" "$CONTEXT" >"$CACHE/builder.log" 2>&1 \
    || { tail -n 40 "$CACHE/builder.log" >&2; die "builder image failed (log: $CACHE/builder.log)"; }
  local hits misses
  hits=$(docker run --rm --network none "$BUILDER_IMAGE" \
           sh -c "awk '/^ *Hits:/{print \$2; exit}' /ccache-stats.txt")
  misses=$(docker run --rm --network none "$BUILDER_IMAGE" \
           sh -c "awk '/^ *Misses:/{print \$2; exit}' /ccache-stats.txt")
  report builder "$t0" "\"ccache_hits\":${hits:-0},\"ccache_misses\":${misses:-0}"
}

# --- runtime images ---------------------------------------------------------------------------

images() {
  engine
  image_exists "$BUILDER_IMAGE" || builder
  local name t0
  for name in "${BINARY_IMAGES[@]}" "${SERVICE_IMAGES[@]}"; do
    t0=$(now)
    if [ "$name" = worker ] && ! docker run --rm --network none "$BUILDER_IMAGE" test -x /out/bin/ambulo-worker; then
      log "WARNING: the builder has no ambulo-worker: skipping the worker image"
      continue
    fi
    docker build --network host -f "$DEPLOY/docker/$name.Dockerfile" \
      --build-arg "BASE=$BASE_IMAGE" --build-arg "BUILDER=$BUILDER_IMAGE" \
      -t "localhost/ambulo/$name:$TAG" "$DEPLOY/docker" >"$CACHE/image-$name.log" 2>&1 \
      || { tail -n 30 "$CACHE/image-$name.log" >&2; die "image $name failed (log: $CACHE/image-$name.log)"; }
    report "image-$name" "$t0" "\"mb\":$(image_mb "localhost/ambulo/$name:$TAG")"
  done
}

image_mb() { docker image inspect -f '{{.Size}}' "$1" | awk '{printf "%.0f", $1 / 1e6}'; }

sizes() {
  engine
  local name
  for name in base builder "${BINARY_IMAGES[@]}" "${SERVICE_IMAGES[@]}"; do
    local ref="localhost/ambulo/$name:$TAG"
    [ "$name" = base ] && ref=$BASE_IMAGE
    if image_exists "$ref"; then printf '%-40s %6s MB\n' "$ref" "$(image_mb "$ref")"; fi
  done
}

build_all() {
  local t0
  t0=$(now)
  base
  builder
  images
  report build-total "$t0"
}

# --- compose stack ----------------------------------------------------------------------------

STACK_DIR=$CACHE/stack-$PROJECT

compose() {
  command -v docker-compose >/dev/null || die "docker-compose missing (apt-get install --no-install-recommends docker-compose)"
  AMBULO_PROMETHEUS_CONFIG_DIR=$STACK_DIR/prometheus docker-compose -p "$PROJECT" \
    -f "$DEPLOY/compose.yaml" "$@"
}

# deploy/prometheus/ with the scrape targets moved to the stack's ports.
render_prometheus() {
  mkdir -p "$STACK_DIR/prometheus"
  cp "$DEPLOY/prometheus/alerts.yml" "$STACK_DIR/prometheus/alerts.yml"
  sed -e "s/127\.0\.0\.1:9090'/127.0.0.1:${AMBULO_PROMETHEUS_PORT:-9090}'/" \
      -e "s/127\.0\.0\.1:9460'/127.0.0.1:${AMBULO_GATEWAY_METRICS_PORT:-9460}'/" \
      -e "s/127\.0\.0\.1:9461'/127.0.0.1:${AMBULO_CONTEXT_METRICS_PORT:-9461}'/" \
      -e "s/127\.0\.0\.1:9462'/127.0.0.1:${AMBULO_ACTIVITY_METRICS_PORT:-9462}'/" \
      -e "s/127\.0\.0\.1:9463'/127.0.0.1:${AMBULO_CALIBRATION_METRICS_PORT:-9463}'/" \
      -e "s/127\.0\.0\.1:9464'/127.0.0.1:${AMBULO_TRAJECTORY_METRICS_PORT:-9464}'/" \
      -e "s/127\.0\.0\.1:9465'/127.0.0.1:${AMBULO_WORKER_METRICS_PORT:-9465}'/" \
      "$DEPLOY/prometheus/prometheus.yml" > "$STACK_DIR/prometheus/prometheus.yml"
  chmod -R a+rX "$STACK_DIR/prometheus"
}

# Waits until every long-running container reports healthy and the migrate job exited 0.
wait_healthy() {
  local deadline=$(( $(date +%s) + ${AMBULO_STACK_TIMEOUT_S:-180} ))
  local svc id state pending
  while :; do
    pending=""
    for svc in postgres gateway worker context activity calibration trajectory prometheus; do
      id=$(compose ps -q "$svc" 2>/dev/null || true)
      state=$([ -n "$id" ] && docker inspect -f '{{.State.Status}}/{{if .State.Health}}{{.State.Health.Status}}{{end}}' "$id" 2>/dev/null || echo missing)
      [ "$state" = running/healthy ] || pending="$pending $svc=$state"
    done
    id=$(compose ps -q migrate 2>/dev/null || true)
    state=$([ -n "$id" ] && docker inspect -f '{{.State.Status}}/{{.State.ExitCode}}' "$id" 2>/dev/null || echo missing)
    case "$state" in
      exited/0) ;;
      exited/*) compose logs migrate >&2 || true; die "migrate failed ($state)" ;;
      *) pending="$pending migrate=$state" ;;
    esac
    [ -z "$pending" ] && return 0
    if [ "$(date +%s)" -ge "$deadline" ]; then
      compose ps >&2 || true
      compose logs --tail 20 >&2 || true
      die "stack not healthy after ${AMBULO_STACK_TIMEOUT_S:-180} s:$pending"
    fi
    sleep 0.5
  done
}

up() {
  engine
  render_prometheus
  local t0
  t0=$(now)
  compose up -d >"$STACK_DIR/compose-up.log" 2>&1 \
    || { cat "$STACK_DIR/compose-up.log" >&2; die "docker-compose up failed"; }
  wait_healthy
  report stack-up "$t0"
}

down() {
  engine
  mkdir -p "$STACK_DIR/prometheus"
  local t0
  t0=$(now)
  compose down -v --remove-orphans -t 5 >/dev/null 2>&1 || true
  report stack-down "$t0"
}

case "${1:-}" in
  engine) engine; echo "export DOCKER_HOST=${DOCKER_HOST:-unix:///var/run/docker.sock}" ;;
  engine-stop) engine_stop ;;
  base) base ;;
  builder) builder ;;
  images) images ;;
  build) build_all ;;
  up) up ;;
  down) down ;;
  sizes) sizes ;;
  compose) shift; engine; render_prometheus; compose "$@" ;;
  *) sed -n '2,30p' "$0" >&2; exit 2 ;;
esac
