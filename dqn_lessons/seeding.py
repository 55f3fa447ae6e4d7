"""Injected randomness: every random choice in the package draws from a generator passed in.

>>> rng = as_generator(7)
>>> int(rng.integers(100)) == int(as_generator(7).integers(100))
True
"""

from __future__ import annotations

import numpy as np

from .validation import check_seeds

__all__ = ["SeedLike", "as_generator", "check_seeds", "child_seed"]

SeedLike = int | np.random.Generator | None


def as_generator(seed: SeedLike) -> np.random.Generator:
    """Return a ``numpy.random.Generator`` for ``seed``.

    Args:
        seed: an ``int`` (>= 0), an existing ``Generator`` (returned as is, so the caller's
            stream is shared) or ``None`` (fresh OS entropy: not reproducible).

    Raises:
        ValueError: when ``seed`` is a negative int or of another type.
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None:
        return np.random.default_rng()
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an int >= 0, a numpy Generator or None, got {seed!r}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return np.random.default_rng(int(seed))


def child_seed(rng: np.random.Generator) -> int:
    """Draw a 31-bit integer seed from ``rng`` (for gymnasium resets and torch generators)."""
    return int(rng.integers(0, 2**31 - 1))
