"""Validation helpers shared by the plan and program records: numbers, step numbers,
timelines, JSON objects, and a read-only mapping. Messages name the thing and the fix:
they are fed back to a model when its reply is re-asked."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from typing import Any

import attrs

from crisp.errors import ProgramError, close_matches

TIME_TOL = 1e-9
"""Seconds by which one step may start before the previous one ends (rounding)."""

MAX_OSCILLATION_HZ = 5.0
"""Fastest oscillation :meth:`MotionProgram.validate` accepts (social gestures are 0.5-3 Hz)."""


def fmt(x: float) -> str:
    """A number for a message: ``1.0``, ``0.5``, ``0.333333``."""
    return repr(round(float(x), 6))


def as_number(value: Any, what: str) -> float:
    """``value`` as a finite float, or a ProgramError that names ``what``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProgramError(f"{what} must be a number, got {value!r} ({type(value).__name__})")
    out = float(value)
    if not math.isfinite(out):
        raise ProgramError(f"{what} must be a finite number, got {value!r}")
    return out


def as_index(value: Any, what: str) -> int:
    """``value`` as a step number >= 1 (integral floats such as ``2.0`` accepted)."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ProgramError(f"{what} must be a whole number >= 1, got {value!r}")
    return value


def _where(inst: Any) -> str:
    k = getattr(inst, "index", None) or getattr(inst, "step", None)
    return f"step {k}" if k is not None else "step"


def _seconds(value: Any, inst: Any, field: attrs.Attribute) -> float:
    return as_number(value, f"{_where(inst)}: {field.name} time (s)")


SECONDS = attrs.Converter(_seconds, takes_self=True, takes_field=True)


def check_span(k: int, start: float, end: float) -> None:
    """Reject a step that starts before 0 or does not end after it starts."""
    if start < 0:
        raise ProgramError(
            f"step {k} starts at {fmt(start)} s; times are seconds from the start, 0 or later"
        )
    if end < start:
        raise ProgramError(f"step {k} ends ({fmt(end)} s) before it starts ({fmt(start)} s)")
    if end == start:
        raise ProgramError(
            f"step {k} has no duration (starts and ends at {fmt(start)} s); "
            "give it an end time after its start"
        )


def check_timeline(spans: list[tuple[int, float, float]], what: str) -> None:
    """Steps numbered 1..n in order, none overlapping the previous one (gaps allowed)."""
    if not spans:
        raise ProgramError(f"{what} has no steps")
    n = len(spans)
    for pos, (k, _, _) in enumerate(spans, 1):
        if k != pos:
            numbers = ", ".join(str(s[0]) for s in spans)
            raise ProgramError(
                f"{what} steps must be numbered 1..{n} in order; the step at position {pos} "
                f"is numbered {k} (numbers given: {numbers})"
            )
    for (k0, _, e0), (k1, s1, _) in zip(spans, spans[1:], strict=False):
        if s1 < e0 - TIME_TOL:
            raise ProgramError(
                f"step {k1} starts at {fmt(s1)} s, before step {k0} ends at {fmt(e0)} s; "
                f"steps must not overlap: start step {k1} at {fmt(e0)} s or later"
            )


def check_keys(data: Any, where: str, required: tuple[str, ...], optional: tuple[str, ...]) -> None:
    """``data`` is a JSON object with all ``required`` keys and nothing unknown."""
    if not isinstance(data, Mapping):
        raise ProgramError(f"{where} must be a JSON object, got {type(data).__name__}")
    allowed = required + optional
    for key in data:
        if key not in allowed:
            hint = close_matches(str(key), allowed, n=1)
            maybe = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ProgramError(
                f"{where} has unknown field {key!r}{maybe}; allowed: {', '.join(allowed)}"
            )
    missing = [k for k in required if k not in data]
    if missing:
        raise ProgramError(f"{where} is missing {', '.join(repr(m) for m in missing)}")


def loads(text: str, what: str) -> Any:
    """Parse JSON; bad syntax or a repeated key is a ProgramError naming ``what``, line, column."""

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in items:
            if key in out:
                raise ProgramError(f"{what}: key {key!r} appears twice in one object; keep one")
            out[key] = value
        return out

    try:
        return json.loads(text, object_pairs_hook=pairs)
    except json.JSONDecodeError as e:
        raise ProgramError(
            f"{what}: invalid JSON at line {e.lineno}, column {e.colno}: {e.msg}"
        ) from None


class FrozenMap(Mapping[str, float]):
    """A read-only, hashable ``{joint: value}`` mapping (keeps insertion order).

    >>> m = FrozenMap({"a": 1.0})
    >>> m["a"], dict(m), hash(m) == hash(FrozenMap({"a": 1.0}))
    (1.0, {'a': 1.0}, True)
    """

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, float] | None = None) -> None:
        self._data: dict[str, float] = dict(data or {})

    def __getitem__(self, key: str) -> float:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __hash__(self) -> int:
        return hash(tuple(sorted(self._data.items())))

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Mapping):
            return self._data == dict(other.items())
        return NotImplemented

    def __repr__(self) -> str:
        return f"FrozenMap({self._data!r})"


def load_json_file(path: Any, what: str) -> Any:
    """The JSON in ``path``; unreadable files and bad JSON are ProgramErrors naming it."""
    import os

    where = f"{what} file {os.fspath(path)}"
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise ProgramError(f"{where}: cannot read it ({e.strerror or e})") from None
    return loads(text, where)
