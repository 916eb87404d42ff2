# The image of docker-compose.yml's api and worker services (not built on the
# development machines, which run no Docker engine).
FROM node:20-slim AS editor
WORKDIR /webapp
COPY webapp/package.json webapp/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY webapp ./
RUN npm run build

FROM python:3.11-slim
RUN apt-get update \
    && apt-get install -y --no-install-recommends libusb-1.0-0 libgomp1 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY robobarista_core robobarista_core
COPY server server
COPY migrations migrations
# Editable, as on the development machines: the server finds alembic.ini, migrations/
# and webapp/dist next to its package. The CPU build of torch (PyPI's is CUDA, GBs).
RUN pip install --no-cache-dir --extra-index-url https://download.pytorch.org/whl/cpu -e '.[server]'
COPY --from=editor /webapp/dist webapp/dist
EXPOSE 8000
