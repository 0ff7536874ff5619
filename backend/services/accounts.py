"""Accounts and API tokens. Tokens are random, shown once, stored as their SHA-256; they may
expire, and can be revoked."""

from __future__ import annotations

import hashlib
import secrets
from datetime import timedelta

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from backend.errors import UnauthorizedError
from backend.store import Store
from backend.store.models import Account, ApiToken, utcnow

TOKEN_PREFIX = "mtg_"


def _digest(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


class AccountService:
    """Find or create accounts, mint tokens, authenticate bearers."""

    def __init__(self, store: Store) -> None:
        self.store = store

    def ensure(self, name: str) -> int:
        """The id of the account ``name``, created if needed."""
        for _ in range(2):
            try:
                with self.store.write() as s:
                    found = s.scalar(select(Account.id).where(Account.name == name))
                    if found is not None:
                        return found
                    account = Account(name=name)
                    s.add(account)
                    s.flush()
                    return account.id
            except IntegrityError:
                # Another process created it between our SELECT and INSERT (PostgreSQL).
                continue
        raise RuntimeError(f"could not create account {name!r}")

    def create_token(self, name: str, label: str = "", expires_in: timedelta | None = None) -> str:
        """A new token for account ``name`` (created if needed), valid for ``expires_in`` (None:
        until revoked); only this call ever sees it."""
        account_id = self.ensure(name)
        token = TOKEN_PREFIX + secrets.token_urlsafe(32)
        expires = utcnow() + expires_in if expires_in is not None else None
        with self.store.write() as s:
            s.add(
                ApiToken(
                    account_id=account_id,
                    token_sha256=_digest(token),
                    label=label,
                    expires_at=expires,
                )
            )
        return token

    def authenticate(self, token: str | None) -> int:
        """The account id of a bearer token, else :class:`UnauthorizedError`."""
        if not token:
            raise UnauthorizedError("send `Authorization: Bearer <token>`", code="token-missing")
        with self.store.read() as s:
            row = s.scalar(select(ApiToken).where(ApiToken.token_sha256 == _digest(token)))
            found = None if row is None else (row.account_id, row.expires_at, row.revoked_at)
        if found is None:
            raise UnauthorizedError("the token matches no account", code="token-unknown")
        account_id, expires_at, revoked_at = found
        if revoked_at is not None:
            raise UnauthorizedError(
                "the token was revoked; ask for a new one (`montage token`)", code="token-revoked"
            )
        if expires_at is not None and expires_at <= utcnow():
            raise UnauthorizedError(
                f"the token expired at {expires_at.isoformat()}; ask for a new one",
                code="token-expired",
            )
        return account_id

    def expires_at(self, token: str) -> float | None:
        """Seconds until ``token`` expires (None: it does not)."""
        with self.store.read() as s:
            when = s.scalar(
                select(ApiToken.expires_at).where(ApiToken.token_sha256 == _digest(token))
            )
        return None if when is None else (when - utcnow()).total_seconds()

    def revoke(self, token: str) -> bool:
        """Revoke ``token`` from now on; False when it matched none or was revoked already."""
        with self.store.write() as s:
            row = s.scalar(select(ApiToken).where(ApiToken.token_sha256 == _digest(token)))
            if row is None or row.revoked_at is not None:
                return False
            row.revoked_at = utcnow()
            return True
