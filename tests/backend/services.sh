#!/usr/bin/env bash
# Redis and PostgreSQL on loopback for the backend's `services` tests (the Celery path).
#
#   eval "$(bash tests/backend/services.sh start)"   # starts both, prints the export lines
#   python -m pytest tests/backend -m services
#   bash tests/backend/services.sh stop
#
# Both run from a private folder (MONTAGE_SERVICES_DIR, default /tmp/montage-services), on
# their own ports (MONTAGE_REDIS_PORT 6390, MONTAGE_PG_PORT 5439), bound to 127.0.0.1: the
# machine's own redis-server and PostgreSQL cluster are not touched (scripts/test gives each
# of its runs a folder of its own and free ports). Needs Debian's
# redis-server and postgresql packages (scripts/test installs them). PostgreSQL's initdb
# refuses to run as root, so as root the cluster belongs to the `postgres` user.
set -euo pipefail

DIR=${MONTAGE_SERVICES_DIR:-/tmp/montage-services}
REDIS_PORT=${MONTAGE_REDIS_PORT:-6390}
PG_PORT=${MONTAGE_PG_PORT:-5439}
PG_BIN=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1)

say() { echo "services: $*" >&2; }

as_pg() {
  if [ "$(id -u)" -eq 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi
}

wait_for() {  # wait_for SECONDS COMMAND...
  local deadline=$((SECONDS + $1)); shift
  until "$@" >/dev/null 2>&1; do
    if ((SECONDS > deadline)); then say "timed out: $*"; return 1; fi
    sleep 0.2
  done
}

start() {
  command -v redis-server >/dev/null || { say "redis-server is not installed"; exit 1; }
  [ -x "$PG_BIN/initdb" ] || { say "PostgreSQL server binaries not found"; exit 1; }
  mkdir -p "$DIR"
  chmod 755 "$DIR"

  if ! redis-cli -p "$REDIS_PORT" ping >/dev/null 2>&1; then
    redis-server --port "$REDIS_PORT" --bind 127.0.0.1 --daemonize yes \
      --pidfile "$DIR/redis.pid" --logfile "$DIR/redis.log" --dir "$DIR" \
      --save "" --appendonly no >&2
    wait_for 20 redis-cli -p "$REDIS_PORT" ping
  fi
  say "redis on 127.0.0.1:$REDIS_PORT"

  if ! "$PG_BIN/pg_isready" -q -h 127.0.0.1 -p "$PG_PORT"; then
    if [ ! -f "$DIR/pg/PG_VERSION" ]; then
      mkdir -p "$DIR/pg"
      [ "$(id -u)" -eq 0 ] && chown postgres:postgres "$DIR/pg"
      as_pg "$PG_BIN/initdb" -D "$DIR/pg" -A trust -U montage -E UTF8 >"$DIR/initdb.log"
    fi
    as_pg "$PG_BIN/pg_ctl" -D "$DIR/pg" -l "$DIR/pg/server.log" -w -t 30 \
      -o "-p $PG_PORT -c listen_addresses=127.0.0.1 -k $DIR/pg -c fsync=off" start >&2
    wait_for 30 "$PG_BIN/pg_isready" -h 127.0.0.1 -p "$PG_PORT"
  fi
  "$PG_BIN/psql" -h 127.0.0.1 -p "$PG_PORT" -U montage -d postgres -tAc \
    "SELECT 1 FROM pg_database WHERE datname = 'montage_test'" | grep -q 1 \
    || "$PG_BIN/createdb" -h 127.0.0.1 -p "$PG_PORT" -U montage montage_test
  say "postgresql on 127.0.0.1:$PG_PORT"

  echo "export MONTAGE_TEST_REDIS_URL=redis://127.0.0.1:$REDIS_PORT/0"
  echo "export MONTAGE_TEST_POSTGRES_URL=postgresql+psycopg://montage@127.0.0.1:$PG_PORT/montage_test"
}

stop() {
  if [ -f "$DIR/redis.pid" ]; then
    redis-cli -p "$REDIS_PORT" shutdown nosave >/dev/null 2>&1 || kill "$(cat "$DIR/redis.pid")" 2>/dev/null || true
  fi
  if [ -f "$DIR/pg/postmaster.pid" ]; then
    as_pg "$PG_BIN/pg_ctl" -D "$DIR/pg" -m fast -w stop >&2 || true
  fi
  rm -rf "$DIR"
  say "stopped"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
