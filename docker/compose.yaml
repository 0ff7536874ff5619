# Montage on several machines' worth of processes: the API, Celery workers, Redis as the
# broker and PostgreSQL as the store (SQLite's WAL is not shared across hosts).
#   POSTGRES_PASSWORD=... docker compose -f docker/compose.yaml up --scale worker=4
#   docker compose -f docker/compose.yaml exec api python -m backend.cli token alice
name: montage

x-montage-env: &montage-env
  MONTAGE_DATABASE_URL: postgresql+psycopg://montage:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/montage
  MONTAGE_BROKER_URL: redis://redis:6379/0
  MONTAGE_AUTH: token

services:
  postgres:
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: montage
      POSTGRES_DB: montage
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U montage -d montage"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7-bookworm
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  api:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: montage:latest
    # The API migrates the database, queues jobs, reaps expired leases and wakes the workers.
    command: ["serve", "--executor", "celery"]
    environment:
      <<: *montage-env
    ports:
      # Published on the host's loopback; put a TLS proxy in front to expose it.
      - "127.0.0.1:8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    restart: unless-stopped

  worker:
    image: montage:latest
    command: ["worker", "--concurrency", "2"]
    environment:
      <<: *montage-env
    depends_on:
      api:
        condition: service_healthy
    # Planning children get killed with the worker; the reaper requeues their jobs.
    stop_grace_period: 30s
    restart: unless-stopped

volumes:
  pgdata:
  redisdata:
