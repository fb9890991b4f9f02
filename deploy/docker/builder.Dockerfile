# The builder image: Debian 12 with the build packages, the source, and the binary targets built.
# Every runtime image (deploy/docker/<binary>.Dockerfile) starts FROM it and copies one binary.
#
# Build context (assembled by deploy/containers.sh, never the repository itself):
#   src/      the source tree (tracked + untracked-not-ignored files, or `git archive HEAD`)
#   ccache/   a copy of the host's ccache directory (may be empty). With CCACHE_BASEDIR the
#             compiler command lines are relative, so objects the host build compiled are hits
#             here even though the paths differ; misses are compiled for real.
#   locale.env  the host's LANG / LC_* variables that are set: ccache hashes them, so the
#             build must see the same ones as the host build for its objects to hit.
ARG BASE=localhost/ambulo/base:bookworm
FROM ${BASE}

ARG DEBIAN_FRONTEND=noninteractive
# The build packages of deploy/install-deps.sh, minus what only tests, the dashboard or the demo
# need (PostgreSQL server, chromium, Python, Node.js), plus ccache.
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends \
      build-essential cmake pkg-config ccache \
      libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler \
      libeigen3-dev libopencv-core-dev libopencv-ml-dev libpq-dev \
      libgtest-dev libgmock-dev prometheus-cpp-dev libcli11-dev nlohmann-json3-dev \
      libcpp-httplib-dev libzstd-dev liblzma-dev zlib1g-dev libssl-dev \
 && rm -rf /var/lib/apt/lists/*

COPY ccache /ccache
COPY locale.env /locale.env
COPY src /src
ENV CCACHE_DIR=/ccache CCACHE_BASEDIR=/src CCACHE_NOHASHDIR=1 CCACHE_MAXSIZE=20G

# Only the binaries (no tests, benchmarks or dashboard), two jobs. The build type and the build
# directory's place relative to the source (<root>/build) match deploy/build.sh, so the compiler
# command lines equal the host's and ccache can hit.
ARG JOBS=2
ARG TARGETS="ambulo-gateway ambulo-worker ambulo-context ambulo-activity ambulo-calibration ambulo-trajectory ambulo-health-probe ambulo"
RUN set -a && . /locale.env && set +a \
 && ccache --zero-stats >/dev/null \
 && cmake -S /src -B /src/build -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >/tmp/configure.log \
 && cmake --build /src/build -j"${JOBS}" --target ${TARGETS} \
 && ccache --show-stats | tee /ccache-stats.txt \
 && /src/deploy/docker/stage-binaries.sh /src/build/bin /out ${TARGETS}
