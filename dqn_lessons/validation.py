"""The package's checks of its arguments: one small function per kind of value.

Bad input raises a ``ValueError`` that names the parameter and what it allows (DESIGN:
"never a NumPy traceback, never a silent NaN"). Each check returns the value it accepted,
converted (``numpy`` integers to ``int``, numbers to ``float``), so a caller writes
``n = check_int("n_clusters", n_clusters, 1, capacity)`` and goes on.

* :func:`check_int` — an integer, never a ``bool`` (``True`` is an ``int`` to Python, not a
  count to the course), in ``[low, high]``;
* :func:`check_real` — a finite real number (not a ``bool``) in a range whose ends may be open;
* :func:`check_choice` — one of a set of allowed values; each set is defined once, beside the
  class that implements its choices (``memory.WEIGHTINGS`` beside ``ClusterMemory``, …);
* :func:`check_seed` / :func:`check_seeds` — one seed (an int >= 0), or a non-empty list of
  distinct ones;
* :func:`check_states` — a non-empty ``(N, d)`` array of states.

>>> check_int("n_clusters", 4, 1, 8)
4
>>> check_int("n_clusters", True, 1)
Traceback (most recent call last):
...
ValueError: n_clusters must be an int >= 1, got True
>>> check_real("gamma", 0.95, 0.0, 1.0)
0.95
>>> check_choice("weighting", "reciprocal", ("uniform", "normalised", "reciprocal"))
'reciprocal'
>>> check_seeds(range(3))
[0, 1, 2]
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

__all__ = [
    "check_choice",
    "check_int",
    "check_real",
    "check_seed",
    "check_seeds",
    "check_states",
    "is_int",
]


def is_int(value) -> bool:
    """True for a Python or numpy integer that is not a ``bool``."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _int_range(low: int | None, high: int | None) -> str:
    if low is not None and high is not None:
        return f"in [{low}, {high}]"
    if low is not None:
        return f">= {low}"
    if high is not None:
        return f"<= {high}"
    return ""


def check_int(name: str, value, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` in ``[low, high]`` (either end None: unbounded).

    Raises:
        ValueError: "``name`` must be an int >= low (or in [low, high]), got …" for a bool, a
            float, a string … or an int outside the range.
    """
    allowed = _int_range(low, high)
    wanted = f"{name} must be an int{' ' + allowed if allowed else ''}"
    if not is_int(value):
        raise ValueError(f"{wanted}, got {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{wanted}, got {value!r}")
    return int(value)


def check_real(
    name: str,
    value,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a finite ``float`` in the interval from ``low`` to ``high``.

    Both ends are included unless ``low_open`` / ``high_open``; an infinite end is no bound
    (the value must still be finite).

    Raises:
        ValueError: "``name`` must be a finite number in [low, high], got …" (or "> low", …).
    """
    if math.isinf(low) and math.isinf(high):
        allowed = ""
    elif math.isinf(high):
        allowed = f" {'>' if low_open else '>='} {low}"
    elif math.isinf(low):
        allowed = f" {'<' if high_open else '<='} {high}"
    else:
        allowed = f" in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    wanted = f"{name} must be a finite number{allowed}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{wanted}, got {value!r}")
    number = float(value)
    inside = (number > low if low_open else number >= low) and (
        number < high if high_open else number <= high
    )
    if not (math.isfinite(number) and inside):
        raise ValueError(f"{wanted}, got {value!r}")
    return number


def check_choice(name: str, value, allowed: Collection):
    """``value`` if it is one of ``allowed`` (a tuple of the choices, defined once).

    Raises:
        ValueError: "``name`` must be one of (…), got …".
    """
    try:
        found = value in allowed
    except TypeError:  # an unhashable value asked of a set
        found = False
    if not found:
        raise ValueError(f"{name} must be one of {tuple(allowed)}, got {value!r}")
    return value


def check_seed(name: str, value) -> int:
    """One seed: an int >= 0 (a ``numpy.random.Generator`` or None are
    :func:`dqn_lessons.seeding.as_generator`'s to accept)."""
    return check_int(name, value, 0)


def check_seeds(seeds, name: str = "seeds") -> list[int]:
    """A non-empty sequence of distinct ints >= 0, as a list of ``int``.

    Raises:
        ValueError: naming ``name``: empty, not a sequence, an element that is not an
            int >= 0, or a repeated seed.
    """
    if isinstance(seeds, (str, bytes)):
        raise ValueError(f"{name} must be a non-empty sequence of ints >= 0, got {seeds!r}")
    try:
        seeds = list(seeds)
    except TypeError as error:
        raise ValueError(
            f"{name} must be a non-empty sequence of ints >= 0, got {seeds!r}"
        ) from error
    if not seeds:
        raise ValueError(f"{name} must be a non-empty sequence of ints >= 0")
    for seed in seeds:
        if not is_int(seed) or seed < 0:
            raise ValueError(f"{name} must be ints >= 0, got {seed!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{name} must be distinct, got {seeds}")
    return [int(s) for s in seeds]


def check_states(name: str, states) -> np.ndarray:
    """``states`` as a non-empty ``(N, d)`` float64 array.

    Raises:
        ValueError: "``name`` must be a non-empty (N, d) array, got shape …".
    """
    array = np.asarray(states, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty (N, d) array, got shape {array.shape}")
    return array
