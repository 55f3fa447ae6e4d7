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
* Every widget of a lesson is moved in the kernel nbmake executed it in: the code of
  tests/widget_probe.py runs as one more cell after the lesson's (tests/test_widgets.py says
  what it checks), so each lesson is executed once for both.
* Each lesson nbmake executed without error is kept in the site's quick cache
  (``keep_for_the_site``), where ``python -m dqn_lessons site --quick`` renders it without
  executing it again (tests/test_site.py, run last, reads the committed full-budget site).
"""

from __future__ import annotations

# As the command line does first (dqn_lessons/__main__.py), before anything loads torch: ask MKL
# and torch for their AVX2 code paths (experiments.pin_numeric_paths says why). Otherwise, on an
# AVX-512 processor, this process's torch takes AVX-512 while the CLI processes a test starts take
# AVX2, and a test that compares a run made by the CLI with one made here compares two machines.
from dqn_lessons.experiments import pin_numeric_paths

pin_numeric_paths()

import os  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import pytest  # noqa: E402

ROOT = pathlib.Path(__file__).parent
sys.path.insert(0, str(ROOT / "tests"))  # the widget checks of tests/test_widgets.py

os.environ["DQN_LESSONS_QUICK"] = "1"
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
# One thread per process for torch's and the BLAS libraries' kernels, inherited by the
# notebooks' kernels: pytest-xdist already runs one worker per core, and the course's networks
# are small, so a second thread per process only fights the other worker for the cores.
# Measured beside a 2-process training grid: lesson 03's 200 learning steps on one batch took
# 33 s with torch's default 2 threads and under 1 s with one (the lesson 55 s -> 21 s);
# test_agent, test_networks and the lesson-03 and -09 checks 44 s -> 29 s.
for _variable in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")


def count_figures(nb) -> int:
    """Number of ``image/png`` outputs in an executed notebook."""
    return sum(
        "image/png" in output.get("data", {})
        for cell in nb.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
    )


def probing_client(probe_source: str | None, holder: dict):
    """nbmake's client: :class:`HeadlessClient` that, when ``probe_source`` is given, runs it as
    one more cell after the lesson's, in the same kernel, and hands that cell to ``holder``
    (the lesson's notebook, which nbmake and the site see, does not keep it)."""
    import nbformat
    from nbclient.util import run_sync

    from dqn_lessons._execution import HeadlessClient

    class ProbingClient(HeadlessClient):
        async def async_execute(self, reset_kc=False, **kwargs):
            if probe_source is None:
                return await super().async_execute(reset_kc=reset_kc, **kwargs)
            probe = nbformat.v4.new_code_cell(probe_source)
            self.nb.cells.append(probe)
            holder["probe"] = probe
            try:
                return await super().async_execute(reset_kc=reset_kc, **kwargs)
            finally:
                self.nb.cells.remove(probe)

        def execute(self, **kwargs):
            # NotebookClient.execute is run_sync(NotebookClient.async_execute), bound to the
            # base class's coroutine when nbclient defines it: route it through ours
            return run_sync(self.async_execute)(**kwargs)

        def _get_timeout(self, cell):
            if cell is holder.get("probe"):
                return PROBE_TIMEOUT  # every widget of the lesson, moved: one long cell
            return super()._get_timeout(cell)

    return ProbingClient


PROBE_TIMEOUT = 900


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    if not getattr(item, "nbmake", False):
        yield
        return
    import test_widgets  # tests/ is on sys.path (above)
    from nbmake import nb_run
    from nbmake.nb_run import NotebookRun

    path = pathlib.Path(str(item.path))
    probe_source = test_widgets.probe_source(path) if test_widgets.uses_widgets(path) else None
    executed, holder = {}, {}
    started = time.perf_counter()
    original = NotebookRun.execute
    original_client = nb_run.NotebookClient

    def execute_and_keep(self, *args, **kwargs):
        result = original(self, *args, **kwargs)
        executed["nb"] = result.nb
        return result

    NotebookRun.execute = execute_and_keep
    nb_run.NotebookClient = probing_client(probe_source, holder)
    try:
        outcome = yield
    finally:
        NotebookRun.execute = original
        nb_run.NotebookClient = original_client
    if outcome.excinfo is not None or "nb" not in executed:
        mark_failed_for_the_site(path)
        return
    if count_figures(executed["nb"]) == 0:
        outcome.force_exception(
            AssertionError(f"{item.name} ran but showed no figure (no image/png output)")
        )
        return
    keep_for_the_site(path, executed["nb"], started)
    if probe_source is not None:
        try:
            test_widgets.check_probe(path, holder.get("probe"), item.config)
        except BaseException as error:  # a widget failed (or the known-problem xfail)
            outcome.force_exception(error)


def failed_marker(path: pathlib.Path) -> pathlib.Path:
    """Where a lesson's failed execution is noted, under its key (beside the quick cache)."""
    from dqn_lessons import site

    key = site.execution_key(path, quick=True)
    return ROOT / site.QUICK_CACHE / f"{path.stem}.{key[:16]}.failed"


def mark_failed_for_the_site(path: pathlib.Path) -> None:
    if path.parent.resolve() == (ROOT / "notebooks").resolve():
        marker = failed_marker(path)
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text("nbmake: this lesson failed\n")


def keep_for_the_site(path: pathlib.Path, nb, started: float) -> None:
    """Store a lesson nbmake executed without error in the site's quick cache, under its key
    (``python -m dqn_lessons site --quick`` then renders them without executing them)."""
    from dqn_lessons import site

    if path.parent.resolve() != (ROOT / "notebooks").resolve():
        return
    key = site.execution_key(path, quick=True)
    failed_marker(path).unlink(missing_ok=True)
    seconds = time.perf_counter() - started
    site.store(nb, path, ROOT / site.QUICK_CACHE, key, seconds, "python -m pytest (nbmake)")


LESSONS_RUN = pytest.StashKey[set]()


def pytest_collection_modifyitems(config, items):
    """The lessons first and the site tests last (kept from when the site test reused the
    lessons nbmake executed), and remember which lessons this session executes.

    With pytest-xdist (``--dist load``) each test goes to the next free worker. (When the site
    test built the site from the lessons nbmake executed, it waited for lessons another worker
    was still executing; it now reads the committed executions, site/executed/.) Keeping
    the lessons and the site test on one worker with ``--dist loadgroup`` and ``xdist_group``
    marks added here did not work (pytest 9.2, pytest-xdist 3.8: the workers reported no
    groups, so each test was a scope of its own; ``bash .ci/run`` passed so: 1268 tests in
    24 minutes).
    """
    lessons = [item for item in items if getattr(item, "nbmake", False)]
    site = [item for item in items if item.nodeid.startswith("tests/test_site.py")]
    chosen = {id(item) for item in lessons + site}
    middle = [item for item in items if id(item) not in chosen]
    items[:] = lessons + middle + site
    config.stash[LESSONS_RUN] = {pathlib.Path(str(item.path)).name for item in lessons}


@pytest.fixture
def small_zoo():
    """``small_zoo(name, **changes)``: a lesson-10 config shrunk to seconds, through the same
    code paths (its task, the Huber loss, clipping, train_every × gradient_steps, the linear
    ε) with a small network and memory (tests/test_train.py, tests/test_batched.py)."""
    from dataclasses import replace

    from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS

    def make(name: str, **changes):
        return replace(
            BEYOND_CARTPOLE_CONFIGS[name],
            hidden_sizes=(32, 32),
            memory_size=800,
            batch_size=32,
            learning_starts=200,
            max_steps=700,
            epsilon_decay_steps=200,
            target_update=20,
            **changes,
        )

    return make
