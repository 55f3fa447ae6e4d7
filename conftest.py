"""Test configuration shared by the unit tests and the nbmake notebook runs.

* Quick mode is set here, by the test configuration itself: every notebook kernel started by
  nbmake (or by the tests) inherits ``DQN_LESSONS_QUICK=1`` and runs on small budgets.
* nbmake executes the notebooks with :class:`dqn_lessons._execution.HeadlessClient`: nbclient
  without its Output-widget mimic, whose messages on the shell channel could leave an executed
  ``widgets.interact`` cell waiting forever for a reply that had already arrived
  (jupyter/nbclient#312; the module's docstring says why). A widget's figure then lands in the
  cell's outputs, where the figure check below counts it.
* Every notebook must show at least one figure. nbmake only reports cell errors, so after it
  executes a notebook we look at the executed copy: a notebook whose outputs hold no
  ``image/png`` fails (this catches, e.g., ``MPLBACKEND=Agg`` silently swallowing plots).
"""

from __future__ import annotations

import os
import pathlib
import time

import pytest

ROOT = pathlib.Path(__file__).parent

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
    from nbmake import nb_run
    from nbmake.nb_run import NotebookRun

    from dqn_lessons._execution import HeadlessClient

    executed = {}
    started = time.perf_counter()
    original = NotebookRun.execute
    original_client = nb_run.NotebookClient

    def execute_and_keep(self, *args, **kwargs):
        result = original(self, *args, **kwargs)
        executed["nb"] = result.nb
        return result

    NotebookRun.execute = execute_and_keep
    nb_run.NotebookClient = HeadlessClient
    try:
        outcome = yield
    finally:
        NotebookRun.execute = original
        nb_run.NotebookClient = original_client
    if outcome.excinfo is None and "nb" in executed and count_figures(executed["nb"]) == 0:
        outcome.force_exception(
            AssertionError(f"{item.name} ran but showed no figure (no image/png output)")
        )
    elif outcome.excinfo is None and "nb" in executed:
        keep_for_the_site(pathlib.Path(str(item.path)), executed["nb"], started)


def keep_for_the_site(path: pathlib.Path, nb, started: float) -> None:
    """Store a lesson nbmake executed without error in the site's quick cache, under its key
    (tests/test_site.py then builds the site without executing the lessons again)."""
    from dqn_lessons import site

    if path.parent.resolve() != (ROOT / "notebooks").resolve():
        return
    key = site.execution_key(path, quick=True)
    seconds = time.perf_counter() - started
    site.store(nb, path, ROOT / site.QUICK_CACHE, key, seconds, "python -m pytest (nbmake)")


def pytest_collection_modifyitems(config, items):
    """The site test last: it reuses the lessons nbmake executed (keep_for_the_site)."""
    last = [item for item in items if "test_site.py::test_the_site_builds" in item.nodeid]
    items[:] = [item for item in items if item not in last] + last
