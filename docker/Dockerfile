# Montage for the scale-out deployment (docker/compose.yaml): one image for the API
# (`serve --executor celery`) and the workers (`worker`). Build from the repository root:
#   docker build -f docker/Dockerfile -t montage .
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# libgomp: OpenMP runtime of the geometry and solver wheels; curl: the health check.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 curl \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
# Dependencies first, so that a code change does not reinstall them.
COPY docker/requirements-service.txt /tmp/requirements-service.txt
RUN pip install --requirement /tmp/requirements-service.txt
COPY pyproject.toml README.md alembic.ini ./
COPY planner ./planner
COPY backend ./backend
COPY frontend ./frontend
RUN pip install .

RUN useradd --create-home --uid 10001 montage && mkdir -p /data && chown montage /data
USER 10001

# Beyond loopback the service must check tokens; `montage token NAME` mints one.
ENV MONTAGE_HOST=0.0.0.0 \
    MONTAGE_PORT=8000 \
    MONTAGE_AUTH=token \
    MONTAGE_DATA_DIR=/data
EXPOSE 8000
VOLUME ["/data"]
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s \
    CMD ["curl", "-fsS", "http://127.0.0.1:8000/api/health"]

ENTRYPOINT ["python", "-m", "backend.cli"]
CMD ["serve"]
