# ambulo: the command-line tool (migrate, device add, upload, status, simulate, ...). The compose
# stack runs it once as the `migrate` job; the containerized test also uploads with it.
# Multi-stage like the server images: FROM the builder, then a slim Debian 12 with only the
# packages owning the libraries `ambulo` loads (stage-binaries.sh), as a non-root user.
ARG BUILDER=localhost/ambulo/builder:dev
ARG BASE=localhost/ambulo/base:bookworm
FROM ${BUILDER} AS build

FROM ${BASE}
ARG DEBIAN_FRONTEND=noninteractive
COPY --from=build /out/ambulo.packages /tmp/runtime.packages
RUN apt-get update -q \
 && xargs -a /tmp/runtime.packages apt-get install -y -q --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /tmp/runtime.packages \
 && groupadd --system --gid 10001 ambulo \
 && useradd --system --uid 10001 --gid 10001 --home-dir /work --shell /usr/sbin/nologin ambulo \
 && install -d -o 10001 -g 10001 /work
COPY --from=build /out/bin/ambulo /usr/local/bin/
USER 10001:10001
WORKDIR /work
ENTRYPOINT ["/usr/local/bin/ambulo"]
CMD ["--help"]
