"""Domain errors of the service, each one RFC 9457 problem with its HTTP status.

The service layer raises these; one exception handler (:mod:`backend.api.problems`) turns
them into ``application/problem+json``. A :class:`planner.errors.DesignError` from the loader
becomes a :class:`DesignRejectedError` carrying the engine's own message, element and field.
"""

from __future__ import annotations

from typing import Any

from planner.errors import DesignError

PROBLEM_BASE = "https://montage.invalid/problems/"

#: Loader codes that mean "too big", not "wrong": the client must send less (413).
SIZE_CODES = frozenset({"zip-too-large", "zip-too-many-files", "too-many-elements"})
#: Loader codes that mean "not a design file at all" (415).
FORMAT_CODES = frozenset({"format-unsupported"})


class ServiceError(Exception):
    """A request the service refuses, as a problem document.

    Attributes:
        status: the HTTP status.
        code: a stable machine-readable code; the problem ``type`` ends with it.
        detail: what is wrong, in words.
        extra: further members of the problem (``element``, ``field``, ``limit``, …).
    """

    status = 400
    code = "bad-request"
    title = "Bad request"

    def __init__(self, detail: str, *, code: str | None = None, **extra: Any) -> None:
        super().__init__(detail)
        self.detail = detail
        if code is not None:
            self.code = code
        self.extra = extra

    def to_problem(self) -> dict[str, Any]:
        """The RFC 9457 body."""
        return {
            "type": PROBLEM_BASE + self.code,
            "title": self.title,
            "status": self.status,
            "detail": self.detail,
            "code": self.code,
            **self.extra,
        }


class UnauthorizedError(ServiceError):
    """No credentials, or credentials that match no account."""

    status, code, title = 401, "unauthorized", "UnauthorizedError"


class NotFoundError(ServiceError):
    """No such resource for this account (another account's resources are not found either)."""

    status, code, title = 404, "not-found", "Not found"


class ConflictError(ServiceError):
    """The resource is in a state that does not allow the request."""

    status, code, title = 409, "conflict", "ConflictError"


class PayloadTooLargeError(ServiceError):
    """An upload over a size limit."""

    status, code, title = 413, "upload-too-large", "Payload too large"


class TooManyJobsError(ServiceError):
    """The account already has as many active jobs as it may."""

    status, code, title = 429, "too-many-jobs", "Too many active jobs"


class InvalidInputError(ServiceError):
    """A request whose values are wrong in a way the schema cannot say."""

    status, code, title = 422, "invalid-input", "Invalid input"


class DesignRejectedError(ServiceError):
    """An upload the loader refused; the problem is the loader's own (element, field, others)."""

    title = "Design rejected"

    def __init__(self, error: DesignError) -> None:
        problem = error.to_problem()
        super().__init__(problem["detail"], code=error.code)
        self.status = status_of_design_error(error)
        self.title = problem["title"]
        self.extra = {k: v for k, v in problem.items() if k not in ("type", "title", "detail")}
        self.extra.pop("code", None)


def status_of_design_error(error: DesignError) -> int:
    """413 for size limits, 415 for an unknown format, 422 for everything wrong inside."""
    if error.code in SIZE_CODES:
        return 413
    if error.code in FORMAT_CODES:
        return 415
    return 422
