"""The learner's edition (``exercises/``) and the exercises of the teacher's edition (``notebooks/``).

Three groups of tests:

* the generator (dqn_lessons/editions.py) on small fixture notebooks: the stub text and its
  indentation, two regions in a cell, untouched cells, cleared outputs, bad input, determinism,
  the command line; and, where nbgrader is installed (environment.txt pins it), nbgrader's own
  ``ClearSolutions`` preprocessor gives the same sources, on the fixtures and on every lesson;
* the course: the committed ``exercises/`` is a fresh generation of ``notebooks/``, holds no
  solution, and every lesson has 2–4 exercises laid out as the exercise spec says (nbgrader
  metadata, unique grade ids, a check cell calling ``checks.lessonNN`` right after each);
* the learner's experience, executed in quick mode: in each learner notebook, every check
  cell stops with ``ExerciseNotDone`` naming its exercise, and for the cheap lessons
  (``RUN_THROUGH``) a run that carries on past errors meets only ``ExerciseNotDone`` errors, so
  every cell that needs an unfinished exercise says which one.
"""

from __future__ import annotations

import copy
import os
import re
import time
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

from dqn_lessons.editions import (
    CODE_STUB,
    TEXT_STUB,
    EditionError,
    clear_solutions,
    learner_notebook,
    write_learner_edition,
)

ROOT = Path(__file__).parent.parent
NOTEBOOKS = ROOT / "notebooks"
EXERCISES = ROOT / "exercises"
TEACHER = sorted(NOTEBOOKS.glob("*.ipynb"))
REGENERATE = "python -m dqn_lessons exercises --out exercises"
# Lessons cheap enough in quick mode to be executed whole, past the errors of the unfinished
# exercises (the others are executed up to their first exercise's check only).
# (Both are tabular: ≈ 40 s each on a heavily loaded 2-core machine; 07 trains five agents, ≈ 5 min.)
RUN_THROUGH = ("01_bellman_value_iteration.ipynb", "02_q_learning.ipynb")
CELL_TIMEOUT = (
    300  # as nbmake's; seconds per cell: quick-mode cells take seconds; a stalled kernel fails
)


def solution_metadata(grade_id):
    return {
        "nbgrader": {
            "grade": False,
            "grade_id": grade_id,
            "locked": False,
            "schema_version": 3,
            "solution": True,
            "task": False,
        }
    }


def check_metadata(grade_id):
    return {
        "nbgrader": {
            "grade": True,
            "grade_id": grade_id,
            "locked": True,
            "points": 1,
            "schema_version": 3,
            "solution": False,
            "task": False,
        }
    }


EXERCISE_SOURCE = '''\
@exercise("00.1", "clipped doubling")
def double(x, limit):
    """Return 2x, clipped to limit."""
    ### BEGIN SOLUTION
    y = 2 * x
    if y > limit:
        return limit
    return y
    ### END SOLUTION'''

EXERCISE_CLEARED = '''\
@exercise("00.1", "clipped doubling")
def double(x, limit):
    """Return 2x, clipped to limit."""
    # YOUR CODE HERE
    raise NotImplementedError()'''


def fixture_notebook(*cells):
    nb = new_notebook(cells=list(cells))
    nb.metadata["kernelspec"] = {
        "display_name": "Python 3",
        "language": "python",
        "name": "python3",
    }
    return nb


def save(nb, folder: Path, name="00_fixture.ipynb") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    nbformat.write(nb, path)
    return path


# --------------------------------------------------------------------------- the generator


def test_stub_is_nbgraders_and_takes_the_markers_indentation():
    assert CODE_STUB == "# YOUR CODE HERE\nraise NotImplementedError()"
    assert TEXT_STUB == "YOUR ANSWER HERE"
    assert clear_solutions(EXERCISE_SOURCE) == (EXERCISE_CLEARED, 1)
    nested = (
        "class A:\n"
        "    def f(self, x):\n"
        "        if x:\n"
        "            ### BEGIN SOLUTION\n"
        "            return 1\n"
        "            ### END SOLUTION  \n"
        "        return 0\n"
    )
    assert clear_solutions(nested) == (
        "class A:\n"
        "    def f(self, x):\n"
        "        if x:\n"
        "            # YOUR CODE HERE\n"
        "            raise NotImplementedError()\n"
        "        return 0\n",
        1,
    )
    # a tab-indented marker keeps its tab; a marker mentioned inside a line is no marker
    assert clear_solutions("def f():\n\t### BEGIN SOLUTION\n\tpass\n\t### END SOLUTION") == (
        "def f():\n\t# YOUR CODE HERE\n\traise NotImplementedError()",
        1,
    )
    # nbgrader 0.9 takes any line containing BEGIN/END SOLUTION for a marker: an error here
    for text in (
        "x = 1  # ### BEGIN SOLUTION is the marker",
        "Write it between `### BEGIN SOLUTION` and `### END SOLUTION`.",
        "    ## END SOLUTION",
    ):
        with pytest.raises(EditionError, match="line 1: .* but is not the marker line"):
            clear_solutions(text, "markdown")


def test_two_regions_in_one_cell():
    source = (
        "def f(x):\n"
        "    ### BEGIN SOLUTION\n"
        "    return x\n"
        "    ### END SOLUTION\n"
        "\n"
        "def g(x):\n"
        '    """doc"""\n'
        "    ### BEGIN SOLUTION\n"
        "    y = x\n"
        "    return y\n"
        "    ### END SOLUTION\n"
    )
    assert clear_solutions(source) == (
        "def f(x):\n"
        "    # YOUR CODE HERE\n"
        "    raise NotImplementedError()\n"
        "\n"
        "def g(x):\n"
        '    """doc"""\n'
        "    # YOUR CODE HERE\n"
        "    raise NotImplementedError()\n",
        2,
    )


@pytest.mark.parametrize(
    "source, line, says",
    [
        ("def f():\n    ### BEGIN SOLUTION\n    return 1\n", 2, "never closed"),
        ("def f():\n    return 1\n    ### END SOLUTION\n", 3, "without a '### BEGIN SOLUTION'"),
        ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION", 2, "cannot nest"),
    ],
    ids=["begin-without-end", "end-without-begin", "nested"],
)
def test_unbalanced_markers_name_notebook_cell_and_line(tmp_path, source, line, says):
    with pytest.raises(EditionError, match=f"line {line}: .*{re.escape(says)}"):
        clear_solutions(source)
    path = save(
        fixture_notebook(
            new_markdown_cell("# intro"),
            new_code_cell(source, metadata=solution_metadata("ex00_1")),
        ),
        tmp_path / "src",
    )
    with pytest.raises(EditionError) as raised:
        write_learner_edition(tmp_path / "out", tmp_path / "src", echo=None)
    message = str(raised.value)
    assert str(path) in message and "cell 1 (code" in message and f"line {line}" in message
    assert not (tmp_path / "out").exists(), "nothing is written from a bad edition"


def test_a_region_in_a_cell_without_solution_metadata_is_an_error(tmp_path):
    save(
        fixture_notebook(new_code_cell("import numpy"), new_code_cell(EXERCISE_SOURCE)),
        tmp_path / "src",
    )
    with pytest.raises(
        EditionError,
        match=r"00_fixture.ipynb, cell 1 .*"
        r"without nbgrader solution metadata",
    ):
        write_learner_edition(tmp_path / "out", tmp_path / "src", echo=None)


def test_only_solution_regions_change(tmp_path):
    intro = new_markdown_cell("## Exercise\n\n```python\nx = 1\n```\n<details>a</details>")
    setup = new_code_cell("import numpy as np\nx = np.zeros(3)", metadata={"tags": ["parameters"]})
    setup.outputs = [new_output("stream", name="stdout", text="hello\n")]
    setup.execution_count = 3
    exercise_cell = new_code_cell(EXERCISE_SOURCE, metadata=solution_metadata("ex00_1"))
    check = new_code_cell("double(1, 3)", metadata=check_metadata("check00_1"))
    answer = new_markdown_cell(
        "### BEGIN SOLUTION\nthe answer\n### END SOLUTION\nafter",
        metadata=solution_metadata("ex00_2"),
    )
    whole = new_code_cell("secret = 42", metadata=solution_metadata("ex00_3"))
    nb = fixture_notebook(intro, setup, exercise_cell, check, answer, whole)
    nb.metadata["celltoolbar"] = "Create Assignment"
    path = save(nb, tmp_path / "src")
    teacher = nbformat.read(path, as_version=4)

    learner = learner_notebook(path)
    assert (learner.regions, learner.solution_cells) == (2, 3)
    cells = learner.nb.cells
    assert [c.source for c in cells] == [
        intro.source,
        setup.source,
        EXERCISE_CLEARED,
        check.source,
        "YOUR ANSWER HERE\nafter",  # nbgrader's text stub for markdown
        CODE_STUB,  # a solution cell without region is replaced whole (nbgrader does so)
    ]
    assert cells[1].outputs == [] and cells[1].execution_count is None
    assert "celltoolbar" not in learner.nb.metadata
    for ours, theirs in zip(cells, teacher.cells, strict=True):
        assert ours.metadata == theirs.metadata and ours.id == theirs.id
    assert nbformat.read(path, as_version=4) == teacher, "the teacher's notebook is unchanged"


def test_a_notebook_without_exercises_is_copied_byte_for_byte(tmp_path):
    nb = fixture_notebook(
        new_markdown_cell("# Lesson\n\nText with $x$."),
        new_code_cell("%matplotlib inline\nimport os"),
    )
    path = save(nb, tmp_path / "src")
    ((target, regions, changed),) = write_learner_edition(
        tmp_path / "out", tmp_path / "src", echo=None
    )
    assert (regions, changed) == (0, True)
    assert target.read_bytes() == path.read_bytes()


def test_deterministic_atomic_and_quiet_when_unchanged(tmp_path, capsys):
    save(
        fixture_notebook(new_code_cell(EXERCISE_SOURCE, metadata=solution_metadata("ex00_1"))),
        tmp_path / "src",
        "01_a.ipynb",
    )
    save(fixture_notebook(new_markdown_cell("# b")), tmp_path / "src", "02_b.ipynb")
    first = write_learner_edition(tmp_path / "out", tmp_path / "src")
    assert [(p.name, n, c) for p, n, c in first] == [
        ("01_a.ipynb", 1, True),
        ("02_b.ipynb", 0, True),
    ]
    out = capsys.readouterr().out
    assert "wrote" in out and "01_a.ipynb (1 solution region(s) cleared)" in out
    data = {p: p.read_bytes() for p, _, _ in first}
    stamps = {p: p.stat().st_mtime_ns for p, _, _ in first}
    time.sleep(0.01)
    second = write_learner_edition(tmp_path / "out", tmp_path / "src")
    assert [c for _, _, c in second] == [False, False]
    assert "unchanged" in capsys.readouterr().out
    assert {p: p.read_bytes() for p in data} == data
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps, "unchanged files not rewritten"
    # a fresh folder gets the same bytes; no temporary file is left behind
    write_learner_edition(tmp_path / "again", tmp_path / "src", echo=None)
    assert {p.name: p.read_bytes() for p in (tmp_path / "again").iterdir()} == {
        p.name: b for p, b in data.items()
    }
    # an out-of-date file is replaced
    (tmp_path / "out" / "02_b.ipynb").write_text("{}")
    assert [
        c for _, _, c in write_learner_edition(tmp_path / "out", tmp_path / "src", echo=None)
    ] == [False, True]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["01_a.ipynb", "02_b.ipynb"]


def test_bad_folders(tmp_path):
    with pytest.raises(EditionError, match="is not a folder"):
        write_learner_edition(tmp_path / "out", tmp_path / "missing", echo=None)
    (tmp_path / "empty").mkdir()
    with pytest.raises(EditionError, match=r"no notebooks \(\*\.ipynb\) in"):
        write_learner_edition(tmp_path / "out", tmp_path / "empty", echo=None)
    save(fixture_notebook(new_markdown_cell("# a")), tmp_path / "src")
    with pytest.raises(EditionError, match="is the teacher's edition itself"):
        write_learner_edition(tmp_path / "src" / ".", tmp_path / "src", echo=None)
    (tmp_path / "src" / "99_broken.ipynb").write_text("not json")
    with pytest.raises(EditionError, match="99_broken.ipynb: not a readable notebook"):
        write_learner_edition(tmp_path / "out", tmp_path / "src", echo=None)


def test_a_stale_learner_notebook_is_reported(tmp_path, capsys):
    save(fixture_notebook(new_markdown_cell("# a")), tmp_path / "src")
    save(fixture_notebook(new_markdown_cell("# old")), tmp_path / "out", "00_old.ipynb")
    write_learner_edition(tmp_path / "out", tmp_path / "src")
    assert "does not: 00_old.ipynb" in capsys.readouterr().out


def test_command_line(tmp_path, capsys):
    from dqn_lessons.__main__ import main

    save(
        fixture_notebook(new_code_cell(EXERCISE_SOURCE, metadata=solution_metadata("ex00_1"))),
        tmp_path / "src",
    )
    assert main(["exercises", "--out", str(tmp_path / "out"), "--src", str(tmp_path / "src")]) == 0
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'out' / '00_fixture.ipynb'}" in out
    assert "1 notebooks" in out
    assert main(["exercises", "--out", str(tmp_path / "out"), "--src", str(tmp_path / "no")]) == 2
    assert "error: the teacher's edition" in capsys.readouterr().err


def nbgrader_clear_solutions():
    preprocessors = pytest.importorskip(
        "nbgrader.preprocessors",
        reason="nbgrader is not installed (environment.txt pins it: pip install -r environment.txt)",
    )
    return preprocessors.ClearSolutions()


def assert_same_as_nbgrader(path: Path):
    teacher = nbformat.read(path, as_version=4)
    theirs, _ = nbgrader_clear_solutions().preprocess(copy.deepcopy(teacher), {})
    ours = learner_notebook(path).nb
    assert [c.source for c in ours.cells] == [c.source for c in theirs.cells], path.name
    assert ours.metadata == theirs.metadata


def test_same_sources_as_nbgraders_clear_solutions_on_fixtures(tmp_path):
    nested = (
        "def f(x):\n    if x:\n        ### BEGIN SOLUTION\n        return 1\n"
        "        ### END SOLUTION\n    return 0\n"
    )
    nb = fixture_notebook(
        new_markdown_cell("# intro"),
        new_code_cell(EXERCISE_SOURCE, metadata=solution_metadata("ex00_1")),
        new_code_cell(
            nested + "\n\n" + nested.replace("f(", "g("), metadata=solution_metadata("ex00_2")
        ),
        new_markdown_cell(
            "### BEGIN SOLUTION\nx\n### END SOLUTION", metadata=solution_metadata("ex00_3")
        ),
        new_code_cell("whole = 1", metadata=solution_metadata("ex00_4")),
        new_code_cell("double(1, 2)", metadata=check_metadata("check00_1")),
    )
    nb.metadata["celltoolbar"] = "Create Assignment"
    assert_same_as_nbgrader(save(nb, tmp_path))


@pytest.mark.parametrize("path", TEACHER, ids=lambda p: p.stem)
def test_same_sources_as_nbgraders_clear_solutions_on_the_lessons(path):
    assert_same_as_nbgrader(path)


# --------------------------------------------------------------------------- the course


@pytest.fixture(scope="session")
def fresh_edition(tmp_path_factory) -> Path:
    """The learner's edition generated now from notebooks/ (independent of exercises/)."""
    out = tmp_path_factory.mktemp("exercises")
    write_learner_edition(out, NOTEBOOKS, echo=None)
    return out


def test_committed_learner_edition_is_up_to_date(fresh_edition):
    if not EXERCISES.is_dir():
        pytest.fail(
            f"LEARNER'S EDITION MISSING: exercises/ does not exist; generate it with "
            f"`{REGENERATE}` and commit it"
        )
    fresh = {p.name: p.read_bytes() for p in sorted(fresh_edition.glob("*.ipynb"))}
    committed = {p.name: p.read_bytes() for p in sorted(EXERCISES.glob("*.ipynb"))}
    assert sorted(committed) == sorted(fresh), (
        f"exercises/ holds other notebooks than notebooks/: regenerate with `{REGENERATE}` "
        "(and delete the stale ones)"
    )
    stale = [name for name in fresh if committed[name] != fresh[name]]
    assert not stale, f"exercises/ is out of date for {stale}: regenerate with `{REGENERATE}`"


def test_the_learner_edition_holds_no_solution(fresh_edition):
    folders = [fresh_edition] + ([EXERCISES] if EXERCISES.is_dir() else [])
    for folder in folders:
        for path in sorted(folder.glob("*.ipynb")):
            text = path.read_text()
            assert "### BEGIN SOLUTION" not in text and "### END SOLUTION" not in text, path


def cell_sources(path: Path) -> list[nbformat.NotebookNode]:
    return nbformat.read(path, as_version=4).cells


DECORATOR = re.compile(r'^@exercise\(\s*"(\d\d)\.(\d+)"\s*,\s*"([^"]+)"\s*\)\s*$', re.M)
FUNCTION = re.compile(r"^def\s+(\w+)\s*\(", re.M)


def exercises_of(cells) -> list[dict]:
    """The exercise cells: code cells with an @exercise decorator, a solution region or
    nbgrader's solution metadata (any of them: a cell that lacks one of the three is found)."""
    found = []
    for index, cell in enumerate(cells):
        if cell.cell_type != "code":
            continue
        solution = cell.metadata.get("nbgrader", {}).get("solution", False)
        decorator = DECORATOR.search(cell.source)
        if not (solution or decorator or "### BEGIN SOLUTION" in cell.source):
            continue
        function = FUNCTION.search(cell.source)
        found.append(
            {
                "index": index,
                "cell": cell,
                "number": f"{decorator[1]}.{decorator[2]}" if decorator else None,
                "lesson": decorator[1] if decorator else None,
                "k": int(decorator[2]) if decorator else None,
                "title": decorator[3] if decorator else None,
                "function": function[1] if function else None,
            }
        )
    return found


@pytest.mark.parametrize("path", TEACHER, ids=lambda p: p.stem)
def test_every_lesson_has_two_to_four_exercises_laid_out_as_the_spec_says(path):
    lesson = path.name[:2]
    cells = cell_sources(path)
    exercises = exercises_of(cells)
    assert 2 <= len(exercises) <= 4, f"{path.name}: {len(exercises)} exercises, want 2–4"
    grade_ids = [c.metadata["nbgrader"].get("grade_id") for c in cells if "nbgrader" in c.metadata]
    duplicates = sorted({g for g in grade_ids if grade_ids.count(g) > 1})
    assert not duplicates, f"{path.name}: grade_id used twice: {duplicates}"
    imports = "\n".join(c.source for c in cells if c.cell_type == "code")
    assert "from dqn_lessons import checks" in imports
    assert "from dqn_lessons.checks import exercise" in imports
    for k, ex in enumerate(exercises, start=1):
        where = f"{path.name} cell {ex['index']}"
        assert ex["number"] == f"{lesson}.{k}", (
            f'{where}: want @exercise("{lesson}.{k}", "<title>") (exercises numbered in order)'
        )
        assert ex["cell"].source.count("### BEGIN SOLUTION") >= 1, f"{where}: no solution region"
        assert ex["function"], f"{where}: the exercise cell defines no function"
        assert (
            ex["cell"].metadata.get("nbgrader") == solution_metadata(f"ex{lesson}_{k}")["nbgrader"]
        ), f"{where}: nbgrader metadata must be {solution_metadata(f'ex{lesson}_{k}')}"
        assert ex["index"] + 1 < len(cells), f"{where}: no check cell after the exercise"
        check = cells[ex["index"] + 1]
        call = rf"checks\.lesson{lesson}\.check_\w+\(\s*{ex['function']}\b"
        assert check.cell_type == "code" and re.search(call, check.source), (
            f"{where}: the next cell must call checks.lesson{lesson}.check_…({ex['function']})"
        )
        assert check.metadata.get("nbgrader") == check_metadata(f"check{lesson}_{k}")["nbgrader"], (
            f"{where}+1: nbgrader metadata must be {check_metadata(f'check{lesson}_{k}')}"
        )


@pytest.fixture(scope="module")
def kernel():
    """One python3 kernel, started in notebooks/, for all the executions of this module.

    Starting a kernel and importing torch, gymnasium and matplotlib costs seconds of CPU per
    notebook; here each notebook starts with :data:`RESET` instead (an empty namespace, the
    modules stay imported), which keeps the whole module within about a minute of CPU.
    """
    from jupyter_client.manager import AsyncKernelManager
    from nbclient.util import run_sync

    assert os.environ.get("DQN_LESSONS_QUICK") == "1", "quick mode (conftest.py) is inherited"
    manager = AsyncKernelManager(kernel_name="python3")
    run_sync(manager.start_kernel)(cwd=str(NOTEBOOKS))
    yield manager
    run_sync(manager.shutdown_kernel)(now=True)


# Before each notebook: close the figures, delete the names the notebooks before it made and
# forget the exercises they left unfinished (an earlier test ran every check on its stub).
# (Not `%reset -f`: it also deletes `__main__.__spec__`, which multiprocessing needs.)
RESET = """\
import matplotlib.pyplot as _plt
_plt.close("all")
try:
    _names_of_a_fresh_kernel
except NameError:
    _names_of_a_fresh_kernel = set(globals())
for _name in [n for n in globals() if n not in _names_of_a_fresh_kernel and n[0] != "_"]:
    del globals()[_name]
import dqn_lessons.checks as _checks
_checks._UNFINISHED.clear()  # what a fresh kernel knows: no exercise has stopped yet
"""


def execute(nb: nbformat.NotebookNode, kernel, allow_errors: bool) -> None:
    """Execute ``nb`` in place in ``kernel`` after emptying its namespace; with
    ``allow_errors=False`` it stops at the first error (kept in that cell's outputs)."""
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    client = NotebookClient(
        nb,
        km=kernel,
        timeout=CELL_TIMEOUT,
        startup_timeout=120,
        allow_errors=allow_errors,
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    # nbclient's Output-widget mimic can leave it waiting on an idle kernel at an `interact`
    # cell (jupyter/nbclient#312); the outputs of widgets are not looked at here.
    client.widget_registry = {}
    nb.cells.insert(0, new_code_cell(RESET))
    try:
        client.execute()
    except CellExecutionError:
        pass  # the error is in the cell's outputs
    except BaseException:  # a cell timed out, the test was stopped, ...: a fresh kernel for
        from nbclient.util import run_sync  # the next test, whatever this one left running

        run_sync(kernel.restart_kernel)(now=True)
        raise
    finally:
        reset = nb.cells.pop(0)
        if client.kc is not None:
            client.kc.stop_channels()
    assert not errors_in(nbformat.v4.new_notebook(cells=[reset])), reset.outputs


def errors_in(nb) -> list[tuple[int, dict]]:
    return [
        (i, o)
        for i, c in enumerate(nb.cells)
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.output_type == "error"
    ]


def message(output) -> str:
    return f"{output['ename']}: {output['evalue']}"


@pytest.mark.parametrize("path", TEACHER, ids=lambda p: p.stem)
def test_every_check_of_a_learner_notebook_says_its_exercise_is_not_done(
    path, fresh_edition, kernel
):
    """The import cell, the parameters cell, then each exercise cell and its check: every
    check stops with ExerciseNotDone naming its exercise. (The cells between are left out:
    lesson 08 runs a training grid before its first exercise; nbmake runs them all, and
    RUN_THROUGH runs whole learner notebooks.)"""
    nb = nbformat.read(fresh_edition / path.name, as_version=4)
    exercises = exercises_of(nb.cells)
    assert exercises, f"{path.name} has no exercise"
    code = [i for i, c in enumerate(nb.cells) if c.cell_type == "code"]
    tagged = [i for i in code if "parameters" in nb.cells[i].metadata.get("tags", [])]
    keep = sorted({code[0], *tagged[:1]} | {ex["index"] + d for ex in exercises for d in (0, 1)})
    checks = {keep.index(ex["index"] + 1): ex for ex in exercises}
    nb.cells = [nb.cells[i] for i in keep]
    start = time.perf_counter()
    execute(nb, kernel, allow_errors=True)
    seconds = time.perf_counter() - start
    errors = dict(errors_in(nb))
    for index, output in errors.items():
        assert index in checks, f"{path.name}: {message(output)} in {keep[index]} (not a check)"
    for index, ex in checks.items():
        output = errors.get(index)
        assert output is not None, (
            f"{path.name}: the check of exercise {ex['number']} passed on the cleared stub"
        )
        assert output["ename"] == "ExerciseNotDone", (
            f"{path.name}: the check of exercise {ex['number']}: want ExerciseNotDone, got "
            f"{message(output)}"
        )
        assert f"Exercise {ex['number']} ({ex['title']}) is not done yet" in output["evalue"]
    print(f"{path.name}: {len(checks)} checks say 'not done yet' ({seconds:.1f} s)")


@pytest.mark.parametrize("name", RUN_THROUGH)
def test_a_learner_notebook_run_through_meets_only_unfinished_exercises(
    name, fresh_edition, kernel
):
    nb = nbformat.read(fresh_edition / name, as_version=4)
    exercises = exercises_of(nb.cells)
    assert exercises, f"{name} has no exercise"
    start = time.perf_counter()
    execute(nb, kernel, allow_errors=True)
    seconds = time.perf_counter() - start
    errors = errors_in(nb)
    others = [f"cell {i}: {message(o)}" for i, o in errors if o["ename"] != "ExerciseNotDone"]
    assert not others, (
        f"{name}: with the exercises unfinished, cells fail with other errors than "
        "ExerciseNotDone (a later cell must fail by calling the learner's function, which "
        "names the exercise, not on a missing name):\n" + "\n".join(others)
    )
    checks = {ex["index"] + 1: ex for ex in exercises}
    for index, output in errors:
        named = re.match(r"Exercise (\d\d\.\d+) ", output["evalue"])
        assert named, f"{name} cell {index}: {message(output)}"
        earlier = [ex["number"] for ex in exercises if ex["index"] < index]
        assert named[1] in earlier, f"{name} cell {index} names a later exercise: {message(output)}"
    assert set(checks) <= {i for i, _ in errors}, f"{name}: a check passed on a cleared stub"
    print(
        f"{name}: ran through in {seconds:.1f} s; {len(errors)} cells stopped by "
        f"unfinished exercises"
    )
