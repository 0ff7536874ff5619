"""The service layer: every transaction and every rule of the service lives here.

Routers call these classes and get :mod:`backend.schemas` back; rows never leave. Ownership is
checked in one place, :func:`owned`.
"""

from __future__ import annotations

from typing import TypeVar

from sqlalchemy.orm import Session

from backend.errors import NotFoundError
from backend.store.models import Design, Job

Owned = TypeVar("Owned", Design, Job)


def owned(session: Session, model: type[Owned], ident: int, account_id: int) -> Owned:
    """The row ``ident`` of ``model`` if ``account_id`` owns it, else :class:`NotFoundError`.

    Another account's resource is "not found" rather than "forbidden", so ids reveal nothing.
    """
    row = session.get(model, ident)
    if row is None or row.account_id != account_id:
        what = model.__tablename__.rstrip("s")
        raise NotFoundError(f"no {what} with id {ident}", code=f"{what}-not-found")
    return row
