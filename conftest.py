"""Test configuration shared by the unit tests and the nbmake notebook runs.

* Quick mode is set here, by the test configuration itself: every notebook kernel started by
  nbmake (or by the tests) inherits ``DQN_LESSONS_QUICK=1`` and runs on small budgets.
* Every notebook must show at least one figure. nbmake only reports cell errors, so after it
  executes a notebook we look at the executed copy: a notebook whose outputs hold no
  ``image/png`` fails (this catches, e.g., ``MPLBACKEND=Agg`` silently swallowing plots).
"""

from __future__ import annotations

import os

import pytest

os.environ["DQN_LESSONS_QUICK"] = "1"
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


def count_figures(nb) -> int:
    """Number of ``image/png`` outputs in an executed notebook."""
    return sum(
        "image/png" in output.get("data", {})
        for cell in nb.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    if not getattr(item, "nbmake", False):
        yield
        return
    from nbmake.nb_run import NotebookRun

    executed = {}
    original = NotebookRun.execute

    def execute_and_keep(self, *args, **kwargs):
        result = original(self, *args, **kwargs)
        executed["nb"] = result.nb
        return result

    NotebookRun.execute = execute_and_keep
    try:
        outcome = yield
    finally:
        NotebookRun.execute = original
    if outcome.excinfo is None and "nb" in executed and count_figures(executed["nb"]) == 0:
        outcome.force_exception(
            AssertionError(f"{item.name} ran but showed no figure (no image/png output)")
        )
