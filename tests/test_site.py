"""The course site (dqn_lessons/site.py): execution keys, pages made from the lessons and their
executed copies, and the built site read in headless Chromium as a reader sees it.

``test_the_committed_site_reads_well`` renders the site from the committed executions
(``site/executed/``, executing nothing: a stale copy is rendered with its note) and opens every
page at 1280 px and at 390 px (a phone). What it holds, beside "each lesson is there with its
title, every image loaded, every formula typeset, no error output, no failed request":

* no raw pipe table, no stray ``$`` and no unrendered TeX in the text a reader sees, and no
  raw reStructuredText (a docstring's ``:func:`` roles) in a cell's output;
* no formula wider than its box unless the box scrolls, and no page wider than a phone;
* the sidebar (the lesson list) and "On this page" open from their toggles at 390 px;
* no exercise's solution visible before its "Solution" toggle is opened (and there after);
* each widget note sits just above the figure it names, one note per cell, no emoji glyph;
* a stale execution carries its "executed at commit" note, a fresh one none; one search box,
  no "Author name not set", a favicon, no ``_sources``/``.doctrees`` in the site, no link to a
  page the site does not have.
"""

from __future__ import annotations

import functools
import http.server
import json
import pathlib
import re
import shutil
import threading

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

from dqn_lessons import site
from dqn_lessons.editions import BEGIN_SOLUTION, END_SOLUTION
from dqn_lessons.site import SiteError

ROOT = pathlib.Path(__file__).parent.parent
NOTEBOOKS = ROOT / "notebooks"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# MathJax 2's HTML-CSS output probes an about:blank font while it settles on STIX-Web, the one
# font jupyter-server-mathjax ships; that probe fails by design. (Its TeX web fonts, which it
# does not ship, must not be asked for: course.css keeps its hidden MathML off MathJax_AMS.)
MATHJAX_PROBES = ("about:blank",)
WIDTHS = (1280, 390)


def lesson(tmp_path, name="01_tiny.ipynb", cells=None) -> pathlib.Path:
    nb = new_notebook(
        cells=cells or [new_markdown_cell("# Lesson 01 — tiny\n\n$x^2$"), new_code_cell("1 + 1")]
    )
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    folder = tmp_path / "src"
    folder.mkdir(exist_ok=True)
    nbformat.write(nb, folder / name)
    return folder / name


def test_the_key_follows_the_code_cells_and_the_budget(tmp_path):
    path = lesson(tmp_path)
    key = site.execution_key(path, quick=True, root=tmp_path)
    assert key == site.execution_key(path, quick=True, root=tmp_path)
    assert key != site.execution_key(path, quick=False, root=tmp_path)
    nb = nbformat.read(path, as_version=4)
    nb.cells[0].id = "another-id"  # an id, an output or the prose does not change what runs
    nb.cells[1].outputs = [new_output("stream", text="2\n")]
    nb.cells[0].source += "\n\nA sentence more, and $$y = x$$ set apart."
    nbformat.write(nb, path)
    assert site.execution_key(path, quick=True, root=tmp_path) == key
    package = tmp_path / "dqn_lessons"
    package.mkdir()
    (package / "memory.py").write_text("x = 1\n")  # nor the package's source
    assert site.execution_key(path, quick=True, root=tmp_path) == key
    nb.cells[1].source = "1 + 2"
    nbformat.write(nb, path)
    assert site.execution_key(path, quick=True, root=tmp_path) != key
    nb.cells[1].source = "1 + 1"
    nb.cells[1].metadata["tags"] = ["raises-exception"]
    nbformat.write(nb, path)
    assert site.execution_key(path, quick=True, root=tmp_path) != key


def test_the_key_of_a_lesson_that_reads_results_follows_them(tmp_path):
    path = lesson(tmp_path, cells=[new_code_cell("runs = load_results('../results/paper')")])
    reader = site.execution_key(path, quick=False, root=tmp_path)
    results = tmp_path / "results" / "paper"
    results.mkdir(parents=True)
    (results / "cl1.json").write_text('{"scores": [1]}')
    assert site.execution_key(path, quick=False, root=tmp_path) != reader
    (results / "README.md").write_text("about the runs")  # the runs only, not their READMEs
    other = lesson(tmp_path, name="02_other.ipynb")  # a lesson that does not read them
    before = site.execution_key(other, quick=False, root=tmp_path)
    (results / "cl1.json").write_text('{"scores": [2]}')
    assert site.execution_key(other, quick=False, root=tmp_path) == before


def test_the_cache_is_used_only_under_the_same_key(tmp_path):
    path = lesson(tmp_path)
    executed = nbformat.read(path, as_version=4)
    executed.cells[1].outputs = [new_output("execute_result", data={"text/plain": "2"})]
    cache = tmp_path / "cache"
    stored = site.store(executed, path, cache, "k1", 1.5, "a command")
    assert site.cached(path, cache, "k1") == stored
    assert site.cached(path, cache, "k2") is None
    manifest = json.loads(stored.with_suffix(".json").read_text())
    assert manifest["key"] == "k1" and manifest["command"] == "a command"
    stored.with_suffix(".json").write_text("{not json")
    assert site.cached(path, cache, "k1") is None  # a broken manifest: execute again


def test_nothing_is_executed_unless_asked(tmp_path, monkeypatch):
    path = lesson(tmp_path)
    cache = tmp_path / "cache"
    executed = nbformat.read(path, as_version=4)
    site.store(executed, path, cache, "an old key", 1.0, "")
    lesson(tmp_path, name="02_new.ipynb")
    ran = []

    def execute(notebook, quick, timeout=0):  # what execution would return, noted
        ran.append(notebook.name)
        return nbformat.read(notebook, as_version=4), 0.5

    monkeypatch.setattr(site, "execute", execute)
    done = site.execute_lessons(path.parent, cache, quick=True, log=lambda _: None)
    assert ran == []
    assert [(e.name, e.status) for e in done] == [
        ("01_tiny.ipynb", "stale"),
        ("02_new.ipynb", "not executed"),
    ]
    done = site.execute_lessons(path.parent, cache, quick=True, refresh=True, log=lambda _: None)
    assert ran == ["01_tiny.ipynb", "02_new.ipynb"] and [e.status for e in done] == ["executed"] * 2
    site.execute_lessons(path.parent, cache, quick=True, refresh=True, log=lambda _: None)
    assert len(ran) == 2  # both fresh now
    site.execute_lessons(path.parent, cache, quick=True, force=True, log=lambda _: None)
    assert len(ran) == 4


def test_a_page_is_the_lesson_now_with_the_outputs_of_its_execution(tmp_path):
    cells = [
        new_markdown_cell("# Lesson 01 — tiny"),
        new_code_cell("a = 1\na"),
        new_code_cell("b = 2\nb"),
    ]
    path = lesson(tmp_path, cells=cells)
    executed = nbformat.read(path, as_version=4)
    for cell, text in zip(executed.cells[1:], ("1", "2"), strict=True):
        cell.outputs = [new_output("execute_result", data={"text/plain": text})]
    cache = tmp_path / "cache"
    key = site.execution_key(path, quick=True)
    site.store(executed, path, cache, key, 1.0, "")
    nb = nbformat.read(path, as_version=4)
    nb.cells[0].source += "\n\nNew prose."  # still fresh: the page shows the new prose
    nbformat.write(nb, path)
    (fresh,) = site.execute_lessons(path.parent, cache, quick=True, log=lambda _: None)
    page = site.page_notebook(path, fresh)
    assert "New prose." in page.cells[0].source and len(page.cells) == 3
    assert [c.outputs[0]["data"]["text/plain"] for c in page.cells[1:]] == ["1", "2"]
    nb.cells[1].source = "a = 10\na"  # stale: the changed cell shows nothing, the other its output
    nbformat.write(nb, path)
    (stale,) = site.execute_lessons(path.parent, cache, quick=True, log=lambda _: None)
    page = site.page_notebook(path, stale)
    note = page.cells[1]
    assert site.EXECUTION_NOTE_CLASS in note.source and "Executed at commit" in note.source
    assert "1 of its 2 code cells changed" in note.source
    assert page.cells[2].outputs == [] and page.cells[3].outputs[0]["data"]["text/plain"] == "2"
    (path.parent / "02_none.ipynb").write_bytes(path.read_bytes())
    missing = site.Execution("02_none.ipynb", None, "k", 0.0, True, True, path.parent / "x")
    page = site.page_notebook(path.parent / "02_none.ipynb", missing)
    assert "Not executed" in page.cells[1].source


def test_an_exercise_shows_the_learners_cell_and_hides_the_solution():
    source = f"def f(x):\n    {BEGIN_SOLUTION}\n    return 2 * x\n    {END_SOLUTION}"
    shown = new_output("stream", text="ok\n")
    nb = new_notebook(cells=[new_code_cell(source, outputs=[shown]), new_code_cell("f(1)")])
    page = site.prepare_page(nb)
    learner, solution, check = page.cells
    assert "return 2 * x" not in learner.source and "raise NotImplementedError" in learner.source
    assert learner.outputs == []
    assert solution.source == source and solution.outputs == [shown]
    assert "hide-cell" in solution.metadata["tags"]
    assert solution.metadata["mystnb"]["code_prompt_show"] == "Solution"
    assert check.source == "f(1)"
    whole = new_code_cell("x = 42")  # a solution cell without markers: nbgrader stubs it whole
    whole.metadata["nbgrader"] = {"solution": True, "grade_id": "x"}
    learner, solution = site.prepare_page(new_notebook(cells=[whole])).cells
    assert "raise NotImplementedError" in learner.source and "42" not in learner.source
    assert solution.source == "x = 42" and "hide-cell" in solution.metadata["tags"]


def test_an_execution_with_an_error_is_not_cached(tmp_path):
    path = lesson(tmp_path)
    executed = nbformat.read(path, as_version=4)
    executed.cells[1].outputs = [
        new_output("error", ename="ValueError", evalue="bad gamma", traceback=[])
    ]
    with pytest.raises(SiteError, match=r"01_tiny.ipynb raised .*cell 1: ValueError: bad gamma"):
        site.store(executed, path, tmp_path / "cache", "k", 1.0, "")
    assert not (tmp_path / "cache" / "01_tiny.ipynb").exists()


def test_no_lesson_is_an_error(tmp_path):
    with pytest.raises(SiteError, match="no lesson"):
        site.lessons(tmp_path)


def widget_notebook(state: dict, outputs: list):
    nb = new_notebook(cells=[new_code_cell("interact(...)", outputs=outputs)])
    nb.metadata["widgets"] = {site.WIDGET_STATE: {"state": state, "version_major": 2}}
    return nb


def view(model_id: str):
    return new_output(
        "display_data",
        data={
            site.WIDGET_VIEW: {"model_id": model_id, "version_major": 2, "version_minor": 0},
            "text/plain": "interactive(...)",
        },
    )


FIGURE = new_output("display_data", data={"image/png": "iVBORw0KGgo=", "text/plain": "<Figure>"})


def test_a_widget_note_sits_above_the_figure_it_names():
    state = {
        "box": {"model_name": "VBoxModel", "state": {"children": ["IPY_MODEL_s", "IPY_MODEL_o"]}},
        "s": {"model_name": "IntSliderModel", "state": {"description": "clusters k", "value": 4}},
        "o": {"model_name": "OutputModel", "state": {"outputs": []}},
        "bare": {"model_name": "OutputModel", "state": {"outputs": []}},
    }
    # as an executed interact leaves them: the figure first, then the widget's view
    nb = widget_notebook(state, [FIGURE, view("box"), view("bare")])
    page = site.prepare_page(nb)
    assert "widgets" not in page.metadata and "widgets" in nb.metadata  # a copy
    note, kept = page.cells[0].outputs  # one note (none for the bare Output), then the figure
    assert site.WIDGET_VIEW not in note["data"] and kept == FIGURE
    html = note["data"]["text/html"]
    assert "<em>clusters k</em>" in html and "the figure below" in html
    assert not re.search("[\U0001f000-\U0001ffff]", html)  # no emoji: no missing glyph


def test_a_button_widget_says_nothing_is_shown():
    state = {
        "box": {"model_name": "HBoxModel", "state": {"children": ["IPY_MODEL_s", "IPY_MODEL_b"]}},
        "s": {"model_name": "IntSliderModel", "state": {"description": "memory size"}},
        "b": {"model_name": "ButtonModel", "state": {"description": "train a short run"}},
    }
    (note,) = site.prepare_page(widget_notebook(state, [view("box")])).cells[0].outputs
    html = note["data"]["text/html"]
    assert "press <em>train a short run</em>" in html and "nothing is shown" in html
    assert "figure" not in html


def serve(folder: pathlib.Path):
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(folder))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


@pytest.mark.browser
@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_committed_site_reads_well(tmp_path):
    if CHROMIUM is None:
        pytest.skip("no chromium executable on PATH (Debian: apt-get install -y chromium)")
    report = site.build_site(out=tmp_path / "site", cache=ROOT / site.FULL_CACHE, log=print)
    print(report.summary())
    assert all(e.reused for e in report.executions), "the site executed a lesson unasked"
    names = [p.stem for p in site.lessons(NOTEBOOKS)]
    assert [pathlib.Path(e.name).stem for e in report.executions] == names
    shots = tmp_path / "shots"
    shots.mkdir()
    problems = read_site(report.entry.parent, report.executions, shots)
    assert not problems, "\n".join(problems)


def read_site(html: pathlib.Path, executions=None, shots=None) -> list[str]:
    """Every problem a reader of the built site in ``html`` meets, one line each (the browser
    test's checks; runnable on any build: ``executions`` (the build's) adds the check of the
    execution notes)."""
    from playwright.sync_api import sync_playwright

    names = [p.stem for p in site.lessons(NOTEBOOKS)]
    problems = [f"the site has no {n}.html" for n in names if not (html / f"{n}.html").exists()]
    for leftover in ("_sources", ".doctrees"):
        if (html / leftover).exists():
            problems.append(f"the site holds {leftover}/ (copies no reader needs)")
    problems += broken_links(html)
    by_stem = {pathlib.Path(e.name).stem: e for e in executions or []}
    server = serve(html)
    base = f"http://127.0.0.1:{server.server_address[1]}"
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"]
            )
            try:
                docs = [f"docs/{page.stem}" for page in sorted((html / "docs").glob("*.html"))]
                for stem in ["index", *names, *docs]:
                    if (html / f"{stem}.html").exists():
                        for width in WIDTHS:
                            problems += check_page(
                                browser, base, stem, width, by_stem.get(stem), shots
                            )
            finally:
                browser.close()
    finally:
        server.shutdown()
    return problems


HREF = re.compile(r'<a\b[^>]*\bhref="([^"#]+)(?:#[^"]*)?"')


def broken_links(html: pathlib.Path) -> list[str]:
    """Links of the site's pages to a page or file of the site that is not there (a lesson's
    link to ``../docs/notation.md`` leaves the site)."""
    problems = []
    for page in sorted(html.rglob("*.html")):
        if "_static" in page.parts:
            continue
        for target in sorted(set(HREF.findall(page.read_text(encoding="utf-8")))):
            if re.match(r"[a-z]+:", target):  # http:, mailto:, data: ...
                continue
            path = (page.parent / target).resolve()
            if not path.is_relative_to(html.resolve()) or not path.exists():
                problems.append(f"{page.relative_to(html)}: a link to a missing page: {target}")
    return problems


def lesson_title(path: pathlib.Path) -> str:
    """The text of a lesson's first level-1 heading, as a page shows it."""
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        for line in cell.source.splitlines() if cell.cell_type == "markdown" else []:
            if line.startswith("# "):
                return line[2:].strip().replace("'", "\u2019").replace("`", "")
    raise AssertionError(f"{path.name} has no level-1 heading")


def solution_lines(path: pathlib.Path) -> list[list[str]]:
    """For each exercise cell of a lesson, the lines of its solution that occur nowhere else
    in the lesson (what a reader must not see before opening the solution)."""
    nb = nbformat.read(path, as_version=4)
    found = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code" or BEGIN_SOLUTION not in cell.source:
            continue
        inside, lines = False, []
        for line in cell.source.splitlines():
            if line.strip() == BEGIN_SOLUTION:
                inside = True
            elif line.strip() == END_SOLUTION:
                inside = False
            elif inside and len(line.strip()) >= 12 and not line.strip().startswith("#"):
                lines.append(line.strip())
        elsewhere = "\n".join(c.source for i, c in enumerate(nb.cells) if i != index)
        lines = [line for line in lines if line not in elsewhere]
        if lines:
            found.append(lines)
    return found


# The text a reader sees in the article once every answer is open: text nodes that take up
# room on the page (a Range's rectangles; a closed <details> hides its text), outside code,
# typeset maths and scripts (MathJax keeps each formula's TeX in a script element); one string
# per block (paragraph, list item, table cell ...).
VISIBLE_PROSE = """() => {
  const skip = "pre, code, script, style, .MathJax, .MathJax_Display, .MathJax_Preview, "
    + ".math, .highlight, .widget-note";
  const root = document.querySelector("article") || document.body;
  const walker = document.createTreeWalker(root, NodeFilter.SHOW_TEXT);
  const range = document.createRange();
  const blocks = [];
  while (walker.nextNode()) {
    const node = walker.currentNode, element = node.parentElement;
    if (!element || element.closest(skip) || !node.nodeValue.trim()) continue;
    range.selectNodeContents(node);
    if (!range.getClientRects().length) continue;
    const block = element.closest("p, li, td, th, h1, h2, h3, h4, div, summary") || element;
    const last = blocks[blocks.length - 1];
    if (last && last[0] === block) last[1] += node.nodeValue;
    else blocks.push([block, node.nodeValue]);
  }
  return blocks.map(b => b[1]);
}"""

# Typeset formulas wider than a box that clips them (no scrollbar), or than the page; and the
# page's own sideways overflow.
CLIPPED_FORMULAS = """() => {
  const clipped = [];
  for (const formula of document.querySelectorAll(".MathJax_Display, span.math .MathJax")) {
    if (!formula.checkVisibility()) continue;
    // MathJax 2's boxes can be wider than the span they sit in
    const left = formula.getBoundingClientRect().left;
    let right = formula.getBoundingClientRect().right;
    for (const box of formula.querySelectorAll("nobr > span, nobr > span > span")) {
      right = Math.max(right, box.getBoundingClientRect().right);
    }
    const wide = Math.max(formula.scrollWidth, right - left);
    let box = formula, cut = null;  // the formula may be its own scroller
    for (; box && box !== document.body; box = box.parentElement) {
      const overflow = getComputedStyle(box).overflowX;
      if (overflow === "auto" || overflow === "scroll") break;  // it scrolls: fine
      if ((overflow === "hidden" || overflow === "clip") && box.clientWidth < wide - 2) {
        cut = box;
        break;
      }
    }
    if (cut || (box === document.body && left + wide > innerWidth + 2)) {
      const tex = (formula.closest(".math") || formula.parentElement).querySelector("script");
      const width = cut ? cut.clientWidth : innerWidth;
      clipped.push(`${Math.round(wide)} px in ${width} px: `
        + (tex ? tex.textContent : formula.textContent).trim().slice(0, 60));
    }
  }
  const page = document.documentElement.scrollWidth - window.innerWidth;
  return {clipped: clipped, page: page};
}"""

WIDGET_NOTES = """() => [...document.querySelectorAll("p.widget-note")].map(note => {
  const box = note.closest("div.output") || note;
  const next = box.nextElementSibling;
  const figure = !!next && (next.tagName === "IMG" || !!next.querySelector("img"));
  const cell = note.closest(".cell_output");
  return {text: note.innerText, figure: figure,
          notes: cell ? cell.querySelectorAll("p.widget-note").length : 1};
})"""

MATHJAX_DONE = (  # MathJax (on a page that loads it) has typeset everything it was given
    "() => !window.MathJax || (MathJax.isReady && MathJax.Hub.queue.pending === 0"
    " && MathJax.Hub.queue.running === 0)"
)
RAW_TABLE = re.compile(r"^\s*\|?\s*:?-{3,}:?\s*\|\s*:?-{3,}|\|[^|\n]+\|[^|\n]+\|", re.MULTILINE)
RAW_TEX = re.compile(r"\$|\\[A-Za-z]{2,}|\\[()\[\]]")
# reStructuredText a cell printed as it is (a docstring's roles and double backticks)
RAW_REST = re.compile(r":(?:func|class|meth|data|attr|mod|obj):`|``[^`\s]")
OUTPUT_TEXT = """() => Array.from(document.querySelectorAll("div.cell_output"))
  .map(output => output.innerText)"""


def site_lessons() -> list[str]:
    return [p.stem for p in site.lessons(NOTEBOOKS)]


def check_page(browser, base: str, stem: str, width: int, execution, shots) -> list[str]:
    page = browser.new_page(viewport={"width": width, "height": 900})
    failed = []
    page.on("requestfailed", lambda r: failed.append(f"{r.url} ({r.failure})"))
    page.on("response", lambda r: r.status >= 400 and failed.append(f"{r.url} (HTTP {r.status})"))
    where = f"{stem} at {width} px"
    try:
        page.goto(f"{base}/{stem}.html", wait_until="load")
        problems = []
        if stem == "index":
            links = page.locator("article a.reference.internal").count()
            lessons = len(site.lessons(NOTEBOOKS))
            if links < lessons:
                problems.append(f"index: {links} links to lessons, want the {lessons} lessons")
        elif stem.startswith("docs/"):  # a reference page: its maths and its text
            page.wait_for_function(MATHJAX_DONE, timeout=60_000)
            clipped = page.evaluate(CLIPPED_FORMULAS)["clipped"]
            problems += [f"{where}: a formula is cut off ({c})" for c in clipped]
            if width == WIDTHS[0]:
                problems += check_text(page, where)
        else:
            problems += check_lesson(page, stem, where, execution, width)
        problems += check_layout(page, where, width, lesson=stem in site_lessons())
        if stem == "index" and width == WIDTHS[0]:
            problems += check_search(page, where)  # last: it leaves for the search page
        page.wait_for_timeout(200)
        real = [f for f in failed if not any(probe in f for probe in MATHJAX_PROBES)]
        problems += [f"{where}: request failed: {f}" for f in real]
        if shots is not None:
            page.screenshot(path=str(shots / f"{stem.replace('/', '-')}-{width}.png"))
        return problems
    finally:
        page.close()


def check_lesson(page, stem: str, where: str, execution, width: int) -> list[str]:
    problems = []
    title = page.locator("article h1").first.inner_text()
    expected = lesson_title(NOTEBOOKS / f"{stem}.ipynb")
    if not title.startswith(expected):
        problems.append(f"{where}: the page's title is {title!r}, not {expected!r}")
    # MathJax has typeset every formula of the page (and none as an error)
    page.wait_for_function(MATHJAX_DONE, timeout=60_000)
    formulas = page.locator("span.math.notranslate, div.math.notranslate").count()
    typeset = page.evaluate("MathJax.Hub.getAllJax().length")
    errors = page.locator(".MathJax_Error, merror").count()
    if formulas == 0 or typeset < formulas or errors:
        problems.append(f"{where}: {formulas} formulas, {typeset} typeset, {errors} errors")
    clipped = page.evaluate(CLIPPED_FORMULAS)["clipped"]
    problems += [f"{where}: a formula is cut off ({c})" for c in clipped]
    if width != WIDTHS[0]:
        return problems  # the rest does not depend on the width
    problems += check_solutions(page, stem, where)  # before any <details> is opened
    problems += check_text(page, where)
    executed = execution is None or execution.path is not None
    images = page.eval_on_selector_all(
        "article img", "els => els.map(e => [e.getAttribute('src'), e.naturalWidth])"
    )
    if executed and not images:
        problems.append(f"{where}: no figure")
    broken = [src for src, size in images if not size]
    if broken:
        problems.append(f"{where}: images not loaded: {broken}")
    for selector in (".output.error", ".output.traceback", "div.output.stderr pre"):
        for text in page.locator(selector).all_inner_texts():
            if "Error" in text or "Traceback" in text:
                problems.append(f"{where}: an error output: {text[:300]!r}")
    for note in page.evaluate(WIDGET_NOTES):
        text = note["text"]
        if note["notes"] > 1:
            problems.append(f"{where}: {note['notes']} widget notes in one cell")
        if re.search("[\U0001f000-\U0001ffff]", text):
            problems.append(f"{where}: a widget note with an emoji (a missing glyph): {text!r}")
        if ("below" in text or "shown once" in text) and not note["figure"]:
            problems.append(f"{where}: a widget note names a figure below it, none is: {text!r}")
    if execution is not None:
        notes = page.locator(f".{site.EXECUTION_NOTE_CLASS}").all_inner_texts()
        if execution.path is None:
            if not any("Not executed" in n for n in notes):
                problems.append(f"{where}: no executed copy, and no note saying so")
        elif execution.stale:
            commit = str(site.manifest(execution.path).get("commit") or "")[:10]
            if not any(f"Executed at commit {commit}" in n for n in notes):
                problems.append(f"{where}: a stale execution without its note ({commit})")
        elif notes:
            problems.append(f"{where}: a fresh execution with a note: {notes}")
    return problems


def check_search(page, where: str) -> list[str]:
    """The search box finds the lesson that teaches the Bellman equation."""
    page.locator(".search-button-field:visible, .search-button:visible").first.click()
    page.keyboard.type("Bellman")
    page.keyboard.press("Enter")
    page.wait_for_url("**/search.html*")
    found = page.locator("#search-results li")
    try:
        found.first.wait_for(timeout=20_000)
    except Exception:  # playwright's TimeoutError: nothing found
        return [f"{where}: searching for 'Bellman' finds nothing"]
    hits = " ".join(found.all_inner_texts())
    return [] if "Lesson 01" in hits else [f"{where}: searching for 'Bellman' finds {hits!r}"]


def check_text(page, where: str) -> list[str]:
    """No raw pipe table, no stray ``$`` and no unrendered TeX in the text a reader sees, with
    every answer (``<details>``) open."""
    problems = []
    page.evaluate("document.querySelectorAll('details').forEach(d => d.open = true)")
    page.wait_for_function(MATHJAX_DONE, timeout=60_000)
    for text in page.evaluate(VISIBLE_PROSE):
        if RAW_TABLE.search(text):
            problems.append(f"{where}: a raw pipe table: {text.strip()[:120]!r}")
        elif match := RAW_TEX.search(text):
            around = text[max(0, match.start() - 50) : match.end() + 50].strip()
            problems.append(f"{where}: unrendered TeX ({match.group()!r}): {around!r}")
    for text in page.evaluate(OUTPUT_TEXT):
        if match := RAW_REST.search(text):
            around = text[max(0, match.start() - 50) : match.end() + 50].strip()
            problems.append(f"{where}: raw reStructuredText in an output: {around!r}")
    return problems


def check_solutions(page, stem: str, where: str) -> list[str]:
    """No solution line is visible before its toggle is opened; each is once they are."""
    exercises = solution_lines(NOTEBOOKS / f"{stem}.ipynb")
    if not exercises:
        return []
    problems = []
    visible = page.evaluate("document.body.innerText")
    for lines in exercises:
        seen = [line for line in lines if line in visible]
        if seen:
            problems.append(f"{where}: an exercise's solution is visible: {seen[0]!r}")
    toggles = page.locator("details.hide summary:has-text('Solution')")
    if toggles.count() < len(exercises):
        problems.append(
            f"{where}: {toggles.count()} Solution toggles for {len(exercises)} exercises"
        )
        return problems
    for i in range(toggles.count()):
        toggles.nth(i).click()
    opened = page.evaluate("document.body.innerText")
    for lines in exercises:
        if not any(line in opened for line in lines):
            problems.append(f"{where}: a solution is not behind its toggle: {lines[0]!r}")
    return problems


def check_layout(page, where: str, width: int, lesson: bool) -> list[str]:
    """The page fits the screen; on a phone, the lesson list and "On this page" open from
    their toggles; one search box; no empty author line; a favicon."""
    problems = []
    sideways = page.evaluate(CLIPPED_FORMULAS)["page"]
    if sideways > 2:
        problems.append(f"{where}: the page scrolls sideways by {sideways} px")
    footer = page.locator("footer").all_inner_texts()
    if any("Author name not set" in text for text in footer):
        problems.append(f"{where}: the footer says 'By Author name not set'")
    if not page.locator("link[rel~='icon']").count():
        problems.append(f"{where}: no favicon (the browser asks for /favicon.ico, a 404)")
    if width == WIDTHS[0]:
        boxes = page.locator(".search-button-field:visible, .search-button:visible").count()
        if boxes != 1:
            problems.append(f"{where}: {boxes} search boxes")
        return problems
    lessons = "#pst-primary-sidebar-modal a.reference.internal, .bd-sidebar-primary a.reference"
    toggles = [(".primary-toggle:visible", lessons, "the lesson list")]
    contents = "#pst-secondary-sidebar-modal a.nav-link, .bd-sidebar-secondary a.nav-link"
    if lesson or page.locator("article h2").count():  # a page with sections has "On this page"
        toggles.append((".secondary-toggle:visible", contents, "'On this page'"))
    for toggle, links, what in toggles:
        button = page.locator(toggle).first
        if not page.locator(toggle).count():
            problems.append(f"{where}: no toggle for {what}")
            continue
        button.click()
        page.wait_for_timeout(400)
        shown = page.evaluate(
            """(links) => [...document.querySelectorAll(links)].filter(a => {
                 const r = a.getBoundingClientRect();
                 return a.checkVisibility() && r.width > 0 && r.right > 0 && r.left < innerWidth;
               }).length""",
            links,
        )
        if not shown:
            problems.append(f"{where}: {what} does not open from its toggle")
        page.keyboard.press("Escape")
        page.wait_for_timeout(200)
    return problems


def test_a_progress_bar_is_dropped():
    bar = new_output("display_data", data={site.WIDGET_VIEW: {"model_id": "bar"}})
    nb = new_notebook(cells=[new_code_cell("train(...)", outputs=[bar])])
    state = {
        "bar": {"model_name": "HBoxModel", "state": {"children": ["IPY_MODEL_p", "IPY_MODEL_t"]}},
        "p": {"model_name": "FloatProgressModel", "state": {"value": 10, "max": 10}},
        "t": {"model_name": "HTMLModel", "state": {"value": "10/10 [00:01]"}},
    }
    nb.metadata["widgets"] = {site.WIDGET_STATE: {"state": state}}
    assert site.prepare_page(nb).cells[0].outputs == []
