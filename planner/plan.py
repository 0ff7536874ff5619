"""The plan: ``montage.plan/1``, the result of a planning run, JSON in and out.

A plan holds what a reviewer, a report and :mod:`planner.verify` need without the solver that
made it: the design's id and hash, the parameters, the robot models (so that the plan replays
without the design's robot file), one :class:`PlanStep` per placed element — its order, the
actions with agents and times, the sampled joint trajectories of both agents, who holds the
element when and with which grasp, ψ after the step, the step's bound timings, restarts and
RRT use, a "needs support" flag — and a :class:`PlanSummary` with the totals of Table III of
the paper.

It is a pydantic model because it is an edge format (files, the API, the store); the planner
builds it from its own frozen dataclasses at the end of each subgoal.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, computed_field, model_validator

from planner.logic import ActionName
from planner.outcome import Outcome as RunOutcome

PLAN_FORMAT = "montage.plan/1"

Bound = Literal["stab", "wayin", "pose", "seq", "full", "rrt"]
Outcome = Literal["feasible", "infeasible", "timeout", "skipped"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _derived_out(cls, data: Any) -> Any:
        # The computed fields (an outcome, a diagnosis) are written out but never read in:
        # they are derived afresh, so a file's copy can never disagree with its plan.
        if isinstance(data, dict) and cls.__pydantic_computed_fields__:
            data = {k: v for k, v in data.items() if k not in cls.__pydantic_computed_fields__}
        return data


class ActionRecord(_Model):
    """One symbolic action of a step (Table II), with its agent and time window."""

    action: ActionName = Field(description="pick, liftUp, handover or place.")
    agent: str = Field(description="Agent that acts (crane, mobile).")
    element: str = Field(description="Element acted on.")
    t_start: float = Field(ge=0, description="Start, seconds from the start of the step.")
    t_end: float = Field(ge=0, description="End, seconds from the start of the step.")


class Trajectory(_Model):
    """Sampled joint trajectory of one agent over a step.

    ``t`` is (n,) seconds from the start of the step, increasing; ``q`` is (n, n_dof) joint
    values in the order of the agent's ``joint_names`` in :attr:`Plan.robots`.
    """

    agent: str
    t: list[float]
    q: list[list[float]]


class Holding(_Model):
    """Who holds the element over which time window, and the grasp (held-in-gripper pose)."""

    agent: str
    t_start: float
    t_end: float
    grasp_position: list[float] = Field(description="(3,) element origin in the gripper frame, m.")
    grasp_quaternion_wxyz: list[float] = Field(description="(4,) element orientation in it.")
    by: Literal["touch", "sling"] = Field(
        default="touch",
        description="touch: the tool touches the element; sling: it hangs from the crane's "
        "sling (robot file tool.sling), the hook that far above its top.",
    )


class BoundTiming(_Model):
    """One call of a bound for this step (the rows behind Table III)."""

    bound: Bound
    seconds: float = Field(ge=0, description="Wall time.")
    outcome: Outcome
    restarts: int = Field(default=0, ge=0)
    reason: str | None = Field(default=None, description="Why it failed, in words.")
    candidate: list[str] = Field(
        default_factory=list,
        description="The placement order this call tried (empty for P_stab, which scores all).",
    )


class PlanStep(_Model):
    """One placed element."""

    order: int = Field(ge=0, description="Position in the construction sequence, from 0.")
    subgoal: int = Field(ge=0, description="Index of the subgoal (horizon window) that placed it.")
    element: str
    actions: list[ActionRecord] = Field(default_factory=list)
    duration: float = Field(default=0.0, ge=0, description="Duration of the step's motions, s.")
    trajectories: list[Trajectory] = Field(default_factory=list)
    holding: list[Holding] = Field(default_factory=list)
    psi: float | None = Field(default=None, description="Stability value ψ after the step.")
    stable: bool | None = Field(default=None, description="The partial structure stands.")
    needs_support: bool = Field(
        default=False, description="The element must be held or shored until later steps."
    )
    support_note: str | None = Field(default=None, description="Where and why, in words.")
    support_parts: list[str] = Field(
        default_factory=list, description="Elements to hold or shore from this step on."
    )
    timings: list[BoundTiming] = Field(default_factory=list)
    restarts: int = Field(default=0, ge=0)
    used_rrt: bool = Field(default=False, description="The path came from the RRT fallback.")


class Failure(_Model):
    """An element the run could not place, with the diagnosis."""

    element: str
    bound: Bound
    reason: str = Field(description="Out of reach, no stable order, no path within budget, …")

    @computed_field(  # type: ignore[prop-decorator]
        description="For people: words (what, which part, the physical cause), detail (the "
        "solver's account) and remedy (what the user can change); planner.diagnosis."
    )
    @property
    def diagnosis(self) -> dict[str, str]:
        """The diagnosis of this failure (:func:`planner.diagnosis.diagnose`)."""
        from planner.diagnosis import diagnose

        return diagnose(self).as_dict()


class Backtrack(_Model):
    """The run went back: the steps from ``keep`` on were undone, so that ``elements`` (each
    left without a way in by a placement among them, its motion failed) are placed first."""

    keep: int = Field(description="Steps kept: the run went on from the first keep steps.")
    undone: int = Field(description="Steps undone.")
    elements: list[str]
    reason: str = ""


class PlanSummary(_Model):
    """Totals of the run (Table III of the paper)."""

    parts_total: int
    parts_placed: int
    planning_seconds: float = Field(description="Wall time of the whole run.")
    construction_seconds: float = Field(description="Sum of the steps' motion durations.")
    subgoals: int = 0
    restarts_percent: float = Field(default=0.0, description="Share of subgoals that restarted.")
    rrt_percent: float = Field(default=0.0, description="Share of steps whose path used RRT.")
    bound_seconds: dict[str, float] = Field(
        default_factory=dict, description="Total wall time per bound."
    )
    needs_support: list[str] = Field(default_factory=list)
    failures: list[Failure] = Field(default_factory=list)
    horizon: list[int] = Field(default_factory=list, description="n_h used by each subgoal.")
    retries: dict[str, int] = Field(
        default_factory=dict, description="Elements set aside and tried again, and how often."
    )
    backtracks: list[Backtrack] = Field(
        default_factory=list, description="Where the run went back, and for which elements."
    )

    @computed_field(  # type: ignore[prop-decorator]
        description="The failures' diagnoses, parts failing for the same cause grouped "
        "('28 parts: …'): elements, cause, words, detail, remedy."
    )
    @property
    def diagnoses(self) -> list[dict[str, object]]:
        """The failures' diagnoses, grouped (:func:`planner.diagnosis.group`)."""
        from planner.diagnosis import diagnose, group

        return [g.as_dict() for g in group(diagnose(f) for f in self.failures)]


class Plan(_Model):
    """A construction plan (``montage.plan/1``)."""

    format: Literal["montage.plan/1"] = Field(default="montage.plan/1")
    design_name: str
    design_hash: str
    parameters: dict[str, Any] = Field(default_factory=dict)
    robots: dict[str, Any] = Field(
        default_factory=dict, description="The robot models, as the robot file gives them."
    )
    steps: list[PlanStep] = Field(default_factory=list)
    summary: PlanSummary
    status: Literal["complete", "partial", "failed", "cancelled"] = Field(
        default="complete",
        description="How the run ended (the engine's word); people read outcome instead.",
    )

    @computed_field(  # type: ignore[prop-decorator]
        description="What happened, in the one vocabulary of planner.outcome: complete, "
        "complete with temporary supports, partial (n of N placed), failed, cancelled "
        "(the service gives null while the job that makes it is queued or running)."
    )
    @property
    def outcome(self) -> RunOutcome | None:
        """The plan's outcome (:func:`planner.outcome.plan_outcome`)."""
        from planner.outcome import plan_outcome

        return plan_outcome(self)

    def to_json(self) -> str:
        """The plan as JSON text."""
        return self.model_dump_json(indent=None)

    @classmethod
    def from_json(cls, text: str | bytes) -> Plan:
        """Read a plan written by :meth:`to_json` (raises pydantic's ValidationError)."""
        return cls.model_validate_json(text)


#: The bounds that fail on an element's geometry: P_pose, P_seq (each spends its t_max of
#: restarts before it says infeasible) and the paths (P_full, P_RRT and its smoothing); P_stab
#: judges an order's stability, not an element's geometry.
GEOMETRIC_BOUNDS: frozenset[Bound] = frozenset({"pose", "seq", "full", "rrt"})


def failed_on(steps: Iterable[PlanStep], bounds: Collection[str] = GEOMETRIC_BOUNDS) -> set[str]:
    """The candidates a bound of ``bounds`` failed on in these steps' subgoals (read from their
    timings, so a resumed run reads the same as an uninterrupted one)."""
    return {
        e
        for step in steps
        for t in step.timings
        if t.bound in bounds and t.outcome != "feasible"
        for e in t.candidate
    }


def bound_seconds(steps: Iterable[PlanStep]) -> dict[str, float]:
    """Seconds spent in each bound over the steps (Table III's columns)."""
    out: dict[str, float] = {}
    for step in steps:
        for t in step.timings:
            out[t.bound] = out.get(t.bound, 0.0) + t.seconds
    return out


def plan_json_schema() -> dict[str, Any]:
    """The JSON Schema of ``montage.plan/1``."""
    schema = Plan.model_json_schema()
    schema["title"] = PLAN_FORMAT
    return schema
