"""Accounts and API tokens. Tokens are random, shown once, stored as their SHA-256."""

from __future__ import annotations

import hashlib
import secrets

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from backend.errors import UnauthorizedError
from backend.store import Store
from backend.store.models import Account, ApiToken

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

    def create_token(self, name: str, label: str = "") -> str:
        """A new token for account ``name`` (created if needed); only this call ever sees it."""
        account_id = self.ensure(name)
        token = TOKEN_PREFIX + secrets.token_urlsafe(32)
        with self.store.write() as s:
            s.add(ApiToken(account_id=account_id, token_sha256=_digest(token), label=label))
        return token

    def authenticate(self, token: str | None) -> int:
        """The account id of a bearer token, else :class:`UnauthorizedError`."""
        if not token:
            raise UnauthorizedError("send `Authorization: Bearer <token>`", code="token-missing")
        with self.store.read() as s:
            found = s.scalar(
                select(ApiToken.account_id).where(ApiToken.token_sha256 == _digest(token))
            )
        if found is None:
            raise UnauthorizedError("the token matches no account", code="token-unknown")
        return found
