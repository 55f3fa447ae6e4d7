"""Prose held against the run: the quoted values of the lessons' markdown (tests/test_prose.py).

A learner trusts every sentence, so a number or an ordering quoted in a lesson's markdown must be
printed by a cell of the committed full-budget execution (``site/executed/NN_*.ipynb``) or
recomputed from the shipped results (``results/``), or be a statement true of every run. This
module is the mechanism; ``tests/test_prose.py`` applies it to every lesson.

**1. Mark a run-dependent value in the markdown** (notebooks/NN_*.ipynb, the teacher's edition)::

    cell 10 prints <span data-quote="05.empty_bins_velocity">1 empty</span> bin for the ...

``KEY`` is the lesson's two digits, a dot and a name (``[a-z0-9_]+``); ``TEXT`` is exactly what a
reader sees (JupyterLab and the site render the span as plain text). Runs of white space in TEXT
count as one space, so a span may wrap across lines; TEXT holds no ``<``. One KEY may be used by
several spans of its lesson (all must hold its value).

**2. Register it** in ``tests/prose/lessonNN.py``::

    from prose.harness import Sources

    QUOTES = {
        # KEY -> the exact TEXT, computed from the executed copy or the shipped JSON
        "05.empty_bins_velocity": lambda s: s.find(
            "05", r"pole angular velocity\\s+equal-width:\\s+(\\d+ empty)", cell_id=10
        ),
    }
    CONSTANTS = {
        # a number as written in the lesson's markdown, outside spans -> why it may stand unmarked
        "16": "bins per feature: BINS in the config cell (the paper's 64 / 4)",
        "2000": "memory capacity, a setting of the paper (Table 1)",
    }

A QUOTES function takes a :class:`Sources` and returns a ``str``; it should format the value the
way the cell printed it (or the way the prose writes it), so that a changed run changes TEXT.
:class:`Sources` gives ``executed(lesson)`` (the nbformat notebook), ``cell(lesson, cell_id)``,
``outputs(lesson, cell_id)`` (the text a cell showed), ``find(lesson, regex, cell_id=None)``
(group 1 of the first match, or an AssertionError naming what is missing), ``manifest(lesson)``
(``site/executed/NN_*.json``: seconds, commit) and ``results(folder)`` (``load_results`` of
``results/<folder>``, cached). A value the prose derives (a ratio, an ordering, a count) is
computed from those inside the QUOTES function; a claim of an ordering can be held by an
``assert`` there, or by a span whose TEXT is the ordering itself ("pole angular velocity (0.438)
and cart position (0.412)"). A span may also hold words ("does not raise") computed by the test.
A value that is pure arithmetic on fixed inputs (a softmax of the lesson's by-hand distances, a
seeded sample) may be recomputed with the package itself, when that takes well under a second.

**3. What the test checks** (``tests/test_prose.py``, per lesson; a lesson without a
``lessonNN.py`` is reported as skipped, naming the lesson):

* every span's TEXT equals ``QUOTES[KEY](sources)`` (the message names lesson, cell, key,
  written and computed);
* every span's KEY is in QUOTES, every QUOTES key is used in the lesson, and every KEY starts
  with the lesson's number; a ``data-quote`` that is not a well-formed span fails;
* every number of the markdown outside a span is a key of CONSTANTS (the message names lesson,
  cell, number and its sentence), and every CONSTANTS key still occurs unmarked in the lesson.

**Numbers.** A number is a run of digits with inner ``.`` or ``,`` groups (``40,000``, ``0.37``,
``05``), not preceded by a letter, digit, ``_`` or ``.``; the sign is not part of it. Not
counted (:func:`unmarked_numbers`; each exemption is tested in tests/test_prose.py):

* maths (``$…$``, ``$$…$$``), code (inline backticks, fenced blocks), HTML tags with their
  attributes (``<span data-quote=…>``, ``<details>``), link targets ``](…)`` and bare URLs;
* references that are not quantities: ``lesson(s) NN``, ``exercise NN.N``, ``check NN.N``,
  ``Fig. N`` / ``Figure N`` / ``Figs. N–M``, ``Table N``, ``§…`` and ``section N``,
  ``Eq. N`` / ``equation (N)``, ``Try this N``, years in a citation (1950–1999 and 2010–2029
  after ``(``, ``in ``, ``et al. `` or a capitalised word: ``Lin (1992)``, ``Barto 2018``; not
  ``holds 1998``, and never 2000–2009: 2000 is the paper's memory size), and markers of numbered
  lists and headings (``1. ``, ``## 6. Training``) at the start of a line.

Numbers spelled out in words ("two orders of magnitude") are not seen by the test: the audit
covers them by reading.

**Cells.** ``cell_id`` is a ``str`` matched against the cells' ``id`` fields (lessons 03 and
08–10 are nbformat 4.5 and have them; ``nbstripout --keep-id`` keeps them, so a cell of
``notebooks/`` and of ``site/executed/`` share it), or an ``int``, the cell's 0-based **index**
in ``site/executed/NN_*.ipynb`` (lessons 01, 02 and 04–07 are nbformat 4.4, without ids; the
index is the same in ``notebooks/`` while the two hold the same cells). Messages name a markdown
cell by its index in ``notebooks/``, and its id when it has one. Prefer ``find`` without a cell when the pattern is unique in the lesson. To see the
indices, sources and outputs of a lesson::

    python tests/prose/harness.py 05
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parents[2]
EXECUTED = ROOT / "site" / "executed"
NOTEBOOKS = ROOT / "notebooks"

KEY = re.compile(r"^(\d\d)\.[a-z0-9_]+$")
SPAN = re.compile(r'<span data-quote="([^"<>]*)">([^<]*)</span>')


def lesson_number(lesson: int | str) -> str:
    """``5``, ``"5"`` or ``"05"`` -> ``"05"``."""
    return f"{int(lesson):02d}"


def _one(folder: Path, lesson: int | str) -> Path:
    number = lesson_number(lesson)
    paths = sorted(folder.glob(f"{number}_*.ipynb"))
    if len(paths) != 1:
        raise AssertionError(
            f"lesson {number}: expected one {folder}/{number}_*.ipynb, got {paths}"
        )
    return paths[0]


def output_text(cell) -> str:
    """The text a code cell showed: its stream outputs and ``text/plain`` results, in order.

    Rich outputs (images, HTML, widgets) give their ``text/plain`` only when they have no image.
    """
    parts = []
    for output in cell.get("outputs", []):
        if output.get("output_type") == "stream":
            parts.append(output.get("text", ""))
        elif "data" in output and "image/png" not in output["data"]:
            parts.append(output["data"].get("text/plain", "") + "\n")
    return "".join(parts)


@dataclass
class Sources:
    """What a quoted value may be computed from: the executed lessons and the shipped results."""

    root: Path = ROOT

    def __post_init__(self):
        self._notebooks = {}
        self._results = {}

    def executed(self, lesson: int | str):
        """The committed full-budget execution ``site/executed/NN_*.ipynb`` (an nbformat node)."""
        number = lesson_number(lesson)
        if number not in self._notebooks:
            path = _one(self.root / "site" / "executed", number)
            self._notebooks[number] = nbformat.read(path, as_version=4)
        return self._notebooks[number]

    def cell(self, lesson: int | str, cell_id: int | str):
        """One cell of the executed lesson: by 0-based index (int) or by its ``id`` (str)."""
        cells = self.executed(lesson).cells
        if isinstance(cell_id, int):
            if not 0 <= cell_id < len(cells):
                raise AssertionError(
                    f"lesson {lesson_number(lesson)}: no cell {cell_id} (it has {len(cells)})"
                )
            return cells[cell_id]
        for cell in cells:
            if cell.get("id") == cell_id:
                return cell
        hint = (
            " (this lesson's cells have no ids: pass the index as an int)"
            if not any(c.get("id") for c in cells)
            else ""
        )
        raise AssertionError(f"lesson {lesson_number(lesson)}: no cell with id {cell_id!r}{hint}")

    def outputs(self, lesson: int | str, cell_id: int | str) -> str:
        """The text of that cell's stream and ``text/plain`` outputs in the executed copy."""
        return output_text(self.cell(lesson, cell_id))

    def find(self, lesson: int | str, regex: str, cell_id: int | str | None = None) -> str:
        """Group 1 of the first match of ``regex`` in the executed outputs (``re.MULTILINE``).

        Searches the one cell ``cell_id``, or every code cell in order when it is None.

        Raises:
            AssertionError: naming the lesson, the cell and the pattern, when nothing matches.
        """
        pattern = re.compile(regex, re.MULTILINE)
        if pattern.groups < 1:
            raise AssertionError(f"find({regex!r}): the pattern needs a group (the value)")
        if cell_id is None:
            texts = [output_text(c) for c in self.executed(lesson).cells if c.cell_type == "code"]
        else:
            texts = [self.outputs(lesson, cell_id)]
        for text in texts:
            match = pattern.search(text)
            if match:
                return match.group(1)
        where = "any cell" if cell_id is None else f"cell {cell_id}"
        raise AssertionError(
            f"lesson {lesson_number(lesson)}: {regex!r} matches nothing in the outputs of "
            f"{where} of {_one(self.root / 'site' / 'executed', lesson).relative_to(self.root)}"
        )

    def manifest(self, lesson: int | str) -> dict:
        """The executed lesson's manifest ``site/executed/NN_*.json`` (command, commit, seconds)."""
        import json

        path = _one(self.root / "site" / "executed", lesson).with_suffix(".json")
        return json.loads(path.read_text())

    def results(self, folder: str):
        """``load_results(ROOT / "results" / folder)``, loaded once (e.g. ``"paper"``)."""
        if folder not in self._results:
            from dqn_lessons.experiments import load_results

            self._results[folder] = load_results(self.root / "results" / folder)
        return self._results[folder]

    def first_seeds(self, folder: str, below: int = 10):
        """``results(folder)`` with seeds ``0 .. below − 1`` of each config only: the seeds
        lessons 03–07 quote ("seeds 0–9 of lesson 08's shipped results"), which the seeds a
        later grid adds do not change."""
        from dqn_lessons.experiments import Results

        return Results(
            {
                name: [run for run in runs if run.seed < below]
                for name, runs in self.results(folder).items()
            }
        )


# ----------------------------------------------------------------------------------------------
# The markdown: spans and unmarked numbers


def markdown_cells(lesson: int | str, root: Path = ROOT) -> list[tuple[str, str]]:
    """``[(cell, source), ...]`` of the markdown cells of ``notebooks/NN_*.ipynb``.

    ``cell`` names the cell for a message: its index, and its id when it has one (``"12 (id
    5353c948)"``).
    """
    nb = nbformat.read(_one(root / "notebooks", lesson), as_version=4)
    return [
        (f"{i} (id {c.id})" if c.get("id") else str(i), c.source)
        for i, c in enumerate(nb.cells)
        if c.cell_type == "markdown"
    ]


def spans(text: str) -> list[tuple[str, str]]:
    """``[(KEY, TEXT), ...]`` of the quote spans in ``text``, TEXT with white space collapsed.

    Raises:
        AssertionError: when ``data-quote`` occurs outside a well-formed span.
    """
    found = [(key, " ".join(body.split())) for key, body in SPAN.findall(text)]
    if text.count("data-quote") != len(found):
        bad = [line for line in text.splitlines() if "data-quote" in line]
        raise AssertionError(
            f'a malformed quote span (write <span data-quote="NN.name">TEXT</span>, TEXT '
            f"without '<'): {bad}"
        )
    return found


# Removed before numbers are counted (replaced by a space, so no two tokens merge).
_NOT_PROSE = [
    re.compile(r"^```.*?^```", re.DOTALL | re.MULTILINE),  # fenced code
    re.compile(r"`[^`]*`"),  # inline code
    re.compile(r"\$\$.*?\$\$", re.DOTALL),  # display maths
    re.compile(r"\$[^$]+\$"),  # inline maths
    re.compile(r"\]\([^)]*\)"),  # link targets
    re.compile(r"https?://\S+"),  # bare URLs
    re.compile(r"</?[A-Za-z][^>]*>"),  # HTML tags with their attributes
]
_NUMBER = r"\d+(?:[.,]\d+)*"
_RANGE = rf"{_NUMBER}(?:\s*(?:[–/-]|and|or|,)\s*{_NUMBER})*"
# References that are not quantities (the whole reference is removed).
REFERENCES = [
    re.compile(rf"\blessons?\s+{_RANGE}", re.IGNORECASE),
    re.compile(rf"\b(?:exercises?|checks?)\s+{_RANGE}", re.IGNORECASE),
    re.compile(rf"\b(?:figs?\.|figures?|tables?)\s*{_RANGE}", re.IGNORECASE),
    re.compile(r"§\s*[\w.\-–]+"),
    re.compile(rf"\bsections?\s+{_RANGE}", re.IGNORECASE),
    re.compile(rf"\b(?:eqs?\.|equations?)\s*\(?{_NUMBER}\)?", re.IGNORECASE),
    re.compile(rf"\btry this\s+{_RANGE}", re.IGNORECASE),
    # years 1950–1999 and 2010–2029 after "(", "in ", "et al. " or a capitalised word ("Lin 1992")
    re.compile(
        r"(?:\(|\bin\s+|\bet al\.,?\s+|\b[A-Z][\w.&]*,?\s+)(?:19[5-9]\d|20[12]\d)(?![\w.,]\d)"
    ),
    re.compile(r"^[ \t]*(?:#+[ \t]*)?\d+[.)][ \t]", re.MULTILINE),  # list / heading markers
]
NUMBER = re.compile(rf"(?<![\w.]){_NUMBER}")


def _blank(match: re.Match) -> str:
    return re.sub(r"[^\n]", " ", match.group(0))  # same length, same lines: offsets hold


def prose(text: str) -> str:
    """``text`` with quote spans, maths, code, tags, link targets, URLs and references blanked.

    Each removed piece becomes as many spaces (its newlines kept), so offsets into the result
    are offsets into ``text``.
    """
    text = SPAN.sub(_blank, text)
    for pattern in _NOT_PROSE + REFERENCES:
        text = pattern.sub(_blank, text)
    return text


_SENTENCE_END = re.compile(r"(?<!Fig)(?<!Figs)(?<!e\.g)(?<!i\.e)(?<!Eq)\.\s+(?=[A-Z*(])|\n\s*\n")


def _sentence(text: str, start: int, end: int) -> str:
    """The sentence of ``text`` around ``text[start:end]``, white space collapsed."""
    ends = [m.end() for m in _SENTENCE_END.finditer(text)]
    left = max([e for e in ends if e <= start], default=0)
    right = min([e for e in ends if e >= end], default=len(text))
    return " ".join(text[left:right].split())


def unmarked_numbers(text: str) -> list[tuple[str, str]]:
    """``[(number, its sentence), ...]`` for every number of ``text`` that is not exempt.

    >>> unmarked_numbers("Lesson 03 showed 2000 transitions in $B = 64$ and `k=8`.")
    [('2000', 'Lesson 03 showed 2000 transitions in $B = 64$ and `k=8`.')]
    >>> unmarked_numbers('<span data-quote="05.x">1 empty</span> of Fig. 9 (§III-D)')
    []
    """
    cleaned = prose(text)
    return [(m.group(0), _sentence(text, m.start(), m.end())) for m in NUMBER.finditer(cleaned)]


def main(argv: list[str]) -> None:
    """Print every cell of an executed lesson: index, type, source and the text it showed."""
    for lesson in argv or ["05"]:
        nb = Sources().executed(lesson)
        for index, cell in enumerate(nb.cells):
            print(f"===== [{index}] {cell.cell_type}")
            print(cell.source)
            if cell.cell_type == "code" and output_text(cell):
                print("----- outputs:")
                print(output_text(cell))


if __name__ == "__main__":
    main(sys.argv[1:])
