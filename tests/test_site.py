"""The course site (dqn_lessons/site.py): execution cache, page preparation, and the built site
opened page by page in headless Chromium.

``test_the_site_builds_and_every_page_opens`` builds the site from quick-mode executions. It
reuses the executions nbmake made in the same run (conftest.py stores each notebook nbmake
executed without error into the quick cache under its key, and runs the lessons first and this
file last; under pytest-xdist it waits for lessons another worker is still executing), so it
executes only what is missing (when run alone: every lesson whose code changed since). Then every page
is served on 127.0.0.1 and opened in Chromium: each lesson is there with its title, every image
loaded, the maths typeset by the local MathJax, no error output, no request that failed.
"""

from __future__ import annotations

import functools
import http.server
import json
import pathlib
import shutil
import threading
import time

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

from dqn_lessons import site
from dqn_lessons.site import SiteError

ROOT = pathlib.Path(__file__).parent.parent
NOTEBOOKS = ROOT / "notebooks"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# MathJax 2's HTML-CSS output probes for its TeX web font (and an about:blank font) before it
# settles on STIX-Web, the one font jupyter-server-mathjax ships; those probes fail by design.
MATHJAX_PROBES = ("/_static/mathjax/fonts/HTML-CSS/TeX/", "about:blank")
WAIT_SECONDS = 600  # for another worker's lessons (the longest takes about two minutes)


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


def test_the_key_follows_the_cells_and_the_budget(tmp_path):
    path = lesson(tmp_path)
    key = site.execution_key(path, quick=True)
    assert key == site.execution_key(path, quick=True)
    assert key != site.execution_key(path, quick=False)
    nb = nbformat.read(path, as_version=4)
    nb.cells[0].id = "another-id"  # an id or an output does not change what runs
    nb.cells[1].outputs = [new_output("stream", text="2\n")]
    nbformat.write(nb, path)
    assert site.execution_key(path, quick=True) == key
    nb.cells[1].source = "1 + 2"
    nbformat.write(nb, path)
    assert site.execution_key(path, quick=True) != key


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


def test_a_widget_view_becomes_a_note_naming_its_controls():
    view = new_output(
        "display_data",
        data={
            site.WIDGET_VIEW: {"model_id": "box", "version_major": 2, "version_minor": 0},
            "text/plain": "interactive(...)",
        },
    )
    figure = new_output(
        "display_data", data={"image/png": "iVBORw0KGgo=", "text/plain": "<Figure>"}
    )
    nb = new_notebook(cells=[new_code_cell("interact(...)", outputs=[view, figure])])
    state = {
        "box": {"model_name": "VBoxModel", "state": {"children": ["IPY_MODEL_s", "IPY_MODEL_o"]}},
        "s": {"model_name": "IntSliderModel", "state": {"description": "clusters k", "value": 4}},
        "o": {"model_name": "OutputModel", "state": {"outputs": []}},
    }
    nb.metadata["widgets"] = {site.WIDGET_STATE: {"state": state, "version_major": 2}}
    page = site.prepare_page(nb)
    assert "widgets" not in page.metadata and "widgets" in nb.metadata  # a copy
    note, kept = page.cells[0].outputs
    assert site.WIDGET_VIEW not in note["data"]
    assert "<em>clusters k</em>" in note["data"]["text/html"]
    assert "running notebook" in note["data"]["text/html"]
    assert kept == figure


def serve(folder: pathlib.Path):
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(folder))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def wait_for_this_sessions_executions(config, seconds: float = WAIT_SECONDS) -> float:
    """With pytest-xdist another worker may still be executing a lesson this session runs
    (conftest.py's LESSONS_RUN): wait until each has its quick execution, or ``seconds``
    passed (the site build then executes what is missing); a lesson whose nbmake run failed
    fails this test at once. Lessons this session does not run are not waited for. The
    seconds waited."""
    from conftest import LESSONS_RUN, failed_marker

    names = config.stash.get(LESSONS_RUN, set())
    start = time.perf_counter()
    missing = list(names)
    while missing and time.perf_counter() - start < seconds:
        failed = [name for name in missing if failed_marker(NOTEBOOKS / name).exists()]
        assert not failed, f"nbmake failed on {failed}: the site is not built without them"
        missing = [
            name
            for name in missing
            if site.cached(
                NOTEBOOKS / name,
                ROOT / site.QUICK_CACHE,
                site.execution_key(NOTEBOOKS / name, quick=True),
            )
            is None
        ]
        if missing:
            time.sleep(5)
    return time.perf_counter() - start


@pytest.mark.browser
@pytest.mark.slow
@pytest.mark.timeout(1800)  # run alone, it executes every lesson first (quick mode)
def test_the_site_builds_and_every_page_opens(tmp_path, request):
    if CHROMIUM is None:
        pytest.skip("no chromium executable on PATH (Debian: apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    waited = wait_for_this_sessions_executions(request.config)
    report = site.build_site(out=tmp_path / "site", quick=True, log=print)
    print(f"waited {waited:.0f} s for lessons other workers were executing")
    print(report.summary())
    names = [p.stem for p in site.lessons(NOTEBOOKS)]
    assert [e.path.stem for e in report.executions] == names
    html = report.entry.parent
    pages = [html / "index.html", *(html / f"{name}.html" for name in names)]
    for page in pages:
        assert page.exists(), f"the site has no {page.name}"

    server = serve(html)
    base = f"http://127.0.0.1:{server.server_address[1]}"
    problems = []
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"]
            )
            try:
                for path in pages:
                    problems += check_page(browser, f"{base}/{path.name}", path.stem, tmp_path)
            finally:
                browser.close()
    finally:
        server.shutdown()
    assert not problems, "\n".join(problems)


def lesson_title(path: pathlib.Path) -> str:
    """The text of a lesson's first level-1 heading, as a page shows it."""
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        for line in cell.source.splitlines() if cell.cell_type == "markdown" else []:
            if line.startswith("# "):
                return line[2:].strip().replace("'", "\u2019").replace("`", "")
    raise AssertionError(f"{path.name} has no level-1 heading")


def check_page(browser, url: str, stem: str, shots: pathlib.Path) -> list[str]:
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    failed = []
    page.on("requestfailed", lambda r: failed.append(f"{r.url} ({r.failure})"))
    page.on("response", lambda r: r.status >= 400 and failed.append(f"{r.url} (HTTP {r.status})"))
    try:
        page.goto(url, wait_until="load")
        problems = []
        if stem == "index":
            links = page.locator("article a.reference.internal").count()
            lessons = len(site.lessons(NOTEBOOKS))
            if links < lessons:
                problems.append(f"index: {links} links to lessons, want the {lessons} lessons")
        else:
            title = page.locator("article h1").first.inner_text()
            expected = lesson_title(NOTEBOOKS / f"{stem}.ipynb")
            if not title.startswith(expected):
                problems.append(f"{stem}: the page's title is {title!r}, not {expected!r}")
            # MathJax has typeset every formula of the page (and none as an error)
            page.wait_for_function(
                "() => window.MathJax && MathJax.isReady && MathJax.Hub.queue.pending === 0"
                " && MathJax.Hub.queue.running === 0",
                timeout=60_000,
            )
            # Sphinx's math elements (MathJax adds span.math elements of its own inside)
            formulas = page.locator("span.math.notranslate, div.math.notranslate").count()
            typeset = page.evaluate("MathJax.Hub.getAllJax().length")
            errors = page.locator(".MathJax_Error, merror").count()
            if formulas == 0 or typeset < formulas or errors:
                problems.append(
                    f"{stem}: {formulas} formulas, {typeset} typeset, {errors} MathJax errors"
                )
            images = page.eval_on_selector_all(
                "article img", "els => els.map(e => [e.getAttribute('src'), e.naturalWidth])"
            )
            if not images:
                problems.append(f"{stem}: no figure")
            broken = [src for src, width in images if not width]
            if broken:
                problems.append(f"{stem}: images not loaded: {broken}")
            for selector in (".output.error", ".output.traceback", "div.output.stderr pre"):
                for text in page.locator(selector).all_inner_texts():
                    if "Error" in text or "Traceback" in text:
                        problems.append(f"{stem}: an error output: {text[:300]!r}")
            if page.locator("p.widget-note").count() and "interact" not in page.content():
                problems.append(f"{stem}: a widget note without an interactive cell")
        page.wait_for_timeout(200)
        real = [f for f in failed if not any(probe in f for probe in MATHJAX_PROBES)]
        problems += [f"{stem}: request failed: {f}" for f in real]
        page.screenshot(path=str(shots / f"{stem}.png"))
        return problems
    finally:
        page.close()


def test_a_progress_bar_is_dropped():
    view = new_output("display_data", data={site.WIDGET_VIEW: {"model_id": "bar"}})
    nb = new_notebook(cells=[new_code_cell("train(...)", outputs=[view])])
    state = {
        "bar": {"model_name": "HBoxModel", "state": {"children": ["IPY_MODEL_p", "IPY_MODEL_t"]}},
        "p": {"model_name": "FloatProgressModel", "state": {"value": 10, "max": 10}},
        "t": {"model_name": "HTMLModel", "state": {"value": "10/10 [00:01]"}},
    }
    nb.metadata["widgets"] = {site.WIDGET_STATE: {"state": state}}
    assert site.prepare_page(nb).cells[0].outputs == []
