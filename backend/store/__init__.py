"""The store: tables (:mod:`.models`) and transactions (:class:`Store`)."""

from backend.store.database import Store as Store

__all__ = ["Store"]
