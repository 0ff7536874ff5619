"""The events of a planning run: what the receding-horizon loop reports as it goes (§IV-B).

The engine hands each event to its caller's ``on_event`` as a JSON object (:data:`EventDict`)
whose ``"type"`` names its kind; the service streams and stores those objects, the review
folds them into its status, and a checkpoint (:mod:`planner.checkpoint`) is the ones a resume
needs, one a line, after a :class:`Header`. This module defines each kind once: a frozen
dataclass with its fields, :meth:`~_Event.to_dict` for the wire and :func:`parse_event` back.

Dataclasses, not TypedDicts: the wire form is a dict everywhere (the callback, the child
process's stdout, the database, the event stream, the checkpoint lines) and stays one, but only
the engine and the checkpoint build events, and readers want attributes and a refusal of what is
not an event, not string keys. The engine builds these values and hands on ``to_dict()``,
whose keys, their order and their values are the wire format.

Fields that default to None are optional: ``to_dict`` leaves them out when they are None (a
checkpoint carries a resumed run's subgoals over with only ``n_h`` and ``steps``), and reading a
dict without them gives None. Keys an event does not know are ignored on reading, so a
checkpoint written by another version still reads.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, ClassVar, Final, Literal, Self, TypeAlias, cast

from pydantic import BaseModel, ValidationError

from planner.plan import Backtrack, Failure

#: An event on the wire: a JSON object with its kind under ``"type"``.
EventDict: TypeAlias = dict[str, Any]

HEADER: Final = "header"
STARTED: Final = "started"
SUBGOAL_STARTED: Final = "subgoal_started"
SUBGOAL_SOLVED: Final = "subgoal_solved"
SUBGOAL_FAILED: Final = "subgoal_failed"
HORIZON: Final = "horizon"
SET_ASIDE: Final = "set_aside"
RETRY: Final = "retry"
BACKTRACK: Final = "backtrack"
RESUMED: Final = "resumed"
FINISHED: Final = "finished"

#: The kinds of event, as ``"type"`` names them (the constants above).
EventType = Literal[
    "header",
    "started",
    "subgoal_started",
    "subgoal_solved",
    "subgoal_failed",
    "horizon",
    "set_aside",
    "retry",
    "backtrack",
    "resumed",
    "finished",
]


class EventError(ValueError):
    """A JSON object that is not an event of this module: an unknown ``"type"``, a required
    field missing, or a field of the wrong shape."""


@dataclass(frozen=True, kw_only=True)
class _Event:
    """What every event has: its kind, and the way to and from the wire."""

    TYPE: ClassVar[EventType]

    def to_dict(self) -> EventDict:
        """The event as the wire carries it: ``"type"`` first, then the fields in order
        (optional ones only when set), tuples as lists and records as their JSON objects."""
        out: EventDict = {"type": self.TYPE}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.default is None:
                continue
            out[f.name] = _wire(value)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """The event of a JSON object of this kind (EventError when it is not one)."""
        if data.get("type") != cls.TYPE:
            raise EventError(f"not a {cls.TYPE} event: its type is {data.get('type')!r}")
        missing = [
            f.name
            for f in fields(cls)
            if f.name not in data and f.default is MISSING and f.default_factory is MISSING
        ]
        if missing:
            raise EventError(f"a {cls.TYPE} event without {', '.join(map(repr, missing))}")
        values = {f.name: data[f.name] for f in fields(cls) if f.name in data}
        try:
            return cls(**cls._decode(values))
        except ValidationError as exc:
            raise EventError(f"a {cls.TYPE} event with a malformed record: {exc}") from exc

    @classmethod
    def _decode(cls, values: dict[str, Any]) -> dict[str, Any]:
        """The fields' values from the JSON values (lists to tuples, records validated)."""
        return values


@dataclass(frozen=True, kw_only=True)
class Header(_Event):
    """The first line of a checkpoint file: the run it belongs to.

    Attributes:
        design_name: the design's name.
        design_hash: the design's content hash (a resume refuses another design's checkpoint).
        parameters: the run's parameters (:class:`planner.run.PlannerParams` as JSON).
    """

    TYPE: ClassVar[EventType] = HEADER
    design_name: str = ""
    design_hash: str = ""
    parameters: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class Started(_Event):
    """The run started (or resumed).

    Attributes:
        parts_total: elements in the design.
        parts_placed: elements placed already (those of the plan it resumes).
    """

    TYPE: ClassVar[EventType] = STARTED
    parts_total: int
    parts_placed: int


@dataclass(frozen=True, kw_only=True)
class SubgoalStarted(_Event):
    """A subgoal's search started.

    Attributes:
        subgoal: the subgoal's index (also the seed of its restarts).
        n_h: its horizon, the elements it places.
        parts_placed: elements placed before it.
    """

    TYPE: ClassVar[EventType] = SUBGOAL_STARTED
    subgoal: int
    n_h: int
    parts_placed: int


@dataclass(frozen=True, kw_only=True)
class SubgoalSolved(_Event):
    """A subgoal was solved: its steps are the plan's next ones.

    Attributes:
        subgoal: the subgoal's index.
        n_h: its horizon.
        seconds: wall time of its search, s.
        elapsed: wall time of the run so far, s (with the time of the run it resumed).
        parts_placed: elements placed with it.
        steps: its steps as JSON objects: ``montage.plan/1`` steps as the engine reports them
            (the service keeps only each one's ``order`` and ``element`` in its events).
        estimate_left: estimated wall time to the end of the run, s.
    """

    TYPE: ClassVar[EventType] = SUBGOAL_SOLVED
    subgoal: int | None = None
    n_h: int
    seconds: float | None = None
    elapsed: float | None = None
    parts_placed: int | None = None
    steps: tuple[Mapping[str, Any], ...]
    estimate_left: float | None = None

    @classmethod
    def _decode(cls, values: dict[str, Any]) -> dict[str, Any]:
        return {**values, "steps": _items(values, "steps", cls.TYPE)}


@dataclass(frozen=True, kw_only=True)
class SubgoalFailed(_Event):
    """A subgoal failed within its budget, or its budget ran out.

    Attributes:
        subgoal: the subgoal's index.
        n_h: its horizon.
        seconds: wall time of its search, s.
        reason: why, in words.
    """

    TYPE: ClassVar[EventType] = SUBGOAL_FAILED
    subgoal: int
    n_h: int
    seconds: float
    reason: str


@dataclass(frozen=True, kw_only=True)
class HorizonChanged(_Event):
    """The run changed its horizon n_h (§V-D.2: down on a failure, up after two successes).

    Attributes:
        n_h: the new horizon.
        why: why, in words.
    """

    TYPE: ClassVar[EventType] = HORIZON
    n_h: int
    why: str


@dataclass(frozen=True, kw_only=True)
class SetAside(_Event):
    """Elements the run set aside, with their diagnoses; it goes on with the rest.

    Attributes:
        failures: the elements newly set aside.
        elapsed: wall time of the run so far, s.
    """

    TYPE: ClassVar[EventType] = SET_ASIDE
    failures: tuple[Failure, ...]
    elapsed: float | None = None

    @classmethod
    def _decode(cls, values: dict[str, Any]) -> dict[str, Any]:
        failures = _items(values, "failures", cls.TYPE)
        return {**values, "failures": tuple(Failure.model_validate(f) for f in failures)}


@dataclass(frozen=True, kw_only=True)
class Retry(_Event):
    """Elements a geometric bound set aside are back in play (and those P_stab set aside
    because they rested on them).

    Attributes:
        elements: the elements tried again.
    """

    TYPE: ClassVar[EventType] = RETRY
    elements: tuple[str, ...]

    @classmethod
    def _decode(cls, values: dict[str, Any]) -> dict[str, Any]:
        return {**values, "elements": _items(values, "elements", cls.TYPE)}


@dataclass(frozen=True, kw_only=True)
class Backtracked(_Event):
    """The run went back (:mod:`planner.backtrack`): the steps from ``keep`` on are undone.

    Attributes:
        keep: steps kept.
        undone: steps undone.
        elements: the elements it went back for, placed first from there.
        reason: why, in words.
        parts_placed: elements placed after going back.
        elapsed: wall time of the run so far, s.
    """

    TYPE: ClassVar[EventType] = BACKTRACK
    keep: int
    undone: int
    elements: tuple[str, ...]
    reason: str = ""
    parts_placed: int | None = None
    elapsed: float | None = None

    @classmethod
    def of(
        cls, back: Backtrack, *, parts_placed: int | None = None, elapsed: float | None = None
    ) -> Backtracked:
        """The event of a plan's backtrack record."""
        return cls(
            keep=back.keep,
            undone=back.undone,
            elements=tuple(back.elements),
            reason=back.reason,
            parts_placed=parts_placed,
            elapsed=elapsed,
        )

    @property
    def backtrack(self) -> Backtrack:
        """The plan's record of it (``summary.backtracks``)."""
        return Backtrack(
            keep=self.keep, undone=self.undone, elements=list(self.elements), reason=self.reason
        )

    @classmethod
    def _decode(cls, values: dict[str, Any]) -> dict[str, Any]:
        return {**values, "elements": _items(values, "elements", cls.TYPE)}


@dataclass(frozen=True, kw_only=True)
class Resumed(_Event):
    """A checkpoint's record of the run it resumed: its state beyond the steps.

    Attributes:
        retries: element → how often it was tried again.
        backtracks: where that run went back.
    """

    TYPE: ClassVar[EventType] = RESUMED
    retries: Mapping[str, int] = field(default_factory=dict)
    backtracks: tuple[Backtrack, ...] = ()

    @classmethod
    def _decode(cls, values: dict[str, Any]) -> dict[str, Any]:
        if "backtracks" not in values:
            return values
        backs = _items(values, "backtracks", cls.TYPE)
        return {**values, "backtracks": tuple(Backtrack.model_validate(b) for b in backs)}


@dataclass(frozen=True, kw_only=True)
class Finished(_Event):
    """The run ended.

    Attributes:
        status: the plan's status (``complete``, ``partial``, ``failed`` or ``cancelled``).
        parts_placed: elements placed.
    """

    TYPE: ClassVar[EventType] = FINISHED
    status: str
    parts_placed: int


#: Any event of a run.
Event: TypeAlias = (
    Header
    | Started
    | SubgoalStarted
    | SubgoalSolved
    | SubgoalFailed
    | HorizonChanged
    | SetAside
    | Retry
    | Backtracked
    | Resumed
    | Finished
)

#: The event class of each kind.
EVENT_CLASSES: Mapping[str, type[_Event]] = {
    c.TYPE: c
    for c in (
        Header,
        Started,
        SubgoalStarted,
        SubgoalSolved,
        SubgoalFailed,
        HorizonChanged,
        SetAside,
        Retry,
        Backtracked,
        Resumed,
        Finished,
    )
}


def parse_event(data: Mapping[str, Any]) -> Event:
    """The event of a JSON object; EventError when its ``"type"`` is not a kind of event or
    the object is not one of that kind."""
    kind = data.get("type")
    cls = EVENT_CLASSES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        known = ", ".join(sorted(EVENT_CLASSES))
        raise EventError(f"unknown event type {kind!r} (the known ones: {known})")
    return cast(Event, cls.from_dict(data))


def _items(values: Mapping[str, Any], name: str, kind: str) -> tuple[Any, ...]:
    value = values[name]
    if not isinstance(value, list | tuple):
        raise EventError(f"a {kind} event whose {name!r} is not a list: {value!r}")
    return tuple(value)


def _wire(value: Any) -> Any:
    if isinstance(value, tuple | list):
        return [_wire(v) for v in value]
    if isinstance(value, BaseModel):
        # An event is the engine's record; what is derived from it (a failure's diagnosis)
        # is derived again where it is read, by the version reading it.
        return value.model_dump(exclude=set(type(value).model_computed_fields))
    if isinstance(value, Mapping):
        return dict(value)
    return value
