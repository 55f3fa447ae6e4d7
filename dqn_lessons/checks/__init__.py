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
import os
import sysconfig
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = [
    "CheckFailed",
    "ExerciseNotDone",
    "exercise",
    "Checker",
    "call",
    "first_difference",
    "describe_difference",
    "describe_step_difference",
    "learner_line",
]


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


def _number(value: Any) -> str:
    return f"{float(value):.6g}" if np.isfinite(value) else repr(float(value))


def first_difference(
    got: Any, expected: Any, atol: float = 1e-6, rtol: float = 1e-6
) -> tuple[tuple[int, ...], float, float, int] | None:
    """The first entry (in C order) where two arrays of one shape differ, or None.

    Args:
        got, expected: array-likes of numbers with the same shape.
        atol, rtol: the tolerances of :func:`numpy.isclose` (NaN equals NaN).

    Returns:
        ``(index, expected_value, got_value, n_differing)`` or None when all entries agree.

    >>> first_difference([[1, 2], [3, 4]], [[1, 2], [3, 5]])
    ((1, 1), 5.0, 4.0, 1)
    """
    got_array = np.asarray(got, dtype=float)
    expected_array = np.asarray(expected, dtype=float)
    wrong = ~np.isclose(got_array, expected_array, atol=atol, rtol=rtol, equal_nan=True)
    if not wrong.any():
        return None
    flat = int(np.flatnonzero(wrong)[0])
    index = tuple(int(i) for i in np.unravel_index(flat, expected_array.shape))
    return index, float(expected_array[index]), float(got_array[index]), int(wrong.sum())


def describe_difference(
    got: Any,
    expected: Any,
    atol: float = 1e-6,
    rtol: float = 1e-6,
    names: Sequence[str] | None = None,
) -> str:
    """Say where an array (a table, a vector) differs from the expected one, without printing it.

    Args:
        got, expected: what came back and what was expected (array-likes of numbers).
        atol, rtol: tolerances, as in :func:`first_difference`.
        names: optional names of the axes (``("s", "a")``) used to spell the index.

    Returns:
        One sentence: a shape mismatch, or the first differing entry (index, expected, got) and
        how many entries differ; a short vector (at most 6 entries) is shown whole as well.

    >>> print(describe_difference([[0, 1], [2, 3]], [[0, 1], [2, 4]], names=("s", "a")))
    first differing entry [s=1, a=1]: expected 4, got 3 (1 of 4 entries differ)
    """
    try:
        got_array = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return f"expected {_describe(np.asarray(expected))}, got {_describe(got)}"
    expected_array = np.asarray(expected, dtype=float)
    if got_array.shape != expected_array.shape:
        return f"expected an array of shape {expected_array.shape}, got shape {got_array.shape}"
    found = first_difference(got_array, expected_array, atol, rtol)
    if found is None:
        return "no entry differs"
    index, want, have, count = found
    if names and len(names) == len(index):
        where = "[" + ", ".join(f"{n}={i}" for n, i in zip(names, index, strict=True)) + "]"
    else:
        where = f"at index {index[0] if len(index) == 1 else index}"
    text = (
        f"first differing entry {where}: expected {_number(want)}, got {_number(have)} "
        f"({count} of {expected_array.size} entries differ)"
    )
    if expected_array.ndim == 1 and expected_array.size <= 6:
        text += f"; expected {_describe(expected_array)}, got {_describe(got_array)}"
    return text


def describe_step_difference(
    got: Any, expected: Any, atol: float = 1e-9, rtol: float = 1e-9, width: int = 5, name="step"
) -> str:
    """Say at which step two sequences first differ, with the steps just around it.

    Unlike a printed prefix (identical when the difference comes late), the window shown is
    centred on the first differing step.

    Args:
        got, expected: 1-D sequences of numbers of the same length.
        atol, rtol: tolerances, as in :func:`first_difference`.
        width: how many steps to show on each side of the first difference.
        name: what one entry is called ("step", "episode").

    Returns:
        One or three lines: the step, expected and got there, then both windows.

    >>> print(describe_step_difference([0, 0, 0, 1, 0], [0, 0, 0, 0, 0], width=1))
    first difference at step 3: expected 0, got 1
      steps 2–4, expected: [0.0, 0.0, 0.0]
                 got:      [0.0, 1.0, 0.0]
    """
    got_array = np.asarray(got, dtype=float).ravel()
    expected_array = np.asarray(expected, dtype=float).ravel()
    found = first_difference(got_array, expected_array, atol, rtol)
    if found is None:
        return "no step differs"
    (g,), want, have, _ = found
    lo, hi = max(0, g - width), min(expected_array.size, g + width + 1)
    label = f"{name}s {lo}–{hi - 1}, expected: "
    return (
        f"first difference at {name} {g}: expected {_number(want)}, got {_number(have)}\n"
        f"  {label}{np.round(expected_array[lo:hi], 6).tolist()}\n"
        f"  {' ' * (len(label) - len('expected: '))}got:      {np.round(got_array[lo:hi], 6).tolist()}"
    )


_LIBRARY_DIRS = tuple(
    os.path.realpath(path)
    for path in {
        sysconfig.get_paths()[key] for key in ("stdlib", "platstdlib", "purelib", "platlib")
    }
)
_PACKAGE_DIR = os.path.realpath(os.path.dirname(os.path.dirname(__file__)))


def _is_learners(filename: str) -> bool:
    """Whether a traceback frame's file is the learner's (not a library's, not this package's)."""
    if filename.startswith("<frozen"):
        return False
    path = os.path.realpath(filename)
    inside = (path + os.sep).startswith
    return not inside(_PACKAGE_DIR + os.sep) and not any(
        inside(directory + os.sep) for directory in _LIBRARY_DIRS
    )


def learner_line(error: BaseException) -> str:
    """Where in the learner's code an exception was raised: the deepest frame of their code.

    Args:
        error: an exception raised while a check ran the learner's function.

    Returns:
        ``"line 7 of `td_update`: Q[s, a] = …"`` (the line number of the notebook cell or file),
        plus, when the error was raised deeper, in a library called from that line, where; or
        "" when no frame of the traceback is the learner's.
    """
    frames = traceback.extract_tb(error.__traceback__)
    mine = [frame for frame in frames if _is_learners(frame.filename)]
    if not mine:
        return ""
    frame = mine[-1]
    text = f"line {frame.lineno} of `{frame.name}`"
    if frame.line:
        text += f": {frame.line.strip()}"
    if frames[-1] is not frame:
        deepest = frames[-1]
        text += f"\n  (raised inside `{deepest.name}` of {os.path.basename(deepest.filename)}, called from that line)"
    return text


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


def _mismatch(got: Any, expected: Any, atol: float, rtol: float, names=None) -> str:
    """The message for a failed comparison: the first differing entry of an array."""
    if isinstance(expected, np.ndarray) or (
        isinstance(expected, (list, tuple)) and np.asarray(expected).dtype.kind in "fiub"
    ):
        try:
            np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            return f"expected {_describe(np.asarray(expected))}, got {_describe(got)}"
        return describe_difference(got, expected, atol, rtol, names)
    return f"expected {_describe(expected)}, got {_describe(got)}"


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
        self.notes: list[str] = []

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
        names: Sequence[str] | None = None,
    ) -> None:
        """Compare ``got`` with ``expected``; raise :class:`CheckFailed` if they differ.

        An array (a table) that differs is not printed whole: the message names its first
        differing entry (:func:`describe_difference`, with the axes' ``names`` if given).
        """
        atol = self.atol if atol is None else atol
        rtol = self.rtol if rtol is None else rtol
        if not _close(got, expected, atol, rtol):
            self.fail(label, _mismatch(got, expected, atol, rtol, names), hint)
        self.passed.append(label)

    def ok(self, label: str, condition: bool, message: str, hint: str = "") -> None:
        """Pass ``label`` if ``condition`` holds, else fail with ``message``."""
        if not condition:
            self.fail(label, message, hint)
        self.passed.append(label)

    def note(self, text: str) -> None:
        """Add a remark shown after the passed cases (an optional extra that did not hold)."""
        self.notes.append(text)

    def done(self) -> None:
        """Print the summary of the passed cases, then any notes."""
        print(f"{self.name}: all {len(self.passed)} checks passed ✓")
        for label in self.passed:
            print(f"  ✓ {label}")
        for text in self.notes:
            print(f"  · {text}")


def call(check: Checker, label: str, function: Callable, *args, **kwargs) -> Any:
    """Call the learner's ``function``; an error inside it fails the check with its message
    and the learner's line that raised it (see :func:`learner_line`).

    :class:`ExerciseNotDone` passes through unchanged (the exercise is not written yet).
    """
    try:
        return function(*args, **kwargs)
    except ExerciseNotDone:
        raise
    except Exception as error:  # the learner's code raised: say where, briefly
        where = learner_line(error)
        message = f"your function raised {type(error).__name__}: {error}"
        if where:
            message += f"\n  at {where}"
        check.fail(label, message)


_install_name_error_hint()


def __getattr__(name: str):
    """``checks.lesson02`` and the like: each lesson's checks, imported when first used."""
    if name.startswith("lesson") and name[6:].isdigit():
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
