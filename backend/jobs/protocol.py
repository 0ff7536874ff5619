"""What the supervisor and the child process say to each other.

The supervisor writes a :class:`ChildSpec` as JSON and starts ``python -m backend.jobs.child
SPEC``. The child writes one JSON object per line to its stdout: the engine's events as they
come (``subgoal_started``, ``subgoal_solved`` with its ``steps``, ``subgoal_failed``,
``horizon``, ``progress``), then either ``{"type": "result"}`` once the plan is in
``spec.result`` or ``{"type": "error", "code", "detail"}``. The child stops early when
``spec.cancel_file`` appears.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict

#: Events the child adds to the engine's.
RESULT, ERROR = "result", "error"


class ChildSpec(BaseModel):
    """Everything a child needs; paths are inside the job's private temporary folder."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    job_id: int
    engine: str
    design: str
    load_options: dict[str, Any]
    params: dict[str, Any]
    resume: str | None
    result: str
    cancel_file: str
    compile_dir: str | None = None
    """Where the engine compiles the NLPs (``Settings.nlp_cache``); passed to the engine only
    when set, so that an engine without the option still runs."""
    blas_threads: int | None = None
    """Threads of the BLAS under IPOPT's MUMPS, set before the engine runs (None: OpenBLAS
    keeps its own count; ``Settings.job_blas_threads``)."""
