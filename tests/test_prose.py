"""Every run-dependent value in a lesson's prose is held by its run (tests/prose/harness.py).

Per lesson with a registry ``tests/prose/lessonNN.py`` (the others are skipped, by name):

* ``test_quoted_values``: each ``<span data-quote="KEY">TEXT</span>`` of the lesson's markdown
  holds the value its QUOTES function computes from ``site/executed/`` or ``results/``;
* ``test_quote_keys``: the spans' keys and the registry's keys are the same set;
* ``test_unmarked_numbers``: every number outside a span (and outside maths, code, tags, URLs and
  references) is a CONSTANT of the lesson, with its reason, and no CONSTANT is stale;
* ``test_display_maths_stands_alone`` (lessons in DISPLAY_MATHS_CHECKED): a ``$$`` block is its
  own paragraph (inside a paragraph it garbles the site).

The exemptions of the number scan are tested on their own (``test_exemptions``).
"""

from __future__ import annotations

import importlib
import importlib.util
import re

import pytest
from prose import harness
from prose.harness import ROOT, Sources, markdown_cells, spans, unmarked_numbers

LESSONS = sorted(p.name[:2] for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
# Lessons whose display maths was checked to stand in its own paragraphs (others: add yours).
DISPLAY_MATHS_CHECKED = {"05", "06", "07", "08", "09", "10", "11"}


@pytest.fixture(scope="module")
def sources():
    return Sources()


def registry(lesson: str):
    """The module ``tests/prose/lessonNN.py``, or a skip naming the lesson."""
    name = f"prose.lesson{lesson}"
    if importlib.util.find_spec(name) is None:
        pytest.skip(f"lesson {lesson}: no registry tests/prose/lesson{lesson}.py yet (issue 23)")
    module = importlib.import_module(name)
    assert isinstance(getattr(module, "QUOTES", None), dict), f"{name}: QUOTES must be a dict"
    assert isinstance(getattr(module, "CONSTANTS", None), dict), f"{name}: CONSTANTS must be a dict"
    return module


def lesson_spans(lesson: str) -> list[tuple[int, str, str]]:
    """``[(cell index, KEY, TEXT), ...]`` of the lesson's markdown."""
    found = []
    for index, source in markdown_cells(lesson):
        try:
            found += [(index, key, text) for key, text in spans(source)]
        except AssertionError as error:
            raise AssertionError(f"lesson {lesson}, cell {index}: {error}") from None
    return found


@pytest.mark.parametrize("lesson", LESSONS)
def test_quoted_values(lesson, sources):
    quotes = registry(lesson).QUOTES
    computed, wrong = {}, []
    for index, key, written in lesson_spans(lesson):
        if key not in quotes:
            continue  # test_quote_keys reports it
        if key not in computed:
            value = quotes[key](sources)
            assert isinstance(value, str), f"lesson {lesson}: QUOTES[{key!r}] returned {value!r}"
            computed[key] = " ".join(value.split())
        if written != computed[key]:
            wrong.append(
                f"lesson {lesson}, cell {index}, {key}: written {written!r}, "
                f"computed {computed[key]!r}"
            )
    assert not wrong, "prose and run disagree:\n" + "\n".join(wrong)


@pytest.mark.parametrize("lesson", LESSONS)
def test_quote_keys(lesson):
    quotes = registry(lesson).QUOTES
    used = lesson_spans(lesson)
    problems = [
        f"lesson {lesson}, cell {index}: key {key!r} is not of the form '{lesson}.name'"
        for index, key, _ in used
        if not (harness.KEY.match(key) and key.startswith(f"{lesson}."))
    ]
    problems += [
        f"lesson {lesson}, cell {index}: key {key!r} is not in tests/prose/lesson{lesson}.py"
        for index, key, _ in used
        if key not in quotes
    ]
    used_keys = {key for _, key, _ in used}
    problems += [
        f"lesson {lesson}: QUOTES[{key!r}] is used by no span of the lesson"
        for key in quotes
        if key not in used_keys
    ]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("lesson", LESSONS)
def test_unmarked_numbers(lesson):
    constants = registry(lesson).CONSTANTS
    seen, unheld = set(), []
    for index, source in markdown_cells(lesson):
        for number, sentence in unmarked_numbers(source):
            seen.add(number)
            if number not in constants:
                unheld.append(f"lesson {lesson}, cell {index}: {number!r} in: {sentence}")
    stale = sorted(set(constants) - seen)
    message = []
    if unheld:
        message.append(
            "numbers neither quoted (a data-quote span) nor listed in "
            f"tests/prose/lesson{lesson}.py CONSTANTS:\n" + "\n".join(unheld)
        )
    if stale:
        message.append(f"lesson {lesson}: CONSTANTS no longer written unmarked: {stale}")
    assert not message, "\n".join(message)


@pytest.mark.parametrize("lesson", sorted(DISPLAY_MATHS_CHECKED))
def test_display_maths_stands_alone(lesson):
    inside = []
    for index, source in markdown_cells(lesson):
        lines = source.splitlines()
        for match in re.finditer(r"\$\$.*?\$\$", source, re.DOTALL):
            first = source.count("\n", 0, match.start())
            last = source.count("\n", 0, match.end())
            before = lines[first][: match.start() - (source.rfind("\n", 0, match.start()) + 1)]
            after_line = source.find("\n", match.end())
            after = source[match.end() : after_line if after_line >= 0 else len(source)]
            alone = not before.strip() and not after.strip(" \t.,;")
            blank_before = first == 0 or not lines[first - 1].strip()
            blank_after = last + 1 >= len(lines) or not lines[last + 1].strip()
            if not (alone and blank_before and blank_after):
                inside.append(f"lesson {lesson}, cell {index}, line {first + 1}: {lines[first]}")
    assert not inside, "display maths inside a paragraph (blank lines around it):\n" + "\n".join(
        inside
    )


@pytest.mark.parametrize(
    ("text", "numbers"),
    [
        ("most of its 2000 stored transitions", ["2000"]),
        ("about 39,000 learning steps, 0.37 of 64", ["39,000", "0.37", "64"]),
        ('<span data-quote="05.refills">1.0 of 64</span> draws', []),
        ("a bound $B = 64$ and $$\ne_k = 16\n$$ here", []),
        ("code `k = 8` and\n```python\nx = 3\n```\n", []),
        ("[the run](results/paper/seed-3.json) and https://x.org/a1 <a href='7'>", []),
        ("Lesson 03, lessons 05–07, exercise 05.1, check 06.2, Fig. 9, Figs. 7/8", []),
        ("Table 1, §III-D, §6.7, section 4, Eq. (3), Try this 2, in 2013", []),
        ("Lin (1992), Sutton & Barto 2018, Mnih et al. 2015; it holds 1998", ["1998"]),
        ("1. describe\n## 6. Training\n   2. next", []),
        ("seed 7 of 2000 (not a year), cart-v1 and x_2", ["7", "2000"]),
        ("−614.9 over 10–12 %", ["614.9", "10", "12"]),
    ],
)
def test_exemptions(text, numbers):
    assert [number for number, _ in unmarked_numbers(text)] == numbers


def test_a_malformed_span_fails():
    with pytest.raises(AssertionError, match="malformed"):
        spans('<span data-quote="05.x">a <b>bold</b> value</span>')
    assert spans('<span data-quote="05.x">1.0\n  of 64</span>') == [("05.x", "1.0 of 64")]


def test_find_names_what_is_missing(sources):
    lesson = LESSONS[0]
    with pytest.raises(AssertionError, match=f"lesson {lesson}: .*matches nothing"):
        sources.find(lesson, r"(no such output \d{9})")


def test_cells_by_index_or_id(sources):
    # a lesson new since the last full-budget execution has no executed copy yet (lesson 11, split
    # off lesson 10 in issue 23, until `python -m dqn_lessons site` re-executes the lessons)
    executed = [n for n in LESSONS if list((ROOT / "site" / "executed").glob(f"{n}_*.ipynb"))]
    by_id = [n for n in executed if any(c.get("id") for c in sources.executed(n).cells)]
    no_id = [n for n in executed if n not in by_id]
    for lesson in by_id[:1]:
        cell = sources.executed(lesson).cells[1]
        assert sources.cell(lesson, cell.id) is sources.cell(lesson, 1)
    for lesson in no_id[:1]:
        with pytest.raises(AssertionError, match="no ids: pass the index"):
            sources.cell(lesson, "abc")
    with pytest.raises(AssertionError, match="no cell 9999"):
        sources.cell(LESSONS[0], 9999)
