"""``/api/session`` and ``/api/tokens``: the pages' login exchange, and revoking a token.

The pages never keep the token where script can read it: they send it once, in the
``Authorization`` header of ``POST /api/session``, and the answer sets an ``HttpOnly;
SameSite=Strict`` cookie that every later request (the review's websocket and images too)
carries. Scripts keep sending bearer tokens and need none of this.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response, status

from backend.api.deps import SESSION_COOKIE, AccountDep, StateDep, caller_token
from backend.schemas.common import problem_responses

router = APIRouter(tags=["session"])

TokenDep = Annotated[str | None, Depends(caller_token)]


def _clear(response: Response) -> None:
    response.delete_cookie(SESSION_COOKIE, path="/", httponly=True, samesite="strict")


@router.post(
    "/session",
    status_code=status.HTTP_204_NO_CONTENT,
    responses=problem_responses(401),
    summary="Exchange a bearer token for the pages' HttpOnly session cookie",
)
def login(
    request: Request, response: Response, state: StateDep, account: AccountDep, token: TokenDep
) -> None:
    """Set the session cookie to the bearer token (token mode; nothing to do in local mode)."""
    if state.settings.auth != "token" or token is None:
        return
    left = state.accounts.expires_at(token)
    response.set_cookie(
        SESSION_COOKIE,
        token,
        max_age=None if left is None else max(0, int(left)),
        path="/",
        httponly=True,
        samesite="strict",
        secure=request.url.scheme == "https",
    )


@router.delete(
    "/session", status_code=status.HTTP_204_NO_CONTENT, summary="Forget the session cookie"
)
def logout(response: Response) -> None:
    """Clear the session cookie (the token stays valid: revoke it to end it)."""
    _clear(response)


@router.post(
    "/tokens/revoke",
    status_code=status.HTTP_204_NO_CONTENT,
    responses=problem_responses(401),
    summary="Revoke the token of this request",
)
def revoke_token(response: Response, state: StateDep, account: AccountDep, token: TokenDep) -> None:
    """Revoke the caller's token (bearer or session cookie) from now on (nothing to do in
    local mode)."""
    if state.settings.auth == "token" and token is not None:
        state.accounts.revoke(token)
    _clear(response)
