# Multi-user deployment: PostgreSQL, the API, and the retraining worker.
# No Docker engine runs on the development machines, so this file is not tested
# here; its commands are the ones the test suite runs (`robobarista db upgrade`,
# `robobarista serve`, see server/cli.py and tests/e2e).
# The retraining worker is a PLACEHOLDER until its issue lands.
x-robobarista-env: &robobarista-env
  ROBOBARISTA_ENVIRONMENT: production
  ROBOBARISTA_DATABASE_URL: postgresql+psycopg://robobarista:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/robobarista
  ROBOBARISTA_SECRET_KEY: ${ROBOBARISTA_SECRET_KEY:?set ROBOBARISTA_SECRET_KEY}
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
    # PLACEHOLDER: the retraining worker (claims jobs with FOR UPDATE SKIP LOCKED).
    build: .
    command: sh -c "echo 'retraining worker not built yet' && sleep infinity"
    environment: *robobarista-env
    depends_on:
      api: {condition: service_healthy}

volumes:
  pgdata:
  blobs:
