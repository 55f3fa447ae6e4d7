"""Checks for the exercises of the lessons: did the learner's code do what the lesson asks?

Every exercise of the course is a function the learner completes in the notebook, between
nbgrader's markers ``### BEGIN SOLUTION`` / ``### END SOLUTION``. The learner's edition
(``python -m dqn_lessons exercises``) replaces that code by ``raise NotImplementedError``. The
cell after it calls a check from this package, e.g. ``checks.lesson02.check_td_update(td_update)``:
the check runs the learner's function on several cases, edge cases included, against the
package (the one real implementation), and either prints what passed or raises
:class:`CheckFailed` — an ``AssertionError`` that names the case, what was expected, what came
back and a hint, shown without a traceback into this package.

Two pieces every lesson uses:

* :func:`exercise` marks the learner's function with the exercise's name. Called while still
  unfinished, it raises :class:`ExerciseNotDone` with one clear sentence ("Exercise 02.1 (the
  TD update) is not done yet …"), in the check cell *and* in any later cell that uses it.
* In a notebook, importing this module also makes a ``NameError`` say, while an exercise is
  unfinished, that the missing name is probably the result of a cell that stopped at it.
* :class:`Checker` collects cases: ``check.case(label, got, expected, hint=...)`` compares
  (numbers with a tolerance, arrays elementwise, anything else with ``==``) and
  ``check.done()`` prints the summary.

>>> @exercise("00.1", "doubling")
... def double(x):
...     raise NotImplementedError
>>> try:
...     double(2)
... except ExerciseNotDone as error:
...     print(error)
Exercise 00.1 (doubling) is not done yet: write your code in its cell (replace the `raise NotImplementedError` line) and run that cell again.
>>> check = Checker("00.1", "doubling")
>>> check.case("x = 2", 4, 4)
>>> check.done()
Exercise 00.1 (doubling): all 1 checks passed ✓
  ✓ x = 2
"""

from __future__ import annotations

import functools
import importlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["CheckFailed", "ExerciseNotDone", "exercise", "Checker", "call"]


class _ShortTraceback:
    """IPython shows ``_render_traceback_()`` instead of a traceback: the learner sees the
    message, not the frames of the check that raised it."""

    def _render_traceback_(self) -> list[str]:
        return [f"\x1b[31m{type(self).__name__}\x1b[0m: {self}"]


class ExerciseNotDone(_ShortTraceback, NotImplementedError):
    """The learner's function still raises ``NotImplementedError``."""


class CheckFailed(_ShortTraceback, AssertionError):
    """A check found a case where the learner's code disagrees with the lesson."""


def _label(number: str, title: str) -> str:
    return f"Exercise {number} ({title})"


_UNFINISHED: dict[str, str] = {}
"""Exercises whose function raised ExerciseNotDone and has not run since: number → label."""


def _name_error_hint(shell, etype, evalue, tb, tb_offset=None):
    """IPython handler for NameError: if an exercise is unfinished, the missing name is most
    likely the result of a cell that stopped at it — say which exercise to finish."""
    if _UNFINISHED:
        *others, latest = _UNFINISHED.values()
        text = (
            f"{latest} is not done yet, and this cell needs a result of an earlier cell that "
            f"stopped there ({evalue}). Finish it, then run the cells after it again."
        )
        if others:
            text += f" (Also not done yet: {', '.join(others)}.)"
        error = ExerciseNotDone(text)
        shell.showtraceback((ExerciseNotDone, error, tb), tb_offset=tb_offset)
    else:
        shell.showtraceback((etype, evalue, tb), tb_offset=tb_offset)


def _install_name_error_hint() -> None:
    """In a notebook (IPython), route NameErrors through :func:`_name_error_hint`."""
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover - IPython is a dependency of the notebooks only
        return
    shell = get_ipython()
    if shell is not None and hasattr(shell, "set_custom_exc"):
        shell.set_custom_exc((NameError,), _name_error_hint)


def exercise(number: str, title: str) -> Callable[[Callable], Callable]:
    """Mark a learner's function as exercise ``number`` ("02.1") titled ``title``.

    The wrapped function behaves exactly as written, except that a ``NotImplementedError``
    raised by its unfinished body becomes an :class:`ExerciseNotDone` that names the exercise
    (so a later cell that needs its result says which exercise to finish).
    """

    def mark(function: Callable) -> Callable:
        @functools.wraps(function)
        def wrapper(*args, **kwargs):
            try:
                result = function(*args, **kwargs)
            except ExerciseNotDone:
                raise
            except NotImplementedError:
                _UNFINISHED[number] = _label(number, title)
                raise ExerciseNotDone(
                    f"{_label(number, title)} is not done yet: write your code in its cell "
                    "(replace the `raise NotImplementedError` line) and run that cell again."
                ) from None
            _UNFINISHED.pop(number, None)
            return result

        wrapper.exercise = (number, title)
        return wrapper

    return mark


def _describe(value: Any) -> str:
    if isinstance(value, np.ndarray):
        text = np.array2string(value, precision=4, threshold=20, separator=", ")
        return f"array{value.shape} {text}"
    if isinstance(value, float):
        return f"{value:.6g}"
    text = repr(value)
    return text if len(text) < 300 else text[:300] + " …"


def _close(got: Any, expected: Any, atol: float, rtol: float) -> bool:
    if isinstance(expected, (np.ndarray, list, tuple)) and not isinstance(expected, str):
        try:
            got_array = np.asarray(got, dtype=float)
            expected_array = np.asarray(expected, dtype=float)
        except (TypeError, ValueError):
            return got == expected
        return got_array.shape == expected_array.shape and bool(
            np.allclose(got_array, expected_array, atol=atol, rtol=rtol, equal_nan=True)
        )
    if isinstance(expected, (float, int, np.floating, np.integer)) and not isinstance(
        expected, bool
    ):
        try:
            value = float(got)
        except (TypeError, ValueError):
            return False
        if math.isnan(float(expected)):
            return math.isnan(value)
        return math.isclose(value, float(expected), abs_tol=atol, rel_tol=rtol)
    return got == expected


class Checker:
    """Runs the cases of one exercise and reports them.

    Args:
        number, title: the exercise, as in :func:`exercise`.
        atol, rtol: default tolerances for numbers and arrays.
    """

    def __init__(self, number: str, title: str, atol: float = 1e-6, rtol: float = 1e-6):
        self.name = _label(number, title)
        self.atol, self.rtol = atol, rtol
        self.passed: list[str] = []

    def fail(self, label: str, message: str, hint: str = "") -> None:
        """Fail with a message of one's own (for a case that is not a comparison)."""
        text = f"{self.name}: case '{label}': {message}"
        if hint:
            text += f"\n  Hint: {hint}"
        if self.passed:
            text += f"\n  (passed before it: {', '.join(self.passed)})"
        raise CheckFailed(text)

    def case(
        self,
        label: str,
        got: Any,
        expected: Any,
        hint: str = "",
        atol: float | None = None,
        rtol: float | None = None,
    ) -> None:
        """Compare ``got`` with ``expected``; raise :class:`CheckFailed` if they differ."""
        atol = self.atol if atol is None else atol
        rtol = self.rtol if rtol is None else rtol
        if not _close(got, expected, atol, rtol):
            self.fail(
                label,
                f"expected {_describe(expected)}, got {_describe(got)}",
                hint,
            )
        self.passed.append(label)

    def ok(self, label: str, condition: bool, message: str, hint: str = "") -> None:
        """Pass ``label`` if ``condition`` holds, else fail with ``message``."""
        if not condition:
            self.fail(label, message, hint)
        self.passed.append(label)

    def done(self) -> None:
        """Print the summary of the passed cases."""
        print(f"{self.name}: all {len(self.passed)} checks passed ✓")
        for label in self.passed:
            print(f"  ✓ {label}")


def call(check: Checker, label: str, function: Callable, *args, **kwargs) -> Any:
    """Call the learner's ``function``; an error inside it fails the check with its message.

    :class:`ExerciseNotDone` passes through unchanged (the exercise is not written yet).
    """
    try:
        return function(*args, **kwargs)
    except ExerciseNotDone:
        raise
    except Exception as error:  # the learner's code raised: say where, briefly
        check.fail(label, f"your function raised {type(error).__name__}: {error}")


_install_name_error_hint()


def __getattr__(name: str):
    """``checks.lesson02`` and the like: each lesson's checks, imported when first used."""
    if name.startswith("lesson") and name[6:].isdigit():
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
