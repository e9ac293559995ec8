"""The value types of spec fields. Each rejects what a YAML typo produces (strings,
booleans, nan, inf) with its own one-line rule, raised as a ValueError that pydantic
carries to :func:`anima.spec.errors.from_validation_error`."""

from __future__ import annotations

import math
import numbers
from typing import Annotated, Any, Literal, Mapping, Sequence

from pydantic import BeforeValidator

from anima.limits import (MAX_BATCH, MAX_ENVS, MAX_EPOCHS, MAX_LAYER, MAX_LAYERS, MAX_SEED,
                          MAX_STEPS, MIN_SIM_DT)
from anima.spec.errors import fail, hint, num, show, show_key, suggest


def check_keys(data: Mapping, known: Sequence[str]) -> None:
    """Reject a key that is not in ``known``, with a did-you-mean."""
    for key in data:
        if key not in known:
            raise fail("unknown key" + hint(key, known, "known keys"), show_key(key))


def number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"must be a number (got {show(value)})")
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(f"must be a finite number (got {show(value)})") from None
    if not math.isfinite(out):
        raise ValueError(f"must be a finite number (got {show(value)})")
    return out


def bounded(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False):
    """A number at least ``lo`` (above it when ``lo_open``), and at most ``hi`` if given."""
    def check(value: Any) -> float:
        out = number(value)
        if hi is not None:  # an interval
            left, right = ("(" if lo_open else "["), "]"
            if out > hi or out < lo or (lo_open and out == lo):
                raise ValueError(f"must be in {left}{lo:g}, {hi:g}{right} (got {num(out)})")
        elif lo is not None and (out < lo or (lo_open and out == lo)):
            raise ValueError(f"must be {'>' if lo_open else '>='} {lo:g} (got {num(out)})")
        return out
    return check


def integer(value: Any, *, positive: bool = False) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"must be an integer (got {show(value)})")
    if not isinstance(value, numbers.Integral):
        if not math.isfinite(value) or value != int(value):
            raise ValueError(f"must be an integer (got {show(value)})")
    out = int(value)  # 2e6 and 2.0 are integers too
    if positive and out <= 0:
        raise ValueError(f"must be > 0 (got {out})")
    return out


def integer_in(lo: int, hi: int):
    """An integer in [lo, hi]: sizes beyond ``hi`` would exhaust memory or time before
    doing anything useful, so they are refused with the limit in the rule."""
    def check(value: Any) -> int:
        out = integer(value)
        if not lo <= out <= hi:
            raise ValueError(f"must be in [{lo:,}, {hi:,}] (got {out:,})")
        return out
    return check


def boolean(value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"must be true or false (got {show(value)})")
    return value


def string(value: Any) -> str:
    if not isinstance(value, str):
        raise ValueError(f"must be a string (got {show(value)})")
    return value


def choice(*options: str):
    """One of ``options``, exactly as spelled, with a did-you-mean."""
    def check(value: Any) -> str:
        if isinstance(value, str) and value in options:
            return value
        allowed = ", ".join(repr(o) for o in options)
        guess = suggest(value, options)
        extra = f"; did you mean {guess!r}?" if guess is not None else ""
        raise ValueError(f"must be one of {allowed} (got {show(value)}{extra})")
    return check


def vec3(value: Any) -> Any:
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"must be a list of 3 numbers (got {show(value)})")
    if len(value) != 3:
        raise ValueError(f"must be a list of 3 numbers (got {len(value)})")
    return value


def sequence(value: Any) -> Any:
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"must be a list (got {show(value)})")
    return value


def mapping(value: Any) -> Any:
    if not isinstance(value, Mapping):
        raise ValueError(f"must be a mapping (got {show(value)})")
    return value


def none_is_empty(value: Any) -> Any:
    """A section written with nothing under it (``termination:``) is an empty one."""
    return {} if value is None else value


Number = Annotated[float, BeforeValidator(number)]
Positive = Annotated[float, BeforeValidator(bounded(0.0, lo_open=True))]
NonNegative = Annotated[float, BeforeValidator(bounded(0.0))]
Priority = Annotated[float, BeforeValidator(bounded(0.0, 1.0))]
UnitOpen = Annotated[float, BeforeValidator(bounded(0.0, 1.0, lo_open=True))]  # (0, 1]
Integer = Annotated[int, BeforeValidator(integer)]
PositiveInt = Annotated[int, BeforeValidator(lambda v: integer(v, positive=True))]
Bool = Annotated[bool, BeforeValidator(boolean)]

# Size limits (anima.limits; the command line's flags share them)
Envs = Annotated[int, BeforeValidator(integer_in(1, MAX_ENVS))]
Steps = Annotated[int, BeforeValidator(integer_in(1, MAX_STEPS))]
StepCount = Annotated[int, BeforeValidator(integer_in(0, MAX_STEPS))]  # 0 allowed
Seed = Annotated[int, BeforeValidator(integer_in(0, MAX_SEED))]
LayerSize = Annotated[int, BeforeValidator(integer_in(1, MAX_LAYER))]
BatchSize = Annotated[int, BeforeValidator(integer_in(1, MAX_BATCH))]
Epochs = Annotated[int, BeforeValidator(integer_in(1, MAX_EPOCHS))]
SimDt = Annotated[float, BeforeValidator(bounded(MIN_SIM_DT))]
Str = Annotated[str, BeforeValidator(string)]
Vec3 = Annotated[tuple[Number, Number, Number], BeforeValidator(vec3)]

GENERATIONS = ("random_at_episode_start", "sweep", "random_during_episode")
Generation = Annotated[
    Literal["random_at_episode_start", "sweep", "random_during_episode"],
    BeforeValidator(choice(*GENERATIONS)),
]
Objective = Annotated[Literal["maximize", "minimize"], BeforeValidator(choice("maximize", "minimize"))]
SymmetryMode = Literal["S", "A", "none"]
LockKind = Literal["rotation", "translation"]
LOCK_KINDS: tuple[LockKind, ...] = ("rotation", "translation")


def span(lo: float, *, lo_open: bool = False, hi: float | None = None):
    """A range ``[min, max]``, or one number for a fixed value (``300`` is ``[300, 300]``):
    both ends checked as :func:`bounded` (``lo``, ``lo_open``, ``hi``), and min <= max."""
    end = bounded(lo, hi, lo_open=lo_open)

    def check(value: Any) -> tuple[float, float]:
        if not isinstance(value, (list, tuple)):
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"must be a number or a range [min, max] (got {show(value)})")
            return end(value), end(value)
        if len(value) != 2:
            raise ValueError(f"must be a number or a range [min, max] (got a list of {len(value)})")
        out = []
        for i, v in enumerate(value):
            try:
                out.append(end(v))
            except ValueError as err:
                raise fail(str(err), i) from None
        if out[1] < out[0]:
            raise fail(f"must be >= min (got {num(out[1])} < {num(out[0])})", 1)
        return out[0], out[1]
    return check


# Ranges of the perturbations section: forces in N (>= 0), times in s and scales (> 0)
ForceRange = Annotated[tuple[float, float], BeforeValidator(span(0.0))]
TimeRange = Annotated[tuple[float, float], BeforeValidator(span(0.0, lo_open=True))]
ScaleRange = Annotated[tuple[float, float], BeforeValidator(span(0.0, lo_open=True))]
