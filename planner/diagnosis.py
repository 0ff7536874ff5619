"""Why a part was not placed, for people: a sentence, the technical detail, what to change.

A bound that fails says so in its own terms (:class:`planner.bounds.base.BoundFailure`: the
element, the action and waypoint, IPOPT's status, the constraint rows violated and by how
much; the plan keeps the words as :class:`planner.plan.Failure`). This module turns that into
a :class:`Diagnosis` of three parts:

- ``words``: what happened, to which part, and the physical cause ("the robots cannot hold
  v-09 at its pick without a link passing through it");
- ``detail``: the solver's own account, shown collapsed beneath ("P_seq: … IPOPT
  Infeasible_Problem_Detected; rows clear_element/1/0 violated by 0.176");
- ``remedy``: what the user can change (a support, the stock area, the crane's position, a
  tolerance, a temporary support, the time per subgoal).

Parts that fail for the same cause share a :class:`DiagnosisGroup` ("28 parts: …").

A plan file keeps only the failure's words, so the facts are read back from them (the phrases
of :mod:`planner.bounds.restarts`, :mod:`planner.nlp.solve`, :mod:`planner.search` and
:mod:`planner.horizon`); a :class:`BoundFailure`, where the caller has one, is read directly.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from planner.bounds.base import BoundFailure
from planner.plan import Failure, Plan

#: What each bound checks, for a failure whose words say nothing more specific.
BOUND_CHECKS = {
    "stab": "no order was found in which {part} stands",
    "wayin": "every way in to the place of {part} is shut by parts already placed",
    "pose": "no pose of the robots holding {part} at its target was found",
    "seq": "no pick, handover and place of {part} was found for the two robots",
    "full": "no collision-free motion of {part} to its place was found",
    "rrt": "no collision-free motion of {part} to its place was found, even by sampling",
}

#: What people can change, by cause (the page's and the design file's own terms).
REMEDIES = {
    "reach": (
        "Move the stock area (site → stock area) or the crane's position nearer the part, "
        "or move the design on the site; a larger crane in the robot file also reaches further."
    ),
    "occupied": (
        "Free its place: shrink or move the keep-out zone (site → keep-out), or fix the "
        "overlap with its neighbours in the design (or raise the overlap tolerance)."
    ),
    "start": "Move the stock area or the keep-out zones so that the robots start free.",
    "grasp": (
        "Give the tools a face to take: a larger flat face on the part, or a robot file whose "
        "tool may tilt further; moving the stock area changes how it is picked."
    ),
    "hold": (
        "Give the robots room around the part: move the stock area or the crane's position, "
        "or place this part earlier (before its neighbours close round it)."
    ),
    "collide": (
        "Give the robots room: move the stock area or the crane's position, or place this "
        "part earlier, before its neighbours close round it."
    ),
    "fit": "Loosen the fit tolerance (parameters → tolerances), or check the part's target.",
    "lift": "Enlarge the stock area or clear it of keep-out zones so the part can be lifted.",
    "unsupported": (
        "Place those parts first (see their reasons), add a support under this one, or allow "
        "a temporary support."
    ),
    "unstable": (
        "Add a support (mark a part as support), allow a temporary support, or change the "
        "material's friction μ if it is too low."
    ),
    "time": "Give each subgoal more time (budget per subgoal), or plan without motions first.",
    "shut": "Place this part earlier: pin it before the parts that close round it.",
    "path": (
        "Give the robots room: move the stock area or the crane's position; more time per "
        "subgoal lets the sampling planner search longer."
    ),
    "other": "Check the part's target and the site; more time per subgoal may help.",
}

#: The robots' constraint rows (``family/…``), in words, by family: what could not be kept.
ROW_WORDS = {
    "clear_element": "without a link of a robot passing through it",
    "clear": "with the robots clear of the parts already placed",
    "separate": "without it passing through a part already placed",
    "sepnorm": "without it passing through a part already placed",
    "above_ground": "without it going below the ground",
    "ground": "with the robots above the ground",
    "robots": "without the crane and the mobile robot colliding",
    "self": "without a robot colliding with itself",
    "postLift": "lifting it clear of the stock area",
    "postLift_xy": "lifting it straight up off the stock area",
    "preHandover": "raising it clear above its place for the handover",
    "preHandover_xy": "bringing it above its place for the handover",
    "fitPose_turn": "turning it to its target orientation",
    "touch": "with a tool on one of its faces",
    "hang": "with the crane's hook above its centre of mass",
    "eslots": "with the parts in the way clear of its path",
}

#: Row families whose cause is the grasp (the tool on the part), not the room around it.
_GRASP_ROWS = {"touch", "hang", "clear_element"}
_LIFT_ROWS = {"postLift", "postLift_xy", "preHandover", "preHandover_xy"}

#: The actions of a P_seq skeleton in waypoint order (planner.logic.ELEMENT_ACTIONS).
_ACTIONS = ("pick", "liftUp", "handover", "place")

_NLP = re.compile(r"IPOPT (?P<status>\w+); rows (?P<rows>\S+) violated by (?P<by>[-+.\deE]+)")
_AT = re.compile(r"at (?P<action>\w+) \(waypoint (?P<wp>\d+)\) (?P<what>.*?)(?:;|$)")
_OFF = re.compile(r"ends (?P<mm>[\d.]+) mm / mrad off its target")
_REST = re.compile(r"rests only on elements that could not be placed \((?P<parts>[^)]*)\)")
_OCCUPIED = re.compile(r"is occupied: (?P<what>.*)$")
_REACH = re.compile(r"is out of reach: (?P<what>.*)$")
_KEEP_OUT = re.compile(r"keep-out:(?P<name>[^\s(]+)")


@dataclass(frozen=True)
class Diagnosis:
    """One part not placed, for people.

    Attributes:
        element: the part.
        bound: the bound that failed (``stab``, ``pose``, ``seq``, ``full``, ``rrt``, …).
        cause: the kind of cause (a key of :data:`REMEDIES`): parts alike share it.
        words: what happened and why, in a sentence naming the part.
        detail: the solver's account (bound, IPOPT status, rows, violation).
        remedy: what the user can change.
        because: the cause in words without the part's name, for a group.
    """

    element: str
    bound: str
    cause: str
    words: str
    detail: str
    remedy: str
    because: str

    def as_dict(self) -> dict[str, str]:
        """The diagnosis as plain JSON values (the API's and the pages' form)."""
        return {
            "element": self.element,
            "bound": self.bound,
            "cause": self.cause,
            "words": self.words,
            "detail": self.detail,
            "remedy": self.remedy,
        }


@dataclass(frozen=True)
class DiagnosisGroup:
    """Parts not placed for the same cause, said once ("28 parts: …")."""

    elements: tuple[str, ...]
    cause: str
    words: str
    detail: str
    remedy: str

    def as_dict(self) -> dict[str, object]:
        """The group as plain JSON values."""
        return {
            "elements": list(self.elements),
            "cause": self.cause,
            "words": self.words,
            "detail": self.detail,
            "remedy": self.remedy,
        }


def _action_of(waypoint: int | None, action: str | None) -> str | None:
    if action:
        return action
    if waypoint is None or waypoint < 1:
        return None
    return _ACTIONS[(waypoint - 1) % len(_ACTIONS)]


def _rows_words(rows: str, action: str | None, part: str) -> tuple[str, str]:
    """(cause, the physical cause in words) of an NLP with violated ``rows``."""
    family = rows.split("/", 1)[0]
    at = f"at its {action}" if action else "at one of its switches"
    how = ROW_WORDS.get(family, "within the robots' limits")
    # The crane picks at the stock area; the mobile robot takes the part at the handover and
    # places it (planner.nlp.construction: touch/<action>/<j>, hang/<j>).
    tool = "the crane's hook" if action == "pick" else "the mobile robot's tool"
    if family == "hang":
        return "grasp", (
            f"the crane's hook cannot take {part} by a face above its centre of mass, so that "
            "it hangs level, at its pick"
        )
    if family == "touch":
        within = " within its tilt" if rows.endswith("/approach") else ""
        return "grasp", f"{tool} cannot take {part} by one of its faces{within} {at}"
    if family in _GRASP_ROWS:
        return "grasp", f"the robots cannot hold {part} {at} {how}"
    if family in _LIFT_ROWS:
        return "lift", f"the robots cannot move {part} {at} {how}"
    if family == "fitPose_turn":
        return "fit", f"the robots cannot set {part} {at} {how}"
    return "hold", f"the robots cannot move {part} {at} {how}"


def _from_facts(
    part: str,
    reason: str,
    nlp_status: str = "",
    rows: str = "",
    violation: str = "",
    action: str | None = None,
    coal: str = "",
) -> tuple[str, str]:
    """(cause, because) from the facts of a geometric bound's failure."""
    if rows:
        return _rows_words(rows, action, part)
    if coal:
        at = f"at its {action}" if action else "on its way"
        hit = _KEEP_OUT.search(coal)
        where = f" (the keep-out zone {hit['name']})" if hit else ""
        return "collide", f"{part} or a robot holding it would collide {at}{where}: {coal}"
    if (m := _OFF.search(reason)) is not None:
        return "fit", f"{part} cannot be set within the fit tolerance: it ends {m['mm']} mm off"
    if "from the surface of" in reason:
        return "grasp", f"no robot's tool gets onto a face of {part}"
    return "", ""


def _because(f: Failure) -> tuple[str, str]:
    """(cause, the physical cause in words, naming the part) of a plan's failure."""
    part, text = f.element, f.reason
    if (m := _REACH.search(text)) is not None:
        return "reach", f"{part} is out of the robots' reach: {m['what']}"
    if (m := _OCCUPIED.search(text)) is not None:
        hit = _KEEP_OUT.search(m["what"])
        if hit:
            return "occupied", f"the place of {part} lies in the keep-out zone {hit['name']}"
        return "occupied", f"the place of {part} is taken: {m['what']}"
    if "start configuration before element" in text:
        return "start", f"the robots cannot start free of collisions before {part}"
    if (m := _REST.search(text)) is not None:
        return "unsupported", (
            f"no stable position found for {part} while {m['parts']} are unplaced"
        )
    if "give the subgoals more time" in text or "budget ran out" in text:
        return "time", f"the time per subgoal ran out before an order with {part} stood"
    if f.bound == "stab":
        return "unstable", f"no order was found in which {part} stands"
    if text.rstrip().endswith("last attempt: stopped"):
        # Its budget ended an attempt midway: nothing is known against the part itself.
        return "time", f"the search for how to place {part} ran out of its time budget"
    if "deadline passed" in text and "last attempt" not in text:
        return "time", f"the time ran out while looking for how to place {part}"
    if f.bound == "wayin" or "shuts in" in text:
        return "shut", f"every way in to the place of {part} is shut by parts already placed"
    nlp = _NLP.search(text)
    at = _AT.search(text.split("last attempt:", 1)[-1])
    action = at["action"] if at else None
    coal = ""
    if at and at["what"].startswith("coal rejects it: "):
        coal = at["what"].removeprefix("coal rejects it: ")
    cause, words = _from_facts(
        part,
        text,
        nlp["status"] if nlp else "",
        nlp["rows"] if nlp else "",
        nlp["by"] if nlp else "",
        action or (_rows_action(nlp["rows"]) if nlp else None),
        coal,
    )
    if cause:
        return cause, words
    check = BOUND_CHECKS.get(f.bound, "a check of {part} failed").format(part=part)
    return ("path" if f.bound in ("full", "rrt") else "other"), check


def _rows_action(rows: str) -> str | None:
    """The action a row name is at: ``touch/pick/0/…`` names it, ``clear_element/1/0`` gives
    its waypoint (1-based, four per element: pick, liftUp, handover, place)."""
    bits = rows.split("/")
    if len(bits) < 2:
        return None
    if bits[1] in _ACTIONS:
        return bits[1]
    return _action_of(int(bits[1]), None) if bits[1].isdigit() else None


#: Stands for the part's name in a sentence until it is known whether the sentence names it
#: or speaks of "the part" (a name such as "a" cannot be replaced in the finished text).
_PART = "\x00"


def diagnose(f: Failure) -> Diagnosis:
    """The diagnosis of one part the plan did not place."""
    cause, because = _because(f.model_copy(update={"element": _PART}))
    return Diagnosis(
        element=f.element,
        bound=f.bound,
        cause=cause,
        words=f"{f.element} was not placed: {because.replace(_PART, f.element)}.",
        detail=f.reason,
        remedy=REMEDIES[cause],
        because=because.replace(_PART, "the part"),
    )


def diagnose_bound(bound: str, failure: BoundFailure, reason: str = "") -> Diagnosis:
    """The diagnosis of a bound's failure data, as a bound returns it (before the plan keeps
    only its words): the rows, IPOPT's status, the action and the waypoint are read directly."""
    element = failure.element or "a part"
    part = _PART
    action = _action_of(failure.waypoint, failure.action)
    coal = "; ".join(str(c) for c in failure.collisions)
    cause, because = _from_facts(
        part,
        reason,
        failure.nlp_status,
        failure.constraint,
        "" if failure.violation != failure.violation else f"{failure.violation:.3g}",
        action,
        coal,
    )
    if not cause:
        return diagnose(Failure(element=element, bound=bound, reason=reason))  # type: ignore[arg-type]
    detail = reason or (
        f"P_{bound}: IPOPT {failure.nlp_status}; rows {failure.constraint} violated by "
        f"{failure.violation:.3g}"
    )
    return Diagnosis(
        element,
        bound,
        cause,
        f"{element} was not placed: {because.replace(_PART, element)}.",
        detail,
        REMEDIES[cause],
        because.replace(_PART, "the part"),
    )


def diagnoses(plan: Plan) -> list[Diagnosis]:
    """The diagnoses of every part ``plan`` did not place, in the plan's order."""
    return [diagnose(f) for f in plan.summary.failures]


def _key(d: Diagnosis) -> tuple[str, str]:
    # The solver detail differs in its numbers from part to part: the cause in words (the
    # part's name taken out) is what people compare.
    return d.cause, d.because


def group(items: Iterable[Diagnosis]) -> list[DiagnosisGroup]:
    """Diagnoses of the same cause, said once each, in the order each cause first occurs."""
    groups: dict[tuple[str, str], list[Diagnosis]] = {}
    for d in items:
        groups.setdefault(_key(d), []).append(d)
    out = []
    for ds in groups.values():
        parts = tuple(d.element for d in ds)
        if len(ds) == 1:
            words = ds[0].words
        else:
            words = f"{len(ds)} parts ({listed(parts)}) were not placed: {ds[0].because}."
        detail = ds[0].detail if len(ds) == 1 else f"{ds[0].detail} (and alike for the others)"
        out.append(DiagnosisGroup(parts, ds[0].cause, words, detail, ds[0].remedy))
    return out


def listed(parts: Sequence[str], at_most: int = 8) -> str:
    """Parts listed for a sentence, a long list cut short with its count."""
    if len(parts) <= at_most:
        return ", ".join(parts)
    return f"{', '.join(parts[:at_most])} and {len(parts) - at_most} more"
