"""The HTTP API: ``create_app`` builds the FastAPI application (routes under ``/api``)."""

from backend.api.app import create_app as create_app

__all__ = ["create_app"]
