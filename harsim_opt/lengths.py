"""Plausibility bounds of workplace lengths given in m.

A table 70 m high or a crate 40 m in front of the feet is not a workplace but a value
typed in cm where m are expected. Heights (of tables, shelves, seats above the floor),
sizes (depths, widths, thicknesses, a crate's edges) and positions (in the world frame)
are refused outside these bounds, and the message asks "did you give cm?" where the
value read in cm would be plausible. The bounds are sanity bounds, not ergonomic
limits (model assumption: no workplace item is higher than 2.5 m, larger than 3 m, or
farther than 5 m from the person; no body dimension, a person's own segment length or
height, exceeds 2.5 m).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

#: Plausible range of each kind of length, m (inclusive).
BOUNDS: dict[str, tuple[float, float]] = {
    "height": (0.0, 2.5),
    "size": (0.0, 3.0),
    "position": (-5.0, 5.0),
    "body": (0.0, 2.5),
}

_NOUN = {"height": "a height", "size": "a size", "position": "a position",
         "body": "a body dimension"}


def _values(value) -> list[float] | None:
    """``value`` as a list of finite floats (a number or a list of numbers), or None."""
    items = value if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else [value]
    if hasattr(items, "tolist"):
        items = items.tolist()
        items = items if isinstance(items, list) else [items]
    try:
        out = [float(v) for v in items]
    except (TypeError, ValueError):
        return None
    return out if all(math.isfinite(v) for v in out) else None


#: Out-of-range values at least this large (in the number given) are taken for
#: centimetres typed where metres are expected (90 for 0.90 m); smaller ones are not.
_CM_TYPO = 10.0


def _inside(v: float, kind: str) -> bool:
    lo, hi = BOUNDS[kind]
    return lo <= v <= hi


def implausible(value, kind: str, noun: str | None = None, *,
                each: str = "each coordinate") -> str | None:
    """What is allowed, when ``value`` (m; a number, or the coordinates of a position)
    lies outside the plausible range of a ``kind`` of length (:data:`BOUNDS`); None when
    it is plausible (or not finite numbers: that is checked elsewhere).

    The text says "in m (did you give cm?)" when the values out of range, read in cm,
    would be plausible: ``implausible(90, "height")`` is ``'must be a height in m (did you
    give cm? 90 cm is 0.9 m): at most 2.5 m'``. ``noun`` replaces "a height" etc., ``each``
    names a list's items.
    """
    values = _values(value)
    if values is None:
        return None
    out = [v for v in values if not _inside(v, kind)]
    if not out:
        return None
    lo, hi = BOUNDS[kind]
    noun = noun or _NOUN[kind]
    span = (f"within +-{hi:g} m" if lo == -hi else
            (f"from 0 to {hi:g} m" if any(v < 0 for v in out) else f"at most {hi:g} m")
            if lo == 0 else f"within [{lo:g}, {hi:g}] m")
    if len(values) > 1 or isinstance(value, (list, tuple)) or np.ndim(value) > 0:
        span = f"{each} {span}"
    # a cm typo is a number of ten or more that reads plausibly in cm
    if all(abs(v) >= _CM_TYPO and _inside(v / 100, kind) for v in out):
        cm = ", ".join(f"{v:g} cm is {round(v / 100, 6):g} m" for v in out)
        return f"must be {noun} in m (did you give cm? {cm}): {span}"
    return f"must be {noun} in m, {span} (a plausibility bound)"


def check_plausible(value, name: str, kind: str, shown=None) -> None:
    """Raise an :class:`~harsim_opt.errors.InputError` on field ``name`` when ``value``
    (m) lies outside the plausibility bound of its ``kind`` (see :func:`implausible`);
    ``shown``: the value as given, for the message (default ``value``)."""
    problem = implausible(value, kind)
    if problem:
        raise InputError(name, value if shown is None else shown, problem)
