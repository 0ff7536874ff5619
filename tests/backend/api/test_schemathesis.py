"""schemathesis against the published OpenAPI, in process (``from_asgi``): no 5xx, and every
response (status, content type, headers, body) as the schema says."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from backend_helpers import make_settings, wall_zip
from hypothesis import HealthCheck, settings
from schemathesis.checks import positive_data_acceptance

from backend.api import create_app
from backend.api.state import ServiceState, start_services
from backend.schemas.designs import DesignOptions
from backend.schemas.jobs import JobCreate

_TMP = Path(tempfile.mkdtemp(prefix="montage-schemathesis-"))


def _service(auth: str) -> tuple[ServiceState, str | None]:
    folder = _TMP / auth
    # No workers: jobs stay queued, so their streams end by sse_max_seconds, after 0.1 s.
    state = start_services(
        make_settings(
            folder,
            auth=auth,
            executor="none",
            sse_max_seconds=0.1,
            max_active_jobs=10**6,
            allowed_hosts=("testserver",),  # schemathesis's in-process requests name it
        )
    )
    token = state.accounts.create_token("fuzzer") if auth == "token" else None
    account = state.local_account_id or state.accounts.authenticate(token)
    # Something to find: ids 1 and 2 exist, so generated ids reach the handlers' happy paths.
    for _ in range(2):
        design = state.designs.upload(account, wall_zip(2, 1), "w.zip", DesignOptions())
        state.jobs.create(account, JobCreate(design_id=design.id))
    return state, token


_LOCAL, _ = _service("local")
_TOKEN, TOKEN = _service("token")
local_schema = schemathesis.openapi.from_asgi(
    "/api/openapi.json", create_app(_LOCAL.settings, state=_LOCAL)
)
token_schema = schemathesis.openapi.from_asgi(
    "/api/openapi.json", create_app(_TOKEN.settings, state=_TOKEN)
)
for _schema, _state in ((local_schema, _LOCAL), (token_schema, _TOKEN)):
    _schema.app.state.montage = _state  # the lifespan does not run under from_asgi


#: Uploads whose bytes are checked beyond what a schema can say, and the re-check of a stored
#: design, whose parameters are checked against its file (supports must be its elements).
UPLOADS = (
    ("POST", "/api/designs"),
    ("POST", "/api/jobs/import"),
    ("PUT", "/api/designs/{design_id}/options"),
)


def _excluded(case: schemathesis.Case) -> list[Any]:
    # An upload's bytes are checked by the engine's loader (a design) or against the stored
    # design (a plan: its hash and elements), which no schema can say: random "schema-valid"
    # bytes are rightly refused (415/422), so only that check is left out.
    if (case.operation.method.upper(), case.operation.path) in UPLOADS:
        return [positive_data_acceptance]
    return []


FUZZ = settings(max_examples=10, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.fixture(scope="module", autouse=True)
def _cleanup() -> Iterator[None]:
    yield
    _LOCAL.close()
    _TOKEN.close()
    shutil.rmtree(_TMP, ignore_errors=True)


@local_schema.parametrize()
@FUZZ
def test_the_single_user_api_conforms_to_its_schema(case: schemathesis.Case) -> None:
    case.call_and_validate(excluded_checks=_excluded(case))


@token_schema.auth(refresh_interval=None)  # get() per case: revoke takes a fresh token
class _Bearer:
    """The fuzzer's token, so that schemathesis also checks that requests without it fail."""

    def get(self, case: schemathesis.Case, context: Any) -> str | None:
        if case.operation.path == "/api/tokens/revoke":
            # It revokes the token it is called with: not the one the other cases use.
            return _TOKEN.accounts.create_token("fuzzer", "revoked")
        return TOKEN

    def set(self, case: schemathesis.Case, data: str, context: Any) -> None:
        case.headers["Authorization"] = f"Bearer {data}"


@token_schema.parametrize()
@FUZZ
def test_the_token_api_conforms_to_its_schema(case: schemathesis.Case) -> None:
    case.call_and_validate(excluded_checks=_excluded(case))
