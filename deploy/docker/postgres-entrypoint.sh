#!/bin/sh
# Initialises $PGDATA on first start (database and role from AMBULO_PG_DB / AMBULO_PG_USER,
# password from AMBULO_PG_PASSWORD or the file AMBULO_PG_PASSWORD_FILE; scram-sha-256 over TCP),
# then runs the server in the foreground on AMBULO_PG_LISTEN (default 127.0.0.1):$PGPORT.
# Extra arguments are passed to postgres (e.g. -c fsync=off for tests).
set -eu
bin=/usr/lib/postgresql/15/bin
db=${AMBULO_PG_DB:-ambulo}
user=${AMBULO_PG_USER:-ambulo}
if [ -n "${AMBULO_PG_PASSWORD_FILE:-}" ]; then
  password=$(cat "$AMBULO_PG_PASSWORD_FILE")
else
  password=${AMBULO_PG_PASSWORD:-}
fi
if [ -z "$password" ]; then
  echo "postgres-entrypoint: set AMBULO_PG_PASSWORD or AMBULO_PG_PASSWORD_FILE" >&2
  exit 2
fi
case "$user$db" in
  *[!A-Za-z0-9_]*) echo "postgres-entrypoint: AMBULO_PG_USER/AMBULO_PG_DB must be [A-Za-z0-9_]" >&2; exit 2 ;;
esac
if [ ! -s "$PGDATA/PG_VERSION" ]; then
  pwfile=$(mktemp)
  printf '%s\n' "$password" > "$pwfile"
  "$bin/initdb" -D "$PGDATA" -U postgres --pwfile="$pwfile" -A scram-sha-256 --auth-local=peer \
    -E UTF8 --locale=C.UTF-8 >/dev/null
  rm -f "$pwfile"
  "$bin/pg_ctl" -D "$PGDATA" -o "-c listen_addresses='' -k /var/run/postgresql" -w start >/dev/null
  escaped=$(printf '%s' "$password" | sed "s/'/''/g")
  psql -h /var/run/postgresql -U postgres -d postgres -v ON_ERROR_STOP=1 -q \
    -c "CREATE ROLE $user LOGIN PASSWORD '$escaped'" -c "CREATE DATABASE $db OWNER $user"
  "$bin/pg_ctl" -D "$PGDATA" -m fast -w stop >/dev/null
  echo "postgres-entrypoint: initialised $PGDATA (database $db, role $user)" >&2
fi
exec "$bin/postgres" -D "$PGDATA" -c listen_addresses="${AMBULO_PG_LISTEN:-127.0.0.1}" \
  -p "$PGPORT" -k /var/run/postgresql "$@"
