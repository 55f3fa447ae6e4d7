"""The course as a static site: every lesson executed, rendered with its figures and maths.

Notebooks are committed without outputs, so a reader on a code host sees no figure. This module
renders them as HTML pages, in the order of the course, from executed copies::

    python -m dqn_lessons site              # from site/executed/; opens at _site/html/index.html
    python -m dqn_lessons site --refresh    # first execute again the lessons whose copy is stale
    python -m dqn_lessons site --force      # first execute every lesson again
    python -m dqn_lessons site --quick --refresh   # a smoke build (DQN_LESSONS_QUICK=1)

Three steps:

1. **Execute** (only with ``--refresh`` or ``--force``) each lesson of ``notebooks/`` with
   :class:`dqn_lessons._execution.HeadlessClient` (nbclient without the Output-widget mimic
   that could stall a widget cell, jupyter/nbclient#312; what an ``interact`` draws lands in
   the cell's outputs). An executed copy is stored with a manifest holding its *key*: what the
   outputs depend on, hashed (as jupyter-cache, which Jupyter Book uses, keys on a notebook's
   code cells): the code cells and their tags, the kernel, the budget (full or quick) and, for
   a lesson whose code reads the shipped results (lessons 08–10), those results. Markdown does
   not change what a cell prints, so a prose edit keeps the copy fresh; the package's source is
   not part of the key (the tests and nbmake hold the package; when a change of the package
   changes what a lesson prints, ``--force`` executes the lessons again). The full-budget copies
   are ``site/executed/`` (committed: the site renders in seconds from a clone, and the code host
   shows the executed lessons); the quick ones are under ``build/``. A lesson whose execution
   raised is not stored and fails the build, naming the cell.
2. **Prepare** each page from the lesson *as it is now* (its markdown, its code) with the
   outputs of the executed copy: a code cell takes the outputs of the executed cell with the
   same source. A copy whose key is not the lesson's (*stale*) is rendered all the same, with a
   visible note naming the commit it was executed at and how many code cells changed since
   (those show no output); a lesson without any copy gets a note saying so. Each exercise shows
   the learner's edition of its cell (``python -m dqn_lessons exercises``) with the teacher's
   solution, and what it printed, collapsed behind a "Solution" toggle. A widget's view, which
   needs a kernel, becomes a note beside the figure it drew (or saying that nothing is shown);
   the saved widget state is dropped.
3. **Render** with Sphinx, `MyST-NB <https://myst-nb.readthedocs.io>`_ (no execution of its own;
   ``display(Markdown(...))`` outputs rendered as MyST, so their tables are tables) and the
   Sphinx Book Theme. The maths is typeset by a local copy of MathJax
   (``jupyter-server-mathjax``): the pages load nothing from the network.

Jupyter Book 2 was the first choice; its builder needs Node >= 22 and downloads its theme from
api.mystmd.org, which a machine with only the package registries (CI's) cannot reach.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from html import escape
from pathlib import Path

import nbformat

__all__ = [
    "Execution",
    "SiteError",
    "build_site",
    "execute_lessons",
    "execution_key",
    "lessons",
    "page_notebook",
    "prepare_page",
]

ROOT = Path(__file__).resolve().parent.parent
FULL_CACHE = Path("site") / "executed"
QUICK_CACHE = Path("build") / "site-executions-quick"
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
WIDGET_NOTE_CLASS = "widget-note"
EXECUTION_NOTE_CLASS = "execution-note"
SOLUTION_PROMPT = "Solution"
CELL_TIMEOUT = 1800  # seconds per cell at full budget (lesson 03 trains a DQN in one cell)


class SiteError(RuntimeError):
    """A lesson could not be executed, or the site could not be rendered."""


@dataclass(frozen=True)
class Execution:
    """One lesson and its executed copy: where the copy is (None: there is none), the key the
    lesson has now, and how the copy was obtained (``reused``: not executed by this build;
    ``stale``: made under another key)."""

    name: str
    path: Path | None
    key: str
    seconds: float
    reused: bool
    stale: bool = False
    source: Path | None = None

    @property
    def status(self) -> str:
        if self.path is None:
            return "not executed"
        if self.stale:
            return "stale"
        return "reused" if self.reused else "executed"


def lessons(source: Path) -> list[Path]:
    """The lessons of ``source`` in course order (``NN_name.ipynb``)."""
    found = sorted(p for p in Path(source).glob("[0-9][0-9]_*.ipynb"))
    if not found:
        raise SiteError(f"no lesson (NN_name.ipynb) in {source}")
    return found


def _tree_files(folder: Path, suffixes: tuple[str, ...]) -> list[Path]:
    if not folder.is_dir():
        return []
    return sorted(
        p
        for p in folder.rglob("*")
        if p.is_file() and p.suffix in suffixes and "__pycache__" not in p.parts
    )


def reads_results(nb) -> bool:
    """Whether a lesson's code reads the shipped results (``load_results`` and friends)."""
    return any("results" in cell.source.lower() for cell in nb.cells if cell.cell_type == "code")


def _code_cells(nb) -> list:
    return [cell for cell in nb.cells if cell.cell_type == "code"]


def execution_key(notebook: Path, quick: bool, root: Path = ROOT) -> str:
    """What the outputs of ``notebook`` depend on, hashed: its code cells (their source and
    tags), its kernel, the budget and, for a lesson whose code reads them, the shipped results
    (``results/**/*.json``). Not its markdown, cell ids or outputs, not the package's source.

    >>> key = execution_key(ROOT / "notebooks" / "01_bellman_value_iteration.ipynb", quick=True)
    >>> key == execution_key(ROOT / "notebooks" / "01_bellman_value_iteration.ipynb", quick=False)
    False
    """
    digest = hashlib.sha256(b"quick" if quick else b"full")
    nb = nbformat.read(notebook, as_version=4)
    kernel = nb.metadata.get("kernelspec", {}).get("name", "python3")
    code = [[c.source, sorted(c.metadata.get("tags", []))] for c in _code_cells(nb)]
    digest.update(json.dumps({"kernel": kernel, "code": code}, ensure_ascii=False).encode())
    if reads_results(nb):  # lessons 08–10 read the shipped runs
        for path in _tree_files(root / "results", (".json",)):  # the runs, not their READMEs
            digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _manifest_path(executed: Path) -> Path:
    return executed.with_suffix(".json")


def manifest(executed: Path) -> dict:
    """The manifest of an executed copy (``{}`` when it is missing or broken)."""
    try:
        return json.loads(_manifest_path(executed).read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def cached(notebook: Path, cache: Path, key: str) -> Path | None:
    """The executed copy of ``notebook`` in ``cache`` if it was made under ``key``."""
    executed = cache / notebook.name
    if not executed.exists() or manifest(executed).get("key") != key:
        return None
    return executed


def _write_atomically(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(handle, "w", encoding="utf-8") as file:
        file.write(text)
    os.replace(temporary, path)


def errors_of(nb) -> list[str]:
    """``cell N: Name: value`` for every error output of an executed notebook."""
    return [
        f"cell {i}: {o.get('ename')}: {o.get('evalue')}"
        for i, c in enumerate(nb.cells)
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]


def store(nb, notebook: Path, cache: Path, key: str, seconds: float, command: str) -> Path:
    """Write an executed ``nb`` of ``notebook`` into ``cache`` with its manifest (atomically)."""
    errors = errors_of(nb)
    if errors:
        raise SiteError(f"{notebook.name} raised while executing: " + "; ".join(errors))
    from .experiments import git_state

    executed = cache / notebook.name
    _write_atomically(executed, nbformat.writes(nb))
    commit, clean = git_state(exclude=cache)
    record = {
        "notebook": notebook.name,
        "key": key,
        "seconds": round(seconds, 1),
        "command": command,
        "commit": commit,
        "git_clean": clean,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    _write_atomically(_manifest_path(executed), json.dumps(record, indent=1) + "\n")
    return executed


def execute(notebook: Path, quick: bool, timeout: int = CELL_TIMEOUT):
    """Execute ``notebook`` in a fresh ``python3`` kernel started in its folder; the executed
    notebook and the seconds it took. Quick mode is the kernel's ``DQN_LESSONS_QUICK=1``."""
    from ._execution import HeadlessClient

    nb = nbformat.read(notebook, as_version=4)
    env = dict(os.environ)
    env.pop("DQN_LESSONS_QUICK", None)
    if quick:
        env["DQN_LESSONS_QUICK"] = "1"
    env.pop("MPLBACKEND", None)  # the inline backend, so that figures are outputs
    env.setdefault("SDL_VIDEODRIVER", "dummy")
    client = HeadlessClient(
        nb,
        kernel_name="python3",
        timeout=timeout,
        startup_timeout=180,
        allow_errors=False,
        resources={"metadata": {"path": str(notebook.parent)}},
    )
    start = time.perf_counter()
    client.execute(env=env)  # nbclient starts the kernel with these arguments, in the folder
    return nb, time.perf_counter() - start


def execute_lessons(
    source: Path,
    cache: Path,
    quick: bool,
    force: bool = False,
    command: str = "",
    log=print,
    refresh: bool = False,
) -> list[Execution]:
    """Every lesson of ``source`` with its executed copy in ``cache``. Nothing is executed
    unless asked: ``refresh`` executes the lessons whose copy is stale or missing, ``force``
    every lesson; otherwise a stale copy is used as it is (the page says so) and a lesson
    without a copy is rendered without outputs. A failing lesson raises :class:`SiteError`
    after the others ran."""
    done, failures = [], []
    for notebook in lessons(source):
        key = execution_key(notebook, quick)
        executed = cache / notebook.name
        fresh = cached(notebook, cache, key) is not None
        if not (force or (refresh and not fresh)):
            if not executed.exists():
                done.append(Execution(notebook.name, None, key, 0.0, True, True, notebook))
                log(f"{notebook.name}: NOT EXECUTED (no copy in {cache}; --refresh executes it)")
                continue
            seconds = float(manifest(executed).get("seconds", 0.0))
            done.append(Execution(notebook.name, executed, key, seconds, True, not fresh, notebook))
            if fresh:
                log(f"{notebook.name}: unchanged, executed copy reused ({executed})")
            else:
                commit = str(manifest(executed).get("commit") or "an unknown commit")[:10]
                log(
                    f"{notebook.name}: STALE (executed at {commit}, the code or the results it "
                    "reads changed since): rendered with a note; --refresh executes it again"
                )
            continue
        log(f"{notebook.name}: executing ({'quick' if quick else 'full budget'}) ...")
        try:
            nb, seconds = execute(notebook, quick)
            path = store(nb, notebook, cache, key, seconds, command)
        except Exception as error:  # a cell error, a timeout: report it, go on with the rest
            failures.append(f"{notebook.name}: {type(error).__name__}: {error}"[:2000])
            log(f"{notebook.name}: FAILED ({type(error).__name__})")
            continue
        done.append(Execution(notebook.name, path, key, seconds, False, False, notebook))
        log(f"{notebook.name}: executed in {seconds:.0f} s")
    if failures:
        raise SiteError("lessons that did not execute:\n" + "\n".join(failures))
    return done


def _note_cell(html: str):
    return nbformat.v4.new_markdown_cell(
        f'<div class="admonition warning {EXECUTION_NOTE_CLASS}">\n{html}\n</div>'
    )


def page_notebook(notebook: Path, execution: Execution):
    """The lesson ``notebook`` as it is now, with the outputs of its executed copy.

    Each code cell takes the outputs of the executed cell with the same source (the two lists
    of code cells aligned in order, as ``difflib`` aligns lines). A stale copy adds a note after
    the title naming the commit it was executed at and how many code cells changed since
    (those show no output); a lesson without a copy adds a note saying so.
    """
    nb = nbformat.read(notebook, as_version=4)
    at = 1 if nb.cells and nb.cells[0].cell_type == "markdown" else 0
    if execution.path is None:
        nb.cells.insert(
            at,
            _note_cell(
                "<p><strong>Not executed.</strong> This page shows the lesson without its "
                "outputs: no executed copy of it is committed yet "
                "(<code>python -m dqn_lessons site --refresh</code> makes one).</p>"
            ),
        )
        return nb
    executed = nbformat.read(execution.path, as_version=4)
    ours, theirs = _code_cells(nb), _code_cells(executed)
    matcher = difflib.SequenceMatcher(
        None, [c.source for c in ours], [c.source for c in theirs], autojunk=False
    )
    matched = 0
    for block in matcher.get_matching_blocks():
        for offset in range(block.size):
            cell, done = ours[block.a + offset], theirs[block.b + offset]
            cell.outputs = done.get("outputs", [])
            cell.execution_count = done.get("execution_count")
            matched += 1
    if "widgets" in executed.metadata:
        nb.metadata["widgets"] = executed.metadata["widgets"]
    if execution.stale:
        record = manifest(execution.path)
        commit = escape(str(record.get("commit") or "an unknown commit")[:10])
        day = escape(str(record.get("created", ""))[:10])
        changed = len(ours) - matched
        since = (
            f"{changed} of its {len(ours)} code cells changed since and show no output; the "
            "outputs of the others may differ from what they print now"
            if changed
            else "its code is unchanged, but the shipped results it reads (or its budget) "
            "changed since, so what it prints may differ now"
        )
        nb.cells.insert(
            at,
            _note_cell(
                f"<p><strong>Executed at commit <code>{commit}</code></strong> ({day}), an "
                f"earlier version of this lesson: {since} "
                "(<code>python -m dqn_lessons site --refresh</code> executes it again).</p>"
            ),
        )
    return nb


def _widget_tree(state: dict, model_id: str) -> list[dict]:
    """The saved models of widget ``model_id`` and of every widget under it."""
    found, stack, seen = [], [model_id], set()
    while stack:
        current = stack.pop(0)
        if current in seen or current not in state:
            continue
        seen.add(current)
        found.append(state[current])
        children = state[current].get("state", {}).get("children", [])
        stack.extend(str(child).removeprefix("IPY_MODEL_") for child in children)
    return found


def _controls(models: list[dict]) -> list[str]:
    """The descriptions of the controls (sliders, dropdowns, toggles, buttons) among ``models``;
    labels, outputs and progress bars are not controls."""
    names = []
    for model in models:
        kind = model.get("model_name", "")
        description = model.get("state", {}).get("description")
        if not description or kind.endswith(("ProgressModel", "OutputModel", "LabelModel")):
            continue
        if kind.endswith(("HTMLModel", "HTMLMathModel", "BoxModel")):
            continue
        names.append(str(description).rstrip(":"))
    return names


def _buttons(models: list[dict]) -> list[str]:
    return [
        str(m.get("state", {}).get("description", "")).rstrip(":")
        for m in models
        if m.get("model_name", "") == "ButtonModel" and m.get("state", {}).get("description")
    ]


def _is_progress_bar(models: list[dict]) -> bool:
    kinds = [m.get("model_name", "") for m in models]
    return any(k.endswith("ProgressModel") for k in kinds) and not _controls(models)


_EXTERNAL_STYLESHEET = re.compile(r"<link\b[^>]*\bhref=[\"']?https?://[^>]*>", re.IGNORECASE)


def _local_html(html) -> str:
    """An HTML output without links to external stylesheets: matplotlib's animation player
    (lesson 03) links Font Awesome 4 from a CDN for its buttons; the theme bundles Font
    Awesome, which draws them, and the page loads nothing from the network.

    >>> _local_html('<link rel="stylesheet" href="https://cdn.example/fa.css"><div>ok</div>')
    '<div>ok</div>'
    """
    text = "".join(html) if isinstance(html, list) else html
    return _EXTERNAL_STYLESHEET.sub("", text)


def _is_figure(output) -> bool:
    return "image/png" in output.get("data", {}) or "image/svg+xml" in output.get("data", {})


def widget_note(controls: list[str], buttons: list[str], figure: bool) -> str:
    """The HTML note that stands for a widget's view on a static page.

    >>> print(widget_note(["clusters k"], [], figure=True))  # doctest: +NORMALIZE_WHITESPACE
    <p class="widget-note"><strong>Interactive:</strong> in a running notebook, its controls
    (<em>clusters k</em>) redraw the figure below; here it is drawn once, at the starting
    values.</p>
    """
    named = ", ".join(f"<em>{escape(c)}</em>" for c in controls)
    what = f"its controls ({named})" if named else "its controls"
    if figure:
        text = f"in a running notebook, {what} redraw the figure below; here it is drawn once, "
        text += "at the starting values."
    elif buttons:
        pressed = " or ".join(f"<em>{escape(b)}</em>" for b in buttons)
        text = f"in a running notebook, {what} run when you press {pressed}, and the result "
        text += "appears here; on this page nothing was pressed, so nothing is shown."
    else:
        text = f"in a running notebook, {what} change what this cell shows; on this page "
        text += "nothing is shown."
    return f'<p class="{WIDGET_NOTE_CLASS}"><strong>Interactive:</strong> {text}</p>'


def _solution_cells(cell) -> list:
    """An exercise cell as the page shows it: the learner's edition of the cell (its solution
    replaced by the stub of ``python -m dqn_lessons exercises``), then the teacher's cell with
    its outputs, collapsed behind a "Solution" toggle (MyST-NB's ``hide-cell``)."""
    from .editions import CODE_STUB, clear_solutions, is_solution_cell

    stub, regions = clear_solutions(cell.source)
    if not regions:
        if not is_solution_cell(cell):
            return [cell]
        stub = CODE_STUB  # nbgrader replaces a solution cell without markers whole
    learner = nbformat.v4.new_code_cell(stub)
    learner.metadata["tags"] = ["exercise"]
    cell.metadata["tags"] = [*cell.metadata.get("tags", []), "hide-cell", "solution"]
    cell.metadata["mystnb"] = {
        "code_prompt_show": SOLUTION_PROMPT,
        "code_prompt_hide": f"Hide the {SOLUTION_PROMPT.lower()}",
    }
    return [learner, cell]


_INLINE_MATHS = re.compile(r"(?<![\\$])\$(?!\$)(.+?)(?<![\\$])\$")


def _table_maths(markdown: str) -> str:
    r"""A pipe table's row with ``|`` inside inline maths (``$|\delta|$``), as JupyterLab
    renders it: there the maths is set aside before the table is parsed, in MyST the ``|``
    would end the cell. Inside the maths of a table row, ``|`` becomes ``\vert``.

    >>> print(_table_maths("| TD error $|\\delta|$ | b |\nnot a row: $|x|$"))
    | TD error $\vert \delta\vert $ | b |
    not a row: $|x|$
    """
    lines = markdown.split("\n")
    for i, line in enumerate(lines):
        if line.lstrip().startswith("|") and "$" in line:
            lines[i] = _INLINE_MATHS.sub(
                lambda m: "$" + m.group(1).replace("|", "\\vert ") + "$", line
            )
    return "\n".join(lines)


def prepare_page(nb):
    """A copy of a lesson (with its outputs) ready for a static page.

    * Each widget view (which needs a live kernel) becomes one note per cell, placed just
      above the figure the widget drew (:func:`widget_note`); a cell whose widgets have no
      control (a bare Output widget) or are a progress bar gets no note.
    * Each exercise cell is shown as the learner gets it, its solution behind a toggle
      (:func:`_solution_cells`).
    * In a pipe table's row, ``|`` inside inline maths becomes ``\\vert`` (:func:`_table_maths`);
      links to ``../docs/`` point at the site's copies of those pages (:func:`_docs_links`).
    * The saved widget state is dropped, so the page loads no widget library; HTML outputs
      lose their links to external stylesheets (:func:`_local_html`).

    Everything else (figures, text, tables) is kept as executed.
    """
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    widgets = nb.metadata.pop("widgets", {})
    state = widgets.get(WIDGET_STATE, {}).get("state", {})
    cells = []
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            cell.source = _docs_links(_table_maths(cell.source))
        if cell.cell_type != "code":
            cells.append(cell)
            continue
        outputs, controls, buttons, seen_widget = [], [], [], False
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            if "text/html" in data:
                data["text/html"] = _local_html(data["text/html"])
            if WIDGET_VIEW not in data:
                outputs.append(output)
                continue
            models = _widget_tree(state, data[WIDGET_VIEW].get("model_id", ""))
            if _is_progress_bar(models):
                continue  # a progress bar (tqdm): finished, nothing to show on a page
            controls += [c for c in _controls(models) if c not in controls]
            buttons += [b for b in _buttons(models) if b not in buttons]
            seen_widget = True
        if seen_widget and controls:
            figure = next((i for i, o in enumerate(outputs) if _is_figure(o)), None)
            html = widget_note(controls, buttons, figure is not None)
            note = nbformat.v4.new_output(
                "display_data", data={"text/html": html, "text/plain": "[interactive cell]"}
            )
            outputs.insert(len(outputs) if figure is None else figure, note)
        cell.outputs = outputs
        cells.extend(_solution_cells(cell))
    nb.cells = cells
    return nb


def _title(nb, fallback: str) -> str:
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("# "):
                    return line[2:].strip()
    return fallback


SPHINX_CONF = """\
# Generated by dqn_lessons.site: the course site's Sphinx configuration.
project = "dqn_lessons"
html_title = "Deep Q-Networks and experience diversity"
extensions = ["myst_nb", "sphinx.ext.mathjax"]
myst_enable_extensions = ["dollarmath", "amsmath", "html_image"]
myst_heading_anchors = 3
# no window.MathJax (MathJax 3 options) before MathJax 2 loads: it would replace ?config=
myst_update_mathjax = False
nb_execution_mode = "off"  # executed beforehand by dqn_lessons.site (HeadlessClient, cached)
nb_merge_streams = True
# display(Markdown(...)) outputs (lessons 08-10's tables) parsed as MyST, as markdown cells are:
# CommonMark, MyST-NB's default, has no tables
nb_render_markdown_format = "myst"
html_theme = "sphinx_book_theme"
html_theme_options = {
    "show_toc_level": 2,
    "use_download_button": False,
    # no "By <author>" line: the footer would print "Author name not set"
    "footer_content_items": [],
}
# one search box: the header's search button (also there on a phone), not a second one in the
# sidebar
html_sidebars = {"**": ["navbar-logo.html", "sbt-sidebar-nav.html"]}
html_static_path = ["_static"]
html_css_files = ["course.css"]
html_js_files = ["course.js"]
html_favicon = "_static/favicon.svg"
html_last_updated_fmt = None
# the pages only: no copy of each notebook's source (_sources/), no "show source" link
html_copy_source = False
html_show_sourcelink = False
# MathJax 2 from jupyter-server-mathjax, copied into _static: no CDN. Its one combined
# configuration (TeX in, HTML-CSS out) and its one web font, STIX-Web, as the classic notebook
# configured them
mathjax_path = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full"
mathjax2_config = {
    # MyST writes its maths as \\( \\) and \\[ \\]; the dollars are for maths inside raw HTML
    # (a <details> answer), which MyST passes through and JupyterLab typesets: pre and code are
    # skipped (MathJax's default skipTags), \\$ is a dollar sign
    "tex2jax": {
        "inlineMath": [["\\\\(", "\\\\)"], ["$", "$"]],
        "displayMath": [["\\\\[", "\\\\]"], ["$$", "$$"]],
        "processEscapes": True,
        "processRefs": False,
        "processEnvironments": False,
    },
    "HTML-CSS": {
        "availableFonts": [],
        "preferredFont": None,
        "webFont": "STIX-Web",
        "imageFont": None,
    },
    "showMathMenu": False,
    "messageStyle": "none",
}
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
suppress_warnings = ["myst.header", "misc.highlighting_failure"]
"""

COURSE_CSS = f"""\
/* the widget notes and the note on a stale execution */
p.{WIDGET_NOTE_CLASS} {{ font-style: italic; border-left: 3px solid #4c72b0; padding-left: .6em; }}
/* display maths scrolls inside its box when wider than the page (the theme clips div.math
   for MathJax 3 output; the site typesets with MathJax 2), inline maths stays in its line */
div.math {{ display: block; overflow-x: auto; overflow-y: hidden; max-width: 100%; }}
span.math {{ display: inline; overflow: visible; }}
/* MathJax's hidden MathML for screen readers names the TeX web fonts (MathJax_AMS for \\mathbb),
   which jupyter-server-mathjax does not ship: a 404 on every page with a blackboard letter */
span.MJX_Assistive_MathML [mathvariant] {{ font-family: inherit !important; }}
/* an inline formula wider than its line (on a phone) scrolls in a box of its own (course.js) */
.MathJax.wide-inline {{
  display: inline-block; max-width: 100%; overflow-x: auto; overflow-y: hidden;
  vertical-align: middle;
}}
/* long inline code (a call with its arguments) wraps instead of widening a phone's page */
article code.literal, article code.literal span.pre {{
  overflow-wrap: anywhere; white-space: normal;
}}
"""

# pydata-sphinx-theme 0.17-0.20 adds a primary-sidebar toggle of its own to the header and
# hooks its dialog only to the first `.primary-toggle` of the page (document.querySelector,
# pydata/pydata-sphinx-theme#2451): the Book Theme's visible toggle (and the "On this page"
# one) opened nothing. A click on any other toggle is passed to the first, which opens the
# sidebar on a narrow screen (pydata's dialog) and collapses it on a wide one (the Book Theme).
#
# An inline formula cannot break across lines: one wider than its paragraph (a phone) gets the
# class wide-inline (course.css: a box that scrolls) once MathJax has typeset the page.
COURSE_JS = """\
function typesetWidth(formula) {  // MathJax 2's boxes can be wider than the span.math they sit in
  const left = formula.getBoundingClientRect().left;
  let right = formula.getBoundingClientRect().right;
  for (const box of formula.querySelectorAll("nobr > span, nobr > span > span")) {
    right = Math.max(right, box.getBoundingClientRect().right);
  }
  return right - left;
}
function markWideInlineMaths() {
  for (const formula of document.querySelectorAll("span.math .MathJax")) {
    const line = formula.closest("p, li, td, th, dd, div") || document.body;
    formula.classList.remove("wide-inline");
    const wide = typesetWidth(formula) > line.clientWidth;
    formula.classList.toggle("wide-inline", wide);
  }
}
window.addEventListener("load", () => {
  if (window.MathJax && MathJax.Hub) {
    MathJax.Hub.Register.StartupHook("End", markWideInlineMaths);
    window.addEventListener("resize", () => MathJax.Hub.Queue(markWideInlineMaths));
  }
});
document.addEventListener("DOMContentLoaded", () => {
  for (const kind of [".primary-toggle", ".secondary-toggle"]) {
    const [first, ...others] = document.querySelectorAll(kind);
    for (const other of others) {
      other.addEventListener("click", (event) => {
        event.preventDefault();
        event.stopPropagation();
        first.click();
      });
    }
  }
});
"""

FAVICON = (
    '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 16 16">'
    '<rect width="16" height="16" rx="3" fill="#4c72b0"/>'
    '<text x="8" y="12" font-size="10" text-anchor="middle" fill="#fff" '
    'font-family="sans-serif">Q</text></svg>\n'
)


def _index(titles: list[tuple[str, str]], quick: bool, docs: list[tuple[str, str]] = ()) -> str:
    rows = "\n".join(f"{i + 1}. [{title}]({stem}.ipynb)" for i, (stem, title) in enumerate(titles))
    references = "\n".join(f"- [{title}](docs/{stem}.md)" for stem, title in docs)
    budget = (
        "These pages were executed in **quick mode** (small budgets: a smoke build)."
        if quick
        else "Every lesson was executed at its **full budget**; each figure is the one a learner "
        "gets running the notebook on a laptop CPU."
    )
    return f"""# Deep Q-Networks and experience diversity

A course from the Bellman equation and tabular Q-learning to a Deep Q-Network on CartPole,
then through the replay-memory ideas of *Experience Diversity in Deep Q Networks*
(modified ε-greedy, quantile sampling, cluster memory, distance-weighted cluster sampling),
ending with an honest, seeded reproduction of the paper's comparison.

{budget} The controls of the interactive cells need a running kernel: open the notebooks in
JupyterLab (`jupyter lab notebooks/`) to move them. Each exercise shows the cell you write,
with the course's solution behind its "Solution" toggle. A lesson executed at an earlier
commit than the one its page shows says so at its top.

## Lessons

{rows}

```{{toctree}}
:hidden:
:maxdepth: 1

{chr(10).join(stem + ".ipynb" for stem, _ in titles)}
```

## Reference

{references}

```{{toctree}}
:hidden:
:maxdepth: 1
:caption: Reference

{chr(10).join("docs/" + stem + ".md" for stem, _ in docs)}
```
"""


DOCS = ROOT / "docs"
_DOCS_LINK = re.compile(r"\]\(\.\./docs/([A-Za-z0-9_.-]+\.md)")


def _docs_links(markdown: str) -> str:
    """A lesson's links to the course's reference pages (``../docs/notation.md``) pointed at
    their copies in the site (``docs/notation.md``).

    >>> _docs_links("the [notation](../docs/notation.md) table")
    'the [notation](docs/notation.md) table'
    """
    return _DOCS_LINK.sub(r"](docs/\1", markdown)


def _copy_docs(source: Path) -> list[tuple[str, str]]:
    """The reference pages of ``docs/`` (markdown) copied into the site's source; their stems
    and titles."""
    found = []
    for page in sorted(DOCS.glob("*.md")) if DOCS.is_dir() else []:
        (source / "docs").mkdir(exist_ok=True)
        text = page.read_text(encoding="utf-8")
        shutil.copy(page, source / "docs" / page.name)
        title = next((ln[2:].strip() for ln in text.splitlines() if ln.startswith("# ")), page.stem)
        found.append((page.stem, title))
    return found


def _mathjax_folder() -> Path:
    try:
        import jupyter_server_mathjax
    except ImportError as error:  # pragma: no cover - pinned in environment.txt
        raise SiteError("the site needs jupyter-server-mathjax (environment.txt)") from error
    return Path(jupyter_server_mathjax.__file__).parent / "static"


def render(executions: list[Execution], out: Path, quick: bool, log=print) -> Path:
    """Write the Sphinx source of the site into ``out/source`` and render it to ``out/html``
    (Sphinx's doctrees in ``out/doctrees``, outside the site); the entry page."""
    source, html, doctrees = out / "source", out / "html", out / "doctrees"
    if source.exists():
        shutil.rmtree(source)
    (source / "_static").mkdir(parents=True)
    titles = []
    for execution in executions:
        lesson = execution.source or execution.path
        if lesson is None:
            raise SiteError(f"{execution.name}: neither the lesson nor an executed copy")
        nb = prepare_page(page_notebook(lesson, execution) if execution.source else _read(lesson))
        stem = Path(execution.name).stem
        titles.append((stem, _title(nb, stem)))
        nbformat.write(nb, source / execution.name)
    docs = _copy_docs(source)
    (source / "index.md").write_text(_index(titles, quick, docs), encoding="utf-8")
    (source / "conf.py").write_text(SPHINX_CONF, encoding="utf-8")
    (source / "_static" / "course.css").write_text(COURSE_CSS, encoding="utf-8")
    (source / "_static" / "course.js").write_text(COURSE_JS, encoding="utf-8")
    (source / "_static" / "favicon.svg").write_text(FAVICON, encoding="utf-8")
    shutil.copytree(_mathjax_folder(), source / "_static" / "mathjax")
    command = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-E"]
    command += ["-d", str(doctrees), str(source), str(html)]
    log("rendering: " + " ".join(command[2:]))
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise SiteError(f"sphinx-build failed ({done.returncode}):\n{done.stderr[-4000:]}")
    sources = html / "_sources"  # left empty by html_copy_source = False
    if sources.is_dir() and not any(sources.iterdir()):
        sources.rmdir()
    warnings = [line for line in done.stderr.splitlines() if "WARNING" in line]
    for line in warnings:
        log(f"  sphinx: {line}")
    return html / "index.html"


def _read(path: Path):
    return nbformat.read(path, as_version=4)


@dataclass(frozen=True)
class SiteReport:
    entry: Path
    executions: list[Execution]
    seconds: float

    def summary(self) -> str:
        ran = [e for e in self.executions if not e.reused]
        stale = [e.name for e in self.executions if e.stale]
        lines = [
            f"{e.name}: {e.status}" + (f" ({e.seconds:.0f} s to execute)" if e.path else "")
            for e in self.executions
        ]
        lines.append(
            f"site: {len(self.executions)} lessons ({len(ran)} executed now, "
            f"{len(self.executions) - len(ran)} from their copies, {len(stale)} of them stale "
            f"or missing) in {self.seconds:.0f} s; open {self.entry}"
        )
        return "\n".join(lines)


def build_site(
    out: Path = Path("_site"),
    source: Path = ROOT / "notebooks",
    cache: Path | None = None,
    quick: bool = False,
    force: bool = False,
    command: str = "",
    log=print,
    refresh: bool = False,
) -> SiteReport:
    """Render the site into ``out`` from the executed copies in ``cache`` (executing first the
    stale and missing lessons with ``refresh``, every lesson with ``force``)."""
    start = time.perf_counter()
    cache = cache if cache is not None else ROOT / (QUICK_CACHE if quick else FULL_CACHE)
    executions = execute_lessons(
        source, cache, quick, force=force, command=command, log=log, refresh=refresh
    )
    entry = render(executions, Path(out), quick, log=log)
    return SiteReport(entry, executions, time.perf_counter() - start)


def site_command(args, command: str) -> int:
    try:
        report = build_site(
            out=args.out,
            source=args.src,
            cache=args.cache,
            quick=args.quick,
            force=args.force,
            command=command,
            refresh=getattr(args, "refresh", False),
        )
    except SiteError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(report.summary())
    return 0
