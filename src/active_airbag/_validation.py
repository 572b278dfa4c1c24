"""Declarative bounds for frozen parameter dataclasses.

A field declared with :func:`bounded` carries its allowed range in its
metadata; :func:`check_bounds` collects every violation of a dataclass
instance so that one error lists them all (see ``errors.raise_problems``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from .errors import Problem, raise_problems

__all__ = ["bounded", "check_bounds", "describe_range", "out_of_range"]


def bounded(
    default: float = dataclasses.MISSING,  # type: ignore[assignment]
    *,
    low: float | None = 0.0,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    integer: bool = False,
    doc: str = "",
) -> Any:
    """A number dataclass field with an allowed range ``[low, high]``.

    Parameters
    ----------
    default : float, optional
        Default value (SI units); without one the field is required.
    low, high : float or None
        Bounds; ``None`` means unbounded on that side.
    low_open, high_open : bool
        Whether the bound itself is excluded.
    integer : bool
        The value must be an integer (a count, an order).
    doc : str
        One line describing the field, its unit and its source.
    """
    meta = {"low": low, "high": high, "low_open": low_open, "high_open": high_open, "integer": integer, "doc": doc}
    return dataclasses.field(default=default, metadata=meta)


def describe_range(meta: dict[str, Any]) -> str:
    """Human-readable allowed range of a bounded field."""
    low, high = meta.get("low"), meta.get("high")
    left = "(" if meta.get("low_open") else "["
    right = ")" if meta.get("high_open") else "]"
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    if low is None:
        left = "("
    if high is None:
        right = ")"
    kind = "an integer" if meta.get("integer") else "a finite number"
    return f"{kind} in {left}{lo}, {hi}{right}"


def out_of_range(value: float, meta: dict[str, Any]) -> bool:
    """Whether ``value`` is not a finite number in the range of a bounded field's ``meta``."""
    return not math.isfinite(value) or _violates(float(value), meta)


def _violates(value: float, meta: dict[str, Any]) -> bool:
    low, high = meta.get("low"), meta.get("high")
    if low is not None and (value < low or (meta.get("low_open") and value == low)):
        return True
    if high is not None and (value > high or (meta.get("high_open") and value == high)):
        return True
    return False


_FIELDS: dict[type, tuple[tuple[str, dict[str, Any]], ...]] = {}


def _bounded_fields(cls: type) -> tuple[tuple[str, dict[str, Any]], ...]:
    """The bounded fields of a dataclass and their range metadata (read once per class: a study checks thousands)."""
    found = _FIELDS.get(cls)
    if found is None:
        found = tuple((f.name, dict(f.metadata)) for f in dataclasses.fields(cls) if "low" in f.metadata)
        _FIELDS[cls] = found
    return found


def check_bounds(obj: Any) -> list[Problem]:
    """Every bounded field of ``obj`` that is not a finite number in its range."""
    problems: list[Problem] = []
    for name, meta in _bounded_fields(type(obj)):
        value = getattr(obj, name)
        integer = bool(meta.get("integer"))
        if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
            problems.append((name, value, describe_range(meta) if integer else "a number"))
            continue
        if not math.isfinite(value) or _violates(float(value), meta):
            problems.append((name, value, describe_range(meta)))
    return problems


def validate(obj: Any, owner: str, extra: list[Problem] | None = None) -> None:
    """Raise one ``ParameterError`` for all bound violations plus ``extra``."""
    raise_problems(owner, check_bounds(obj) + list(extra or []))
