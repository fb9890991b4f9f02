# ambulo-activity: the stateless activity service (ambulo.v1.ActivityService)
# Multi-stage: the builder image compiled every binary (builder.Dockerfile); this image is a slim
# Debian 12 with only the packages that own the shared libraries ambulo-activity and its health probe
# load (computed in the builder by stage-binaries.sh from ldd + dpkg -S), run as a non-root user.
# Built by deploy/containers.sh images.
ARG BUILDER=localhost/ambulo/builder:dev
ARG BASE=localhost/ambulo/base:bookworm
FROM ${BUILDER} AS build

FROM ${BASE}
ARG DEBIAN_FRONTEND=noninteractive
COPY --from=build /out/ambulo-activity.packages /tmp/runtime.packages
RUN apt-get update -q \
 && xargs -a /tmp/runtime.packages apt-get install -y -q --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /tmp/runtime.packages \
 && groupadd --system --gid 10001 ambulo \
 && useradd --system --uid 10001 --gid 10001 --home-dir /nonexistent --shell /usr/sbin/nologin ambulo
COPY --from=build /out/bin/ambulo-activity /out/bin/ambulo-health-probe /usr/local/bin/
USER 10001:10001
# Flags are also environment variables (docs/development.md). AMBULO_HOST=0.0.0.0 for a pod
# network; compose uses host networking on loopback and keeps the default 127.0.0.1.
ENV AMBULO_PORT=50062 AMBULO_METRICS_PORT=9462
EXPOSE 50062 9462 
HEALTHCHECK --interval=5s --timeout=3s --start-period=10s --retries=3 \
  CMD ambulo-health-probe --addr 127.0.0.1:${AMBULO_PORT} --timeout-ms 2000 || exit 1
ENTRYPOINT ["/usr/local/bin/ambulo-activity"]
