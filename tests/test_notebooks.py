"""Static checks of the lesson notebooks (nbmake executes them; conftest.py checks figures)."""

import json
import pathlib
import re

import pytest

NOTEBOOKS = sorted((pathlib.Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))


def load(path):
    return json.loads(path.read_text())


def source(cell):
    return "".join(cell["source"])


def test_lessons_are_numbered_in_order():
    numbers = [int(p.name[:2]) for p in NOTEBOOKS]
    assert numbers == list(range(1, len(numbers) + 1)), [p.name for p in NOTEBOOKS]
    assert len(NOTEBOOKS) >= 3


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_conventions(path):
    nb = load(path)
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    cells = nb["cells"]
    code = [c for c in cells if c["cell_type"] == "code"]
    assert all(not c.get("outputs") and c.get("execution_count") is None for c in code), (
        "committed with outputs: run nbstripout"
    )
    tagged = [c for c in code if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1, "exactly one config cell tagged 'parameters'"
    assert 'os.environ.get("DQN_LESSONS_QUICK") == "1"' in source(tagged[0])
    assert "%matplotlib inline" in source(code[0])
    text = "\n".join(source(c) for c in cells if c["cell_type"] == "markdown")
    assert re.search(r"^#+ .*Try this", text, re.M | re.I), "a 'Try this' section at the end"
    assert re.search(r"^#+ .*Summary", text, re.M | re.I), "a Summary section"
    assert "$" in text, "equations in LaTeX"
    all_code = "\n".join(source(c) for c in code)
    assert "sys.path" not in all_code
    assert "from dqn_lessons" in all_code or "import dqn_lessons" in all_code


HEADING = re.compile(r"^(#+)\s+(.*)$")
ITEM = re.compile(r"^(\d+[.)]|[-*+])\s+")


def try_this_items(cells) -> list[dict]:
    """The items of the "Try this" section: its top-level list items, each with the text up to
    the next item (a code cell inside the section belongs to the item before it). The section
    runs from its heading to the next heading of the same or a higher level."""
    items, level = [], None
    for cell in cells:
        if level is None and cell["cell_type"] != "markdown":
            continue
        if cell["cell_type"] == "code":
            if items:
                items[-1]["code"] += source(cell) + "\n"
            continue
        for line in source(cell).split("\n"):
            heading = HEADING.match(line)
            if heading and level is None and re.search(r"Try this", heading[2], re.I):
                level = len(heading[1])
                continue
            if level is None:
                continue
            if heading and len(heading[1]) <= level:
                return items
            if ITEM.match(line):
                items.append({"text": line + "\n", "code": ""})
            elif items:
                items[-1]["text"] += line + "\n"
    return items


def answered(item) -> bool:
    text = item["text"]
    details = "<details>" in text and "<summary>" in text and "</details>" in text
    return details or "checks." in item["code"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_try_this_item_has_an_answer(path):
    items = try_this_items(load(path)["cells"])
    assert items, f"{path.name}: the 'Try this' section has no list items"
    missing = [item["text"].splitlines()[0][:75] for item in items if not answered(item)]
    assert not missing, (
        f"{path.name}: 'Try this' items without an answer (give each a "
        "`<details><summary>Answer</summary>…</details>` block, or a check cell):\n  "
        + "\n  ".join(missing)
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_the_title_follows_the_lesson_pattern(path):
    first = source(load(path)["cells"][0]).splitlines()[0]
    assert re.fullmatch(rf"# Lesson {path.name[:2]} — \S.*", first), (
        f"{path.name}: the first line is {first!r}; want '# Lesson {path.name[:2]} — title'"
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_try_this_answers_sit_inside_their_list_items(path):
    # an answer at column 0 after a numbered item ends the list: the site and JupyterLab then
    # show the toggle outside the item, and the next item restarts the numbering
    text = "\n".join(source(c) for c in load(path)["cells"] if c["cell_type"] == "markdown")
    section = re.split(r"^#+ .*Try this.*$", text, flags=re.M | re.I)[-1]
    outside = [
        line for line in section.splitlines() if line.startswith(("<details>", "</details>"))
    ]
    assert not outside, (
        f"{path.name}: 'Try this' answers at column 0 (indent them under their item): {outside}"
    )


EXERCISE_HEADING = re.compile(r"^#+\s+Exercise\b.*$", re.M)
EXERCISE_DECORATOR = re.compile(r'^@exercise\(\s*"([^"]*)"', re.M)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_exercise_headings_match_the_decorators(path):
    lesson = path.name[:2]
    headings, decorators = [], []  # (cell index, number)
    for index, cell in enumerate(load(path)["cells"]):
        text = source(cell)
        if cell["cell_type"] == "markdown":
            for heading in EXERCISE_HEADING.findall(text):
                found = re.match(rf"^### Exercise ({lesson}\.\d+)( — \S.*)?$", heading)
                assert found and found[2], (
                    f"{path.name} cell {index}: {heading!r}: want '### Exercise {lesson}.k — title'"
                )
                headings.append((index, found[1]))
        elif cell["cell_type"] == "code":
            decorators += [(index, number) for number in EXERCISE_DECORATOR.findall(text)]
    assert [n for _, n in headings] == [n for _, n in decorators], (
        f"{path.name}: exercise headings {[n for _, n in headings]} and @exercise decorators "
        f"{[n for _, n in decorators]} differ"
    )
    assert [n for _, n in headings] == [f"{lesson}.{k}" for k in range(1, len(headings) + 1)], (
        f"{path.name}: exercises must be numbered {lesson}.1, {lesson}.2, … in order"
    )
    bounds = [i for i, _ in headings[1:]] + [len(load(path)["cells"])] if headings else []
    for (heading, number), (decorated, _), end in zip(headings, decorators, bounds, strict=True):
        assert heading < decorated < end, (
            f"{path.name}: the heading of exercise {number} (cell {heading}) must come before its "
            f"@exercise cell (cell {decorated}), and no other exercise heading between"
        )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_valid_nbformat(path):
    import nbformat

    nbformat.validate(nbformat.read(path, as_version=4))  # e.g. no cell ids before nbformat 4.5


# A lesson of a learner's length (issue 23 §3): at most MAX_WORDS words of markdown a learner
# reads before opening an answer, and at most MAX_GOALS learning goals.
MAX_WORDS, MAX_GOALS = 3000, 6
DETAILS = re.compile(r"<details>.*?</details>", re.S)
TAG = re.compile(r"</?[A-Za-z][^>]*>")
GOALS = re.compile(
    r"\*\*Learning goals\.?\*\*[^\n]*\n+((?:[ \t]*(?:\d+[.)][ \t].*|[ \t]+\S.*)\n?)+)"
)


def lesson_words(cells) -> int:
    """Words (runs of word characters, as the project's check counts them: ``0.001`` is two,
    a quote span's tag counts) of the markdown cells outside ``<details>`` blocks (the
    collapsed answers and asides)."""
    text = "\n\n".join(source(c) for c in cells if c["cell_type"] == "markdown")
    return len(re.findall(r"\w+", DETAILS.sub(" ", text)))


def learning_goals(cells) -> list[str]:
    """The numbered items after the lesson's "**Learning goals.**" line (its first one)."""
    for cell in cells:
        found = cell["cell_type"] == "markdown" and GOALS.search(source(cell))
        if found:
            return re.findall(r"^[ \t]*\d+[.)][ \t](.*)$", found[1], re.M)
    return []


def test_the_length_measures_count_what_they_say():
    cells = [
        {"cell_type": "markdown", "source": "Two words <span data-quote='x'>and three</span>"},
        {"cell_type": "markdown", "source": "<details><summary>A</summary>not counted</details>"},
        {"cell_type": "code", "source": "not counted either"},
        {"cell_type": "markdown", "source": "**Learning goals.** You can\n\n1. one;\n2. two,\n   on"
         " two lines;\n\nThen prose.\n\n1. not a goal"},
    ]  # fmt: skip
    assert lesson_words(cells) == 9 + 17  # the span tag counts: span, data, quote, x, span
    assert learning_goals(cells) == ["one;", "two,"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_lesson_length_and_goals(path):
    cells = load(path)["cells"]
    words, goals = lesson_words(cells), learning_goals(cells)
    assert goals, f"{path.name}: no numbered list after '**Learning goals.**'"
    assert len(goals) <= MAX_GOALS, (
        f"{path.name}: {len(goals)} learning goals (at most {MAX_GOALS})"
    )
    assert words <= MAX_WORDS, (
        f"{path.name}: {words} words of markdown outside the <details> answers (at most "
        f"{MAX_WORDS}): move fidelity minutiae to docs/fidelity.md, cut repetition"
    )
