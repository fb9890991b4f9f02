# The whole Ambulo stack on one machine: PostgreSQL, a one-shot `ambulo migrate`, the gateway,
# a pipeline worker, the four stateless services and Prometheus (scraping all of them, with
# deploy/prometheus/alerts.yml). Every container uses host networking on 127.0.0.1, so nothing
# is reachable from outside the machine; put a TLS proxy in front of the gateway to publish it.
#
# Images are built locally without any registry: deploy/containers.sh build (see docs/deploy.md).
#   deploy/containers.sh up      # = docker-compose -f deploy/compose.yaml up -d, waits until healthy
#   deploy/containers.sh down    # stops everything and removes the volumes
# Every port is a variable (defaults: docs/development.md), so a second stack (the containerized
# test) can run next to the default one. AMBULO_PG_PASSWORD is an example: set your own.
x-ambulo-service: &ambulo-service
  network_mode: host
  restart: ${AMBULO_RESTART:-unless-stopped}
  stop_grace_period: 10s
  read_only: true
  tmpfs: [/tmp]
  security_opt: ["no-new-privileges:true"]
  environment: &ambulo-env
    AMBULO_LOG_LEVEL: ${AMBULO_LOG_LEVEL:-info}
    AMBULO_HOST: 127.0.0.1

services:
  postgres:
    image: localhost/ambulo/postgres:${AMBULO_IMAGE_TAG:-dev}
    network_mode: host
    restart: ${AMBULO_RESTART:-unless-stopped}
    stop_grace_period: 30s
    environment:
      PGPORT: ${AMBULO_PG_PORT:-5432}
      AMBULO_PG_PASSWORD: ${AMBULO_PG_PASSWORD:-ambulo-example-only}
    # fsync=off only for throwaway test stacks (AMBULO_PG_FSYNC=off); keep it on otherwise.
    command: ["-c", "fsync=${AMBULO_PG_FSYNC:-on}", "-c", "max_connections=200"]
    volumes:
      - pgdata:/var/lib/ambulo-pg
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -h 127.0.0.1 -p $${PGPORT} -U ambulo -d ambulo -q"]
      interval: 1s
      timeout: 3s
      retries: 60

  migrate:
    image: localhost/ambulo/cli:${AMBULO_IMAGE_TAG:-dev}
    network_mode: host
    restart: "no"
    read_only: true
    environment:
      AMBULO_DATABASE_URL: &database-url host=127.0.0.1 port=${AMBULO_PG_PORT:-5432} dbname=ambulo user=ambulo password=${AMBULO_PG_PASSWORD:-ambulo-example-only}
    command: ["migrate", "--json"]
    depends_on:
      postgres:
        condition: service_healthy

  gateway:
    <<: *ambulo-service
    image: localhost/ambulo/gateway:${AMBULO_IMAGE_TAG:-dev}
    environment:
      <<: *ambulo-env
      AMBULO_DATABASE_URL: *database-url
      AMBULO_PORT: ${AMBULO_GATEWAY_PORT:-50051}
      AMBULO_HTTP_PORT: ${AMBULO_GATEWAY_HTTP_PORT:-8080}
      AMBULO_METRICS_PORT: ${AMBULO_GATEWAY_METRICS_PORT:-9460}
      AMBULO_ADMIN_TOKEN_FILE: /var/lib/ambulo/admin.token
    volumes:
      - gateway-state:/var/lib/ambulo
    depends_on:
      migrate:
        condition: service_completed_successfully

  worker:
    <<: *ambulo-service
    image: localhost/ambulo/worker:${AMBULO_IMAGE_TAG:-dev}
    environment:
      <<: *ambulo-env
      AMBULO_DATABASE_URL: *database-url
      AMBULO_PORT: ${AMBULO_WORKER_PORT:-50065}
      AMBULO_METRICS_PORT: ${AMBULO_WORKER_METRICS_PORT:-9465}
      AMBULO_CONTEXT_ADDR: 127.0.0.1:${AMBULO_CONTEXT_PORT:-50061}
      AMBULO_ACTIVITY_ADDR: 127.0.0.1:${AMBULO_ACTIVITY_PORT:-50062}
      AMBULO_CALIBRATION_ADDR: 127.0.0.1:${AMBULO_CALIBRATION_PORT:-50063}
      AMBULO_TRAJECTORY_ADDR: 127.0.0.1:${AMBULO_TRAJECTORY_PORT:-50064}
      AMBULO_CONCURRENCY: ${AMBULO_WORKER_CONCURRENCY:-2}
      AMBULO_RETRY_BASE_S: ${AMBULO_WORKER_RETRY_BASE_S:-5}
      AMBULO_RETRY_MAX_S: ${AMBULO_WORKER_RETRY_MAX_S:-300}
      AMBULO_POLL_S: ${AMBULO_WORKER_POLL_S:-1}
    depends_on:
      migrate:
        condition: service_completed_successfully
      context:
        condition: service_started
      activity:
        condition: service_started
      calibration:
        condition: service_started
      trajectory:
        condition: service_started

  context:
    <<: *ambulo-service
    image: localhost/ambulo/context:${AMBULO_IMAGE_TAG:-dev}
    environment:
      <<: *ambulo-env
      AMBULO_PORT: ${AMBULO_CONTEXT_PORT:-50061}
      AMBULO_METRICS_PORT: ${AMBULO_CONTEXT_METRICS_PORT:-9461}

  activity:
    <<: *ambulo-service
    image: localhost/ambulo/activity:${AMBULO_IMAGE_TAG:-dev}
    environment:
      <<: *ambulo-env
      AMBULO_PORT: ${AMBULO_ACTIVITY_PORT:-50062}
      AMBULO_METRICS_PORT: ${AMBULO_ACTIVITY_METRICS_PORT:-9462}

  calibration:
    <<: *ambulo-service
    image: localhost/ambulo/calibration:${AMBULO_IMAGE_TAG:-dev}
    environment:
      <<: *ambulo-env
      AMBULO_PORT: ${AMBULO_CALIBRATION_PORT:-50063}
      AMBULO_METRICS_PORT: ${AMBULO_CALIBRATION_METRICS_PORT:-9463}

  trajectory:
    <<: *ambulo-service
    image: localhost/ambulo/trajectory:${AMBULO_IMAGE_TAG:-dev}
    environment:
      <<: *ambulo-env
      AMBULO_PORT: ${AMBULO_TRAJECTORY_PORT:-50064}
      AMBULO_METRICS_PORT: ${AMBULO_TRAJECTORY_METRICS_PORT:-9464}

  prometheus:
    image: localhost/ambulo/prometheus:${AMBULO_IMAGE_TAG:-dev}
    network_mode: host
    restart: ${AMBULO_RESTART:-unless-stopped}
    environment:
      AMBULO_PROMETHEUS_PORT: ${AMBULO_PROMETHEUS_PORT:-9090}
    volumes:
      - ${AMBULO_PROMETHEUS_CONFIG_DIR:-./prometheus}:/etc/ambulo-prometheus:ro
      - prometheus-data:/var/lib/ambulo-prometheus

volumes:
  pgdata:
  gateway-state:
  prometheus-data:
