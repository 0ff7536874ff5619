"""Montage's service: REST API, job queue and store (built on :mod:`planner`)."""
