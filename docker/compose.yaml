# ltdsim as a cluster: the service, PostgreSQL, a Dask scheduler and N Dask workers, all
# from one image. See docker/README.md (start, scale, upgrade, back up).
#
#   cp docker/env.example docker/.env       # then set POSTGRES_PASSWORD (and API keys)
#   .venv/bin/python docker/wheelhouse.py   # the wheels the image installs from (pinned)
#   docker compose -f docker/compose.yaml up -d --build   # reads docker/.env
#   docker compose -f docker/compose.yaml up -d --scale worker=8

x-ltdsim-image: &ltdsim-image
  image: ${LTDSIM_IMAGE:-ltdsim:latest}
  restart: unless-stopped

services:
  app:
    <<: *ltdsim-image
    build:
      context: ..
      dockerfile: Dockerfile
      args:
        BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim-bookworm}
    environment:
      LTDSIM_HOST: 0.0.0.0
      LTDSIM_PORT: "8000"
      LTDSIM_DATABASE_URL: postgresql+psycopg://${POSTGRES_USER:-ltdsim}:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in docker/.env}@postgres:5432/${POSTGRES_DB:-ltdsim}
      LTDSIM_EXECUTOR: dask
      LTDSIM_DASK_SCHEDULER: tcp://scheduler:8786
      # Stable across re-created containers (whose host names change), so that a restarted
      # app resumes its own unfinished runs at once (docs/service.md, several instances).
      LTDSIM_INSTANCE_ID: app
      # From docker/.env (docs/service.md has every setting):
      LTDSIM_API_KEYS: ${LTDSIM_API_KEYS:-}
      LTDSIM_RUN_TIMEOUT_S: ${LTDSIM_RUN_TIMEOUT_S:-600}
      LTDSIM_MAX_VEHICLES: ${LTDSIM_MAX_VEHICLES:-500}
      LTDSIM_MAX_CONCURRENT_PER_CLIENT: ${LTDSIM_MAX_CONCURRENT_PER_CLIENT:-200}
      LTDSIM_CORS_ORIGINS: ${LTDSIM_CORS_ORIGINS:-}
      LTDSIM_LOG_LEVEL: ${LTDSIM_LOG_LEVEL:-info}
    ports:
      # Loopback only: put the lab's reverse proxy (TLS) in front, or widen on purpose.
      - "${LTDSIM_PUBLISH:-127.0.0.1:8000}:8000"
    volumes:
      - ltdsim-data:/data
    # Writes only to the data volume (the SQLite database if used, numba's cache):
    # docs/security.md, tested by tests/deploy/test_container.py.
    read_only: true
    depends_on:
      postgres:
        condition: service_healthy
      scheduler:
        condition: service_healthy
    # The image's HEALTHCHECK (GET /api/v1/health) applies.

  scheduler:
    <<: *ltdsim-image
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786",
              "--dashboard-address", ":8787"]
    environment:
      # A run whose worker dies is re-run on another one at most this many times, then
      # fails with a clear reason (never left "running").
      DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES: "${DASK_ALLOWED_FAILURES:-2}"
    ports:
      - "${DASK_DASHBOARD_PUBLISH:-127.0.0.1:8787}:8787"
    healthcheck:
      test: ["CMD", "python", "/opt/ltdsim/bin/ltdsim-healthcheck", "http://127.0.0.1:8787/health"]
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 10s

  worker:
    <<: *ltdsim-image
    # One single-threaded worker per container: a run is CPU-bound and single-threaded;
    # scale with `--scale worker=N` (about one per core of the host).
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1",
              "--dashboard-address", ":8789", "--local-directory", "/tmp"]
    environment:
      # Workers need only the engine: no database URL, no API keys.
      OMP_NUM_THREADS: "1"
    deploy:
      replicas: ${DASK_WORKERS:-2}
    depends_on:
      scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "/opt/ltdsim/bin/ltdsim-healthcheck", "http://127.0.0.1:8789/health"]
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 20s

  postgres:
    image: ${POSTGRES_IMAGE:-postgres:15-bookworm}
    restart: unless-stopped
    environment:
      POSTGRES_USER: ${POSTGRES_USER:-ltdsim}
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in docker/.env}
      POSTGRES_DB: ${POSTGRES_DB:-ltdsim}
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U $${POSTGRES_USER} -d $${POSTGRES_DB}"]
      interval: 5s
      timeout: 5s
      retries: 10

volumes:
  ltdsim-data:
  postgres-data:
