# The image of docker-compose.yml's api and worker services (not built on the
# development machines, which run no Docker engine).
FROM python:3.11-slim
RUN apt-get update \
    && apt-get install -y --no-install-recommends libusb-1.0-0 libgomp1 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY robobarista_core robobarista_core
COPY server server
COPY migrations migrations
RUN pip install --no-cache-dir .
EXPOSE 8000
