"""Dependencies of the routes: the service state, the calling account, the services."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from backend.api.state import ServiceState
from backend.services.designs import DesignService
from backend.services.jobs import JobService
from backend.services.plans import PlanService

_bearer = HTTPBearer(auto_error=False, description="An API token (`montage token`).")


def get_state(request: Request) -> ServiceState:
    """The service state built by the app's lifespan."""
    state: ServiceState = request.app.state.montage
    return state


StateDep = Annotated[ServiceState, Depends(get_state)]


#: The HttpOnly cookie the pages' login exchange (``POST /api/session``) sets in token mode.
SESSION_COOKIE = "montage_session"


def caller_token(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> str | None:
    """The caller's token: a bearer header (scripts), else the session cookie (the pages)."""
    if credentials is not None:
        return credentials.credentials
    return request.cookies.get(SESSION_COOKIE) or None


def current_account(state: StateDep, token: Annotated[str | None, Depends(caller_token)]) -> int:
    """The calling account: the local one in single-user mode, else the token's."""
    if state.local_account_id is not None and state.settings.auth == "local":
        return state.local_account_id
    return state.accounts.authenticate(token)


AccountDep = Annotated[int, Depends(current_account)]


def _designs(state: StateDep) -> DesignService:
    return state.designs


def _jobs(state: StateDep) -> JobService:
    return state.jobs


def _plans(state: StateDep) -> PlanService:
    return state.plans


DesignsDep = Annotated[DesignService, Depends(_designs)]
JobsDep = Annotated[JobService, Depends(_jobs)]
PlansDep = Annotated[PlanService, Depends(_plans)]
