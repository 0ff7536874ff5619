"""The review panel's words: where the timeline is, a step's details, a job's live state."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from frontend._live import LiveStatus
from frontend._markdown import Markdown, md_code, md_or_text, md_text
from planner.diagnosis import diagnose
from planner.plan import Failure, PlanStep

#: Table III groups P_RRT with P_full; the panel follows it.
BOUND_NAMES = {
    "stab": "P_stab",
    "wayin": "way in",
    "pose": "P_pose",
    "seq": "P_seq",
    "full": "P_full",
    "rrt": "P_RRT",
}


def seconds_text(s: float | None) -> str:
    """``850 ms``, ``12.3 s``, ``4 min 05 s``, ``2 h 10 min``."""
    if s is None:
        return "–"
    if s < 1:
        return f"{s * 1000:.0f} ms"
    if s < 60:
        return f"{s:.1f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60):02d} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


def position_text(k: int, u: float, n: int, total: int | None = None) -> str:
    """Where the timeline is: ``Placed 3 / 15`` and the step in progress."""
    of = f" of {total} parts" if total is not None and total != n else ""
    head = f"**Placed {k} / {n}**{of}"
    if n == 0:
        return head + " · no steps stored yet"
    if k >= n:
        return head + " · all steps done"
    return head + f" · step {k + 1} {'in progress' if u > 0 else 'next'} ({u * 100:.0f} %)"


def failure_text(failure: Mapping[str, Any]) -> Markdown:
    """Why a part was not placed (a plan's failure object, :mod:`planner.diagnosis`): the
    sentence, what the user can change, and the solver's detail last, in small type."""
    d = failure.get("diagnosis")
    if not isinstance(d, Mapping):
        try:
            d = diagnose(Failure.model_validate(failure)).as_dict()
        except ValueError:
            d = {"words": str(failure.get("reason", "")), "remedy": "", "detail": ""}
    lines = [md_text(str(d.get("words", "")))]
    if d.get("remedy"):
        lines.append(f"**What you can change:** {md_text(str(d['remedy']))}")
    if d.get("detail"):
        lines.append(f"<sub>technical detail: {md_text(str(d['detail']))}</sub>")
    return Markdown("  \n".join(lines))


def step_text(step: PlanStep, label: str | None = None) -> str:
    """A step's details: element, subgoal, actions with agents, ψ, support, bound timings."""
    who = md_text(label) + ": " if label else ""
    head = f"**{who}step {step.order + 1}** · element {md_code(step.element)}"
    lines = [head, f"subgoal {step.subgoal + 1} · motion {seconds_text(step.duration)}"]
    if step.actions:
        lines.append(
            " → ".join(
                f"{md_text(a.action)} ({md_text(a.agent)}, {a.t_start:.1f}–{a.t_end:.1f} s)"
                for a in step.actions
            )
        )
    psi = "–" if step.psi is None else f"{step.psi:.3g}"
    stable = {True: "stands", False: "does not stand", None: "not checked"}[step.stable]
    lines.append(f"ψ after the step {psi} · {stable}")
    if step.needs_support:
        parts = ", ".join(md_code(p) for p in step.support_parts) or "this part"
        note = f": {md_text(step.support_note)}" if step.support_note else ""
        lines.append(f"⚠ **needs support** ({parts}){note}")
    if step.timings:
        lines.append(
            "bounds: "
            + ", ".join(
                f"{BOUND_NAMES.get(t.bound) or md_text(t.bound)} {seconds_text(t.seconds)} "
                f"{md_text(t.outcome)}" + (f" ({t.restarts} restarts)" if t.restarts else "")
                for t in step.timings
            )
        )
    else:
        lines.append("bounds: timed with the first step of its subgoal")
    if step.used_rrt:
        lines.append("path from the RRT fallback")
    return "  \n".join(lines)


def element_text(
    element: str,
    step: PlanStep | None,
    k: int,
    set_aside: str | None = None,
    label: str | None = None,
) -> str:
    """What a click on an element tells: its step (and whether it is placed at ``k``)."""
    if step is None:
        who = md_text(label) + ": " if label else ""
        if set_aside:
            return f"**{who}{md_code(element)}** · not placed  \n{md_or_text(set_aside)}"
        return f"**{who}{md_code(element)}** · not in the plan yet"
    state = "placed" if step.order < k else "not placed yet at this point"
    return step_text(step, label) + f"  \n({state})"


def live_text(live: LiveStatus, label: str | None = None, candidates: int = 0) -> str:
    """A running job's state: status, parts placed, subgoal, n_h, what is attempted."""
    said = live.outcome if live.final and live.outcome else live.status
    who = md_text(label) + ": " if label else ""
    head = f"**{who}{md_text(said)}**"
    parts = [f"{live.placed} / {live.total} parts placed" if live.total else None]
    if live.subgoal is not None:
        parts.append(f"subgoal {live.subgoal + 1}")
    if live.n_h is not None:
        parts.append(f"current n_h = {live.n_h}")
    if live.estimate_left is not None and not live.final:
        parts.append(f"about {seconds_text(live.estimate_left)} left")
    text = head + " · " + " · ".join(p for p in parts if p)
    if not live.final and live.status == "running":
        if live.attempting:
            text += "  \nattempting: " + ", ".join(md_code(e) for e in live.attempting[:6])
        elif candidates:
            text += f"  \nattempting one of {candidates} candidate parts (amber)"
    if live.set_aside:
        text += f"  \n{len(live.set_aside)} parts set aside (red)"
    return text


def legend_text(mode: str) -> str:
    """The colour legend of the current mode."""
    if mode == "psi":
        body = "green: low ψ (well supported) → red: high ψ · purple: needs support"
    else:
        body = "dark: placed first → light: placed last (Fig. 4)"
    return body + " · ghosts: not placed yet"
