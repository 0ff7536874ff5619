"""Montage's service: REST API, job queue and store (built on :mod:`planner`).

- :mod:`backend.settings`: the one ``Settings`` class (``MONTAGE_*`` variables).
- :mod:`backend.store`: SQLAlchemy tables and transactions (SQLite WAL or PostgreSQL), alembic.
- :mod:`backend.services`: the service layer, which owns every transaction and the job table.
- :mod:`backend.api`: thin FastAPI routers under ``/api``; errors as RFC 9457 problems.
- :mod:`backend.jobs`: the planning child process, its supervisor, the executors (embedded
  threads or Celery) and the reaper.
- :mod:`backend.cli`: ``montage serve | worker | submit | token`` and the console entry point.
"""
