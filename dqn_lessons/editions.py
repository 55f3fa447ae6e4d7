"""The two editions of the course: the teacher's (``notebooks/``) and the learner's (``exercises/``).

The teacher's edition holds the solutions of the exercises between nbgrader's markers::

    @exercise("02.1", "the TD update")
    def td_update(Q, s, a, r, s_next, terminated, alpha, gamma):
        \"\"\"...\"\"\"
        ### BEGIN SOLUTION
        ...
        ### END SOLUTION

The learner's edition is the same notebooks with every such region, markers included, replaced
by nbgrader's code stub at the marker's indentation::

        # YOUR CODE HERE
        raise NotImplementedError()

This is what nbgrader's ``ClearSolutions`` preprocessor does (``nbgrader generate_assignment``),
reproduced here so that the course needs no nbgrader to build its learner's edition:

* a line is a marker when it equals ``### BEGIN SOLUTION`` / ``### END SOLUTION`` once its
  surrounding whitespace is stripped; the stub takes the indentation of the BEGIN line;
  nbgrader 0.9 takes *any* line containing ``BEGIN SOLUTION`` / ``END SOLUTION`` for a
  marker, so such a line that is not exactly the marker is an error here (rephrase it);
* a markdown region is replaced by ``YOUR ANSWER HERE`` instead;
* a cell marked as a solution cell (``metadata.nbgrader.solution``) without any region is
  replaced whole by the stub;
* a region in a cell *not* marked as a solution cell is an error (nbgrader: "Solution region
  detected in a non-solution cell"), and so is a nested BEGIN or a BEGIN without END;
* the notebook's ``celltoolbar`` metadata (the teacher's cell toolbar) is dropped.

Stricter than nbgrader, which silently drops it, an END without a BEGIN is an error too. As
``nbgrader generate_assignment`` does with ``ClearOutput``, outputs and execution counts are
cleared. Everything else (cell ids, metadata, the other cells' sources) is kept as it is.

Run it as ``python -m dqn_lessons exercises --out exercises`` (``--src notebooks`` by default).

>>> print(clear_solutions("def f(x):\\n    ### BEGIN SOLUTION\\n    return 2 * x\\n    ### END SOLUTION")[0])
def f(x):
    # YOUR CODE HERE
    raise NotImplementedError()
"""

from __future__ import annotations

import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "BEGIN_SOLUTION",
    "END_SOLUTION",
    "CODE_STUB",
    "TEXT_STUB",
    "EditionError",
    "clear_solutions",
    "is_solution_cell",
    "learner_notebook",
    "write_learner_edition",
]

BEGIN_SOLUTION = "### BEGIN SOLUTION"
END_SOLUTION = "### END SOLUTION"
CODE_STUB = "# YOUR CODE HERE\nraise NotImplementedError()"  # nbgrader's ClearSolutions.code_stub
TEXT_STUB = "YOUR ANSWER HERE"  # nbgrader's ClearSolutions.text_stub


class EditionError(ValueError):
    """A teacher's notebook the learner's edition cannot be made from (the message says where)."""


def clear_solutions(source: str, cell_type: str = "code") -> tuple[str, int]:
    """Replace each solution region of one cell's source by the stub, as nbgrader does.

    Args:
        source: the cell's source (one string, lines separated by ``"\\n"``).
        cell_type: ``"code"`` (stub :data:`CODE_STUB`) or ``"markdown"`` (:data:`TEXT_STUB`).

    Returns:
        ``(new_source, regions)``: the source with every region from ``### BEGIN SOLUTION`` to
        ``### END SOLUTION`` (inclusive) replaced by the stub, indented like the BEGIN line, and
        the number of regions replaced.

    Raises:
        EditionError: a nested BEGIN, a BEGIN without END, an END without BEGIN or a line that
            mentions ``BEGIN SOLUTION`` / ``END SOLUTION`` without being the marker; the
            message gives the line number (1-based).
    """
    stub = (CODE_STUB if cell_type == "code" else TEXT_STUB).split("\n")
    kept: list[str] = []
    begun_at = 0  # line number of the open region's BEGIN, 0 when outside a region
    regions = 0
    for number, line in enumerate(source.split("\n"), start=1):
        marker = line.strip()
        for word, exact in (("BEGIN SOLUTION", BEGIN_SOLUTION), ("END SOLUTION", END_SOLUTION)):
            if word in line and marker != exact:  # nbgrader 0.9 would take it for a marker
                raise EditionError(
                    f"line {number}: {marker[:60]!r} mentions {word!r} but is not the marker "
                    f"line {exact!r}; nbgrader takes every line containing {word!r} for a "
                    "marker: write the marker alone on its line, or rephrase the text"
                )
        if marker == BEGIN_SOLUTION:
            if begun_at:
                raise EditionError(
                    f"line {number}: '{BEGIN_SOLUTION}' inside the region begun on line "
                    f"{begun_at} (regions cannot nest: close it with '{END_SOLUTION}' first)"
                )
            begun_at = number
            regions += 1
            indent = line[: line.find(BEGIN_SOLUTION)]
            kept.extend(indent + stub_line for stub_line in stub)
        elif marker == END_SOLUTION:
            if not begun_at:
                raise EditionError(
                    f"line {number}: '{END_SOLUTION}' without a '{BEGIN_SOLUTION}' before it"
                )
            begun_at = 0
        elif not begun_at:
            kept.append(line)
    if begun_at:
        raise EditionError(
            f"line {begun_at}: '{BEGIN_SOLUTION}' is never closed by '{END_SOLUTION}'"
        )
    return "\n".join(kept), regions


def is_solution_cell(cell) -> bool:
    """Whether nbgrader treats ``cell`` as a solution cell (``metadata.nbgrader.solution``)."""
    return bool(cell.get("metadata", {}).get("nbgrader", {}).get("solution", False))


def _describe_cell(index: int, cell) -> str:
    first = next((line.strip() for line in cell.source.split("\n") if line.strip()), "")
    first = first if len(first) <= 60 else first[:57] + "..."
    cell_id = f", id {cell['id']!r}" if "id" in cell else ""
    return f"cell {index} ({cell.cell_type}{cell_id}, starting {first!r})"


@dataclass(frozen=True)
class LearnerNotebook:
    """One notebook of the learner's edition: where from, how many regions were cleared."""

    source: Path
    nb: object  # nbformat.NotebookNode
    regions: int
    solution_cells: int


def learner_notebook(path: Path | str) -> LearnerNotebook:
    """Read a teacher's notebook and return its learner's version (the file is not changed).

    Raises:
        EditionError: naming the notebook and the cell, for a marker problem (see
            :func:`clear_solutions`) or a solution region in a cell without nbgrader's
            ``solution`` metadata.
    """
    import nbformat

    path = Path(path)
    try:
        nb = nbformat.read(path, as_version=4)
    except Exception as error:  # unreadable JSON, not a notebook, ...
        raise EditionError(f"{path}: not a readable notebook ({error})") from None
    nb.metadata.pop("celltoolbar", None)
    regions = solution_cells = 0
    for index, cell in enumerate(nb.cells):
        where = f"{path}, {_describe_cell(index, cell)}"
        try:
            source, found = clear_solutions(cell.source, cell.cell_type)
        except EditionError as error:
            raise EditionError(f"{where}: {error}") from None
        if found and not is_solution_cell(cell):
            raise EditionError(
                f"{where}: a solution region in a cell without nbgrader solution metadata; "
                'give the cell {"nbgrader": {..., "solution": true, "grade_id": ...}} '
                "(see spec: exercise cells) or remove the markers"
            )
        if is_solution_cell(cell):
            solution_cells += 1
            if not found:  # nbgrader replaces a solution cell without a region whole
                source = CODE_STUB if cell.cell_type == "code" else TEXT_STUB
        cell.source = source
        regions += found
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    return LearnerNotebook(path, nb, regions, solution_cells)


def notebook_text(nb) -> str:
    """The file content nbformat writes for ``nb`` (what :func:`nbformat.write` puts on disk)."""
    import nbformat

    text = nbformat.writes(nb, version=4)
    return text if text.endswith("\n") else text + "\n"


def _write_atomically(path: Path, text: str) -> None:
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as file:
            file.write(text)
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def teacher_notebooks(src: Path | str) -> list[Path]:
    """The notebooks of the teacher's edition in ``src`` (``*.ipynb``, sorted by name).

    Raises:
        EditionError: ``src`` is not a folder or holds no notebook.
    """
    src = Path(src)
    if not src.is_dir():
        raise EditionError(f"the teacher's edition {src} is not a folder (--src)")
    paths = sorted(p for p in src.glob("*.ipynb") if p.is_file())
    if not paths:
        raise EditionError(f"no notebooks (*.ipynb) in {src}")
    return paths


def write_learner_edition(
    out: Path | str, src: Path | str = "notebooks", echo=print
) -> list[tuple[Path, int, bool]]:
    """Write the learner's edition of every notebook in ``src`` into ``out``.

    Every notebook is converted before anything is written, so a bad notebook leaves ``out``
    as it was. A file whose content would not change is left untouched; the others are
    replaced atomically. Same input, same bytes.

    Args:
        out: the learner's edition's folder (created if missing); must not be ``src``.
        src: the teacher's edition's folder.
        echo: called with one line per notebook (``print`` by default; None for silence).

    Returns:
        ``(path written, regions cleared, changed)`` per notebook.

    Raises:
        EditionError: see :func:`teacher_notebooks` and :func:`learner_notebook`, or ``out``
            is ``src``.
    """
    src, out = Path(src), Path(out)
    paths = teacher_notebooks(src)
    if out.resolve() == src.resolve():
        raise EditionError(f"--out {out} is the teacher's edition itself: choose another folder")
    editions = [learner_notebook(path) for path in paths]
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for edition in editions:
        target = out / edition.source.name
        text = notebook_text(edition.nb)
        changed = not target.is_file() or target.read_text(encoding="utf-8") != text
        if changed:
            _write_atomically(target, text)
        written.append((target, edition.regions, changed))
        if echo is not None:
            state = "wrote" if changed else "unchanged"
            echo(f"{state} {target} ({edition.regions} solution region(s) cleared)")
    stale = sorted(p.name for p in out.glob("*.ipynb") if not (src / p.name).is_file())
    if stale and echo is not None:
        echo(f"note: {out} holds notebooks that {src} does not: {', '.join(stale)} (delete them?)")
    return written


def exercises_command(args) -> int:
    """``python -m dqn_lessons exercises``: ``args.out``, ``args.src``; exit status."""
    try:
        written = write_learner_edition(args.out, args.src)
    except EditionError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    changed = sum(c for _, _, c in written)
    print(f"learner's edition: {len(written)} notebooks in {args.out} ({changed} changed)")
    return 0
