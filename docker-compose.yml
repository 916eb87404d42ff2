# Multi-user deployment: PostgreSQL, the API, and the background worker (retraining,
# scene segmentation).
# No Docker engine runs on the development machines, so this file is not tested
# here; its commands are the ones the test suite runs (`robobarista db upgrade`,
# `robobarista serve`, `robobarista worker`, see server/cli.py, tests/e2e and
# tests/server/test_learning_loop_processes.py).
# More workers: `docker compose up --scale worker=3` (they claim jobs with
# FOR UPDATE SKIP LOCKED; each job is leased, so a killed worker's job is taken again).
x-robobarista-env: &robobarista-env
  ROBOBARISTA_ENVIRONMENT: production
  ROBOBARISTA_DATABASE_URL: postgresql+psycopg://robobarista:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/robobarista
  ROBOBARISTA_SECRET_KEY: ${ROBOBARISTA_SECRET_KEY:?set ROBOBARISTA_SECRET_KEY}
  ROBOBARISTA_FIRST_ADMIN_USERNAME: ${ROBOBARISTA_FIRST_ADMIN_USERNAME:?set ROBOBARISTA_FIRST_ADMIN_USERNAME}
  ROBOBARISTA_FIRST_ADMIN_PASSWORD: ${ROBOBARISTA_FIRST_ADMIN_PASSWORD:?set ROBOBARISTA_FIRST_ADMIN_PASSWORD}
  ROBOBARISTA_DATA_DIR: /data

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: robobarista
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
      POSTGRES_DB: robobarista
    volumes: [pgdata:/var/lib/postgresql/data]
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U robobarista"]
      interval: 5s
      retries: 10

  api:
    build: .
    command: sh -c "robobarista db upgrade && robobarista serve --host 0.0.0.0 --port 8000"
    environment: *robobarista-env
    ports: ["8000:8000"]
    volumes: [blobs:/data]
    depends_on:
      postgres: {condition: service_healthy}
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/utils/health')"]
      interval: 10s
      retries: 5

  worker:
    # Claims background jobs (retrain, evaluate, scene.segment) and promotes models the
    # guard accepts; the api processes load a newly promoted model within
    # ROBOBARISTA_MODEL_POLL_S.
    build: .
    command: robobarista worker
    environment: *robobarista-env
    volumes: [blobs:/data]  # the same blob store as the api (model artefacts, clouds)
    depends_on:
      api: {condition: service_healthy}  # the api migrates the database first
    restart: unless-stopped
    # SIGTERM: the worker gives its job back to the queue at its next progress report.
    stop_grace_period: 2m

volumes:
  pgdata:
  blobs:
