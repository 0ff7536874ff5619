"""What a report says about a plan, as plain values for the template: the summary, the
parameters, the agents, Table III's row, the sequence table and the diagnoses in words."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from planner.design import Design
from planner.diagnosis import diagnose, group
from planner.outcome import plan_outcome
from planner.plan import Plan, PlanStep
from planner.robots.fleet import Fleet

#: Documented meaning of each planner parameter (``planner.run.PlannerParams``).
PARAMETER_WORDS = {
    "stability": "ψ ranking the orders",
    "n_max": "largest horizon n_h",
    "seed": "seed of the restarts",
    "t_subgoal": "budget per subgoal, s",
    "time_limit_s": "budget of the run, s",
    "paths": "motions between switches planned",
    "allow_support": "temporary support allowed",
    "max_candidates": "|B'| at most",
    "look_ahead": "orders that shut a part in deferred",
}


def duration_words(seconds: float) -> str:
    """A duration for people: ``42 s``, ``12.5 min``, ``3.20 h``."""
    if seconds < 120:
        return f"{seconds:.1f} s" if seconds < 10 else f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.2f} h"


@dataclass(frozen=True)
class SequenceRow:
    """One line of the sequence table (step and subgoal numbered from 1)."""

    step: int
    element: str
    subgoal: int
    actions: str
    duration: str
    psi: str
    flags: str


@dataclass(frozen=True)
class Diagnosis:
    """Parts that needed support or were not placed for the same reason, in words: the
    sentence, the solver's detail beneath it, and what the user can change."""

    elements: tuple[str, ...]
    kind: str
    step: int | None
    words: str
    detail: str = ""
    remedy: str = ""

    @property
    def parts(self) -> str:
        """The parts, listed (a long list shortened, with its count)."""
        if len(self.elements) <= 12:
            return ", ".join(self.elements)
        return f"{', '.join(self.elements[:10])}, … ({len(self.elements)} parts)"


@dataclass(frozen=True)
class Facts:
    """Everything the template prints, computed once from the plan and its design."""

    title: str
    status: str
    outcome: str
    summary: list[tuple[str, str]]
    parameters: list[tuple[str, str, str]]
    agents: list[tuple[str, str, str]]
    table3: list[tuple[str, str]]
    sequence: list[SequenceRow]
    diagnoses: list[Diagnosis]
    notes: list[str] = field(default_factory=list)


def bound_seconds(plan: Plan) -> dict[str, float]:
    """Wall time per bound: the summary's totals, else the sum over the steps' timings."""
    if plan.summary.bound_seconds:
        return {k: float(v) for k, v in plan.summary.bound_seconds.items()}
    out: dict[str, float] = {}
    for step in plan.steps:
        for t in step.timings:
            out[t.bound] = out.get(t.bound, 0.0) + t.seconds
    return out


def table3_row(plan: Plan) -> list[tuple[str, str]]:
    """The plan's row of Table III: restarts, RRT use and time per bound (hours there)."""
    s = plan.summary
    b = bound_seconds(plan)
    motion = b.get("full", 0.0) + b.get("rrt", 0.0)
    timed = b.get("pose", 0.0) + b.get("seq", 0.0) + motion
    # The paper books the logic (tree search, bookkeeping) with P_stab: the rest of the run.
    logic = max(s.planning_seconds - timed, b.get("stab", 0.0))
    return [
        ("Restarts", f"{s.restarts_percent:.1f} %"),
        ("RRT", f"{s.rrt_percent:.1f} %"),
        ("Logic & P_stab", duration_words(logic)),
        ("P_pose", duration_words(b.get("pose", 0.0))),
        ("P_seq", duration_words(b.get("seq", 0.0))),
        ("P_RRT & P_full", duration_words(motion)),
        ("Total", duration_words(s.planning_seconds)),
    ]


def _actions(step: PlanStep) -> str:
    return " · ".join(f"{a.action} ({a.agent}) {a.t_end - a.t_start:.1f} s" for a in step.actions)


def _flags(step: PlanStep) -> str:
    flags = []
    if step.needs_support:
        flags.append("support")
    if step.stable is False:
        flags.append("unstable")
    if step.used_rrt:
        flags.append("RRT")
    if step.restarts:
        flags.append(f"{step.restarts} restart{'s' if step.restarts > 1 else ''}")
    return ", ".join(flags)


def sequence_rows(plan: Plan) -> list[SequenceRow]:
    """The sequence table: step, part, agent actions, duration, ψ, flags."""
    return [
        SequenceRow(
            step=s.order + 1,
            element=s.element,
            subgoal=s.subgoal + 1,
            actions=_actions(s),
            duration=f"{s.duration:.1f} s",
            psi="–" if s.psi is None else f"{s.psi:.3g}",
            flags=_flags(s),
        )
        for s in plan.steps
    ]


def _support_words(step: PlanStep) -> str:
    parts = ", ".join(step.support_parts) or step.element
    note = (step.support_note or "").strip().rstrip(".")
    words = f"placed at step {step.order + 1}, but does not stand on its own yet"
    if note:
        words += f": {note}"
    return f"{words}. Hold or shore {parts} until the parts that lock it in are placed."


def _times(n: int) -> str:
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def diagnoses(plan: Plan) -> list[Diagnosis]:
    """The parts that needed temporary support, then the parts not placed, in words; parts
    not placed for the same cause share one diagnosis (:mod:`planner.diagnosis`)."""
    out = [
        Diagnosis(
            (s.element,),
            "needs support",
            s.order + 1,
            _support_words(s),
            remedy="A temporary support (a prop or a robot holding it) until it is locked in.",
        )
        for s in plan.steps
        if s.needs_support
    ]
    groups = group(diagnose(f) for f in plan.summary.failures)
    out += [Diagnosis(g.elements, "not placed", None, g.words, g.detail, g.remedy) for g in groups]
    return out


def facts(plan: Plan, design: Design, fleet: Fleet) -> Facts:
    """The report's facts for a plan of ``design`` made by ``fleet``."""
    s = plan.summary
    ds = design.summary()
    construction = sum(st.duration for st in plan.steps)
    paths = plan.parameters.get("paths", True)
    summary = [
        ("Design", f"{design.name} ({ds.get('format', design.source_format)})"),
        ("Elements", f"{len(design.elements)}, {ds.get('supports', 0)} supports"),
        ("Mass", f"{design.total_mass / 1000:.2f} t"),
        ("Content hash", design.content_hash[:16]),
        ("Outcome", plan_outcome(plan).words),
        ("Parts placed", f"{s.parts_placed} of {s.parts_total}"),
        ("Planning time", duration_words(s.planning_seconds)),
        (
            "Construction time (estimate)",
            duration_words(construction) + ("" if paths else " (switching poses only)"),
        ),
        ("Subgoals", str(s.subgoals or len({st.subgoal for st in plan.steps}))),
        ("Needs temporary support", str(len(s.needs_support))),
        ("Not placed", str(len(s.failures))),
    ]
    if s.backtracks:
        parts = sorted({e for b in s.backtracks for e in b.elements})
        undone = sum(b.undone for b in s.backtracks)
        summary.append(
            (
                "Went back",
                f"{_times(len(s.backtracks))}, {undone} steps undone, to place first "
                f"{', '.join(parts[:8])}{' …' if len(parts) > 8 else ''} (each left without a "
                "way in)",
            )
        )
    parameters = [
        (k, _value(v), PARAMETER_WORDS.get(k, "")) for k, v in sorted(plan.parameters.items())
    ]
    agents: list[tuple[str, str, str]] = [
        (
            r.name,
            "" if r.role == r.name else str(r.role),
            f"{r.n_dof} DoF: {', '.join(r.joint_names)}",
        )
        for r in fleet.robots
    ]
    notes = []
    if plan.design_hash and design.content_hash and plan.design_hash != design.content_hash:
        notes.append("The design's content hash differs from the plan's: check the design file.")
    outcome = plan_outcome(plan)
    if not outcome.success:
        left = s.parts_total - outcome.placed
        notes.append(
            f"The plan is {outcome.words}: {left} {'part is' if left == 1 else 'parts are'} "
            "not placed. See the diagnoses at the end."
        )
    return Facts(
        title=design.name or plan.design_name,
        status=outcome.kind,
        outcome=outcome.words,
        summary=summary,
        parameters=parameters,
        agents=agents,
        table3=table3_row(plan),
        sequence=sequence_rows(plan),
        diagnoses=diagnoses(plan),
        notes=notes,
    )


def _value(v: Any) -> str:
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return str(v)
