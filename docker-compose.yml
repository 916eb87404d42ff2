# PLACEHOLDER — the platform server does not exist yet (see server/README.md).
# This file will run PostgreSQL, the API and the retraining worker for a
# multi-user deployment, with the same commands the tests run. Until then the
# only service is the database, so that the layout is in place.
services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: robobarista
      POSTGRES_PASSWORD: change-me
      POSTGRES_DB: robobarista
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U robobarista"]
      interval: 5s
      retries: 10
