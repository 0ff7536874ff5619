"""Value types of the sample generators: the generated design and the registry entry."""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import trimesh


class SampleParameterError(ValueError):
    """A generator parameter that is out of range; ``field`` names the parameter."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True, eq=False)
class GeneratedDesign:
    """A generated sample design, ready to be written as a ``montage.design/1`` bundle.

    Attributes:
        name: design name, also the bundle's default file stem (``pavilion-376``).
        spec: the ``design.json`` document (a plain dict that validates as a ``DesignSpec``).
        meshes: element id → closed triangle mesh in world coordinates (metres, z up).
    """

    name: str
    spec: Mapping[str, Any]
    meshes: Mapping[str, trimesh.Trimesh]


@dataclass(frozen=True)
class ParameterDoc:
    """One generator parameter as a CLI or an API shows it.

    Attributes:
        name: keyword name.
        type: Python type name (``int``, ``float``, ``str``).
        default: default value.
        doc: one sentence saying what it sets, with its unit.
    """

    name: str
    type: str
    default: Any
    doc: str


def param(default: Any, doc: str, ok: Callable[[Any], bool] | None = None) -> Any:
    """A dataclass field of a parameter set: its default, its one-line documentation and
    the range its value must lie in (``ok``, checked by :func:`check_fields`)."""
    return dataclasses.field(default=default, metadata={"doc": doc, "ok": ok})


def between(lo: float, hi: float) -> Callable[[Any], bool]:
    """A range check for :func:`param`: ``lo <= value <= hi``."""
    return lambda v: lo <= v <= hi


def positive(v: Any) -> bool:
    """A range check for :func:`param`: the value is above zero."""
    return bool(v > 0)


def check_fields(params: Any) -> None:
    """Raise :class:`SampleParameterError` naming the first field, in declaration order,
    whose value is outside its :func:`param` range."""
    for f in dataclasses.fields(params):
        ok = f.metadata.get("ok")
        if ok is not None and not ok(getattr(params, f.name)):
            raise SampleParameterError(f.name, f"{getattr(params, f.name)!r} is out of range")


@dataclass(frozen=True)
class Sample:
    """A registered generator: ``sample(**options)`` builds a :class:`GeneratedDesign`.

    Attributes:
        name: registry key (``pavilion``).
        summary: one line describing the design.
        params_type: frozen dataclass of the parameters; each field documents itself.
        build: pure function of a parameter set.
    """

    name: str
    summary: str
    params_type: type[Any]
    build: Callable[[Any], GeneratedDesign]

    def __call__(self, **options: Any) -> GeneratedDesign:
        """Generate with keyword options; an unknown option raises ``TypeError``."""
        return self.build(self.params(**options))

    def params(self, **options: Any) -> Any:
        """The parameter set for keyword options (defaults for the rest)."""
        hints = typing.get_type_hints(self.params_type)
        for key, value in options.items():
            if key in hints and hints[key] is float and isinstance(value, int):
                options[key] = float(value)
            elif key in hints and not isinstance(value, hints[key]):
                raise TypeError(f"{key} must be {hints[key].__name__}, got {value!r}")
        return self.params_type(**options)

    def parameters(self) -> tuple[ParameterDoc, ...]:
        """The documented parameters, in declaration order."""
        hints = typing.get_type_hints(self.params_type)
        return tuple(
            ParameterDoc(f.name, hints[f.name].__name__, f.default, f.metadata.get("doc", ""))
            for f in dataclasses.fields(self.params_type)
        )


def require(checks: dict[str, bool], params: Any) -> None:
    """Raise :class:`SampleParameterError` naming the first parameter whose check fails (the
    checks that relate several fields; one field's range is its :func:`param`'s)."""
    for name, ok in checks.items():
        if not ok:
            raise SampleParameterError(name, f"{getattr(params, name)!r} is out of range")
