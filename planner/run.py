"""The planner's entry point for scripts, the CLI and the service: parameters in, plan out.

:class:`PlannerParams` is the edge format of a planning request (validated, documented, with a
JSON Schema); :func:`configs` maps it onto the engine's one frozen configuration
(:class:`planner.config.PlannerConfig`), and :func:`plan_design` runs the receding-horizon loop of
:mod:`planner.horizon` with it. What the host decides rather than the request (where the NLPs
are compiled, the BLAS threads) comes in from the edges: the CLI and the service read it from
their environment.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, StrictBool

from planner.config import PlannerConfig
from planner.deadline import CancelToken, Deadline
from planner.design import Design
from planner.events import EventDict
from planner.horizon import run_horizon
from planner.paths import plan_paths
from planner.plan import Plan


def _number_not_text(value: Any) -> Any:
    if isinstance(value, bool | str):
        raise ValueError("must be a JSON number")
    return value


#: Numbers must be JSON numbers: ``"n_max": "2"`` or ``true`` is refused, not coerced, as the
#: schema says (``2.0`` is an integer in JSON Schema and is accepted).
JsonInt = Annotated[int, BeforeValidator(_number_not_text)]
JsonFloat = Annotated[float, BeforeValidator(_number_not_text)]


class PlannerParams(BaseModel):
    """What a user may choose for a planning run (``montage plan`` options, the API's job)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    stability: Literal["neighbors", "statics"] = Field(
        default="neighbors",
        description="ψ ranking the orders (paper §V-D.3): neighbors (fast) or statics "
        "(the equilibrium of every partial structure).",
    )
    n_max: JsonInt = Field(default=1, ge=1, le=4, description="Largest horizon n_h (§V-D.2).")
    seed: JsonInt = Field(default=0, ge=0, le=2**31 - 1, description="Seed of the restarts.")
    t_subgoal: JsonFloat = Field(default=60.0, ge=1, le=3600, description="Budget per subgoal, s.")
    time_limit_s: (
        Annotated[float, Field(ge=1, le=7 * 24 * 3600), BeforeValidator(_number_not_text)] | None
    ) = Field(default=None, description="Budget of the whole run, s.")
    paths: StrictBool = Field(
        default=True, description="Plan the motions between switches (P_full / P_RRT)."
    )
    allow_support: StrictBool = Field(
        default=True,
        description="With statics: place elements that need temporary support (flagged), "
        "rather than fail.",
    )
    max_candidates: JsonInt = Field(default=20, ge=1, le=100, description="|B'| ≤ this.")
    look_ahead: StrictBool = Field(
        default=True,
        description="Try an order that would shut a nearby unplaced part in (no straight way "
        "into its place left) after the others, and that part first.",
    )


def configs(params: PlannerParams, *, compile_dir: str | None = None) -> PlannerConfig:
    """The engine's configuration for a request: the defaults with the request's choices, and
    the NLPs compiled in ``compile_dir`` (the host's choice, not the request's: see
    :attr:`planner.config.NlpConfig.compile_dir`)."""
    base = PlannerConfig()
    search = base.search
    return replace(
        base,
        pose=replace(base.pose, seed=params.seed),
        seq=replace(base.seq, seed=params.seed),
        nlp=replace(base.nlp, compile_dir=compile_dir or None),
        search=replace(
            search,
            stab=replace(search.stab, psi=params.stability, allow_support=params.allow_support),
            max_candidates=params.max_candidates,
            way_in=replace(search.way_in, enabled=params.look_ahead),
        ),
        horizon=replace(
            base.horizon,
            n_max=params.n_max,
            t_subgoal=params.t_subgoal,
            t_total=params.time_limit_s if params.time_limit_s is not None else float("inf"),
            paths=params.paths,
        ),
    )


def plan_design(
    design: Design,
    params: PlannerParams | dict[str, Any] | None = None,
    *,
    on_event: Callable[[EventDict], None] | None = None,
    resume: Plan | None = None,
    cancel: Callable[[], bool] | None = None,
    compile_dir: str | None = None,
) -> Plan:
    """Plan a design; ``cancel`` is polled, and the run stops within about a second of it
    turning true. ``resume`` continues a partial plan exactly where it stood. ``on_event``
    gets the run's events as JSON objects (:mod:`planner.events`). ``compile_dir`` is where
    the host compiles and caches the NLPs (:attr:`planner.config.NlpConfig.compile_dir`; the
    CLI and the service take it from ``MONTAGE_NLP_CACHE``)."""
    p = params if isinstance(params, PlannerParams) else PlannerParams.model_validate(params or {})
    config = configs(p, compile_dir=compile_dir)
    token = CancelToken() if cancel is None else _PolledToken(cancel)
    return run_horizon(
        design,
        config,
        on_event=on_event,
        resume=resume,
        deadline=Deadline.never(token),
        paths=plan_paths if p.paths else None,
        parameters=p.model_dump(),
    )


class _PolledToken(CancelToken):
    """A cancel token that also asks a callable (the service's cancel flag)."""

    def __init__(self, poll: Callable[[], bool]) -> None:
        super().__init__()
        self._poll = poll

    @property
    def cancelled(self) -> bool:
        """True once cancelled or once the callable says so."""
        if not super().cancelled and self._poll():
            self.cancel()
        return super().cancelled
