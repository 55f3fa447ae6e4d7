"""The course as a static site: every lesson executed, rendered with its figures and maths.

Notebooks are committed without outputs, so a reader on a code host sees no figure. This module
executes them and renders them as HTML pages, in the order of the course::

    python -m dqn_lessons site              # full budget; opens at _site/html/index.html
    python -m dqn_lessons site --quick      # quick mode (DQN_LESSONS_QUICK=1): a smoke build

Three steps:

1. **Execute** each lesson of ``notebooks/`` with :class:`dqn_lessons._execution.HeadlessClient`
   (nbclient without the Output-widget mimic that could stall a widget cell, jupyter/nbclient#312;
   what an ``interact`` draws lands in the cell's outputs). Executions are cached: an executed
   copy is reused while its *key* is unchanged, a hash of the notebook, of the package's
   source, of the shipped results (for lessons 08–10, which read them) and of the budget
   (full or quick). The
   full-budget cache is ``site/executed/`` (committed: the site builds in a minute from a
   clone, and the code host shows the executed lessons); the quick one is under ``build/``. A
   lesson whose execution raised is not cached and fails the build, naming the cell.
2. **Prepare** each page: a widget's view, which needs a kernel, becomes a line saying which
   controls move the figure below it in a running notebook; the saved widget state is dropped.
3. **Render** with Sphinx, `MyST-NB <https://myst-nb.readthedocs.io>`_ (no execution of its own)
   and the Sphinx Book Theme. The maths is typeset by a local copy of MathJax
   (``jupyter-server-mathjax``): the pages load nothing from the network.

Jupyter Book 2 was the first choice; its builder needs Node >= 22 and downloads its theme from
api.mystmd.org, which a machine with only the package registries (CI's) cannot reach.
"""

from __future__ import annotations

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
from pathlib import Path

import nbformat

__all__ = [
    "Execution",
    "SiteError",
    "build_site",
    "execute_lessons",
    "execution_key",
    "lessons",
    "prepare_page",
]

ROOT = Path(__file__).resolve().parent.parent
FULL_CACHE = Path("site") / "executed"
QUICK_CACHE = Path("build") / "site-executions-quick"
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
WIDGET_NOTE_CLASS = "widget-note"
CELL_TIMEOUT = 1800  # seconds per cell at full budget (lesson 03 trains a DQN in one cell)


class SiteError(RuntimeError):
    """A lesson could not be executed, or the site could not be rendered."""


@dataclass(frozen=True)
class Execution:
    """One executed lesson: where its executed copy is, its key, and how it was obtained."""

    name: str
    path: Path
    key: str
    seconds: float
    reused: bool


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


def execution_key(notebook: Path, quick: bool, root: Path = ROOT) -> str:
    """What an execution of ``notebook`` depends on, hashed: the notebook's cells, the package's
    source, the shipped results (for a lesson whose code reads them) and the budget.

    >>> key = execution_key(ROOT / "notebooks" / "01_bellman_value_iteration.ipynb", quick=True)
    >>> key == execution_key(ROOT / "notebooks" / "01_bellman_value_iteration.ipynb", quick=False)
    False
    """
    digest = hashlib.sha256(b"quick" if quick else b"full")
    nb = nbformat.read(notebook, as_version=4)
    # the cells as written (not the cell ids, not nbformat's minor version, not the outputs)
    cells = [[c.cell_type, c.source, sorted(c.metadata.get("tags", []))] for c in nb.cells]
    digest.update(json.dumps(cells, ensure_ascii=False).encode())
    files = _tree_files(root / "dqn_lessons", (".py",))
    if reads_results(nb):  # lessons 08–10 read the shipped runs
        files += _tree_files(root / "results", (".json",))  # the runs, not their READMEs
    for path in files:
        if path.name == "site.py" and path.parent.name == "dqn_lessons":
            continue  # the site's own code does not change what a lesson computes
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _manifest_path(executed: Path) -> Path:
    return executed.with_suffix(".json")


def cached(notebook: Path, cache: Path, key: str) -> Path | None:
    """The executed copy of ``notebook`` in ``cache`` if it was made under ``key``."""
    executed = cache / notebook.name
    manifest = _manifest_path(executed)
    if not (executed.exists() and manifest.exists()):
        return None
    try:
        if json.loads(manifest.read_text())["key"] != key:
            return None
    except (json.JSONDecodeError, KeyError):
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
    manifest = {
        "notebook": notebook.name,
        "key": key,
        "seconds": round(seconds, 1),
        "command": command,
        "commit": commit,
        "git_clean": clean,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    _write_atomically(_manifest_path(executed), json.dumps(manifest, indent=1) + "\n")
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
) -> list[Execution]:
    """Every lesson of ``source`` executed: from ``cache`` when its key matches, else now (and
    stored in ``cache``). A failing lesson raises :class:`SiteError` after the others ran."""
    done, failures = [], []
    for notebook in lessons(source):
        key = execution_key(notebook, quick)
        hit = None if force else cached(notebook, cache, key)
        if hit is not None:
            seconds = json.loads(_manifest_path(hit).read_text()).get("seconds", 0.0)
            done.append(Execution(notebook.name, hit, key, float(seconds), reused=True))
            log(f"{notebook.name}: unchanged, executed copy reused ({hit})")
            continue
        log(f"{notebook.name}: executing ({'quick' if quick else 'full budget'}) ...")
        try:
            nb, seconds = execute(notebook, quick)
            path = store(nb, notebook, cache, key, seconds, command)
        except Exception as error:  # a cell error, a timeout: report it, go on with the rest
            failures.append(f"{notebook.name}: {type(error).__name__}: {error}"[:2000])
            log(f"{notebook.name}: FAILED ({type(error).__name__})")
            continue
        done.append(Execution(notebook.name, path, key, seconds, reused=False))
        log(f"{notebook.name}: executed in {seconds:.0f} s")
    if failures:
        raise SiteError("lessons that did not execute:\n" + "\n".join(failures))
    return done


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


def prepare_page(nb):
    """A copy of an executed notebook ready for a static page.

    Each widget view (which needs a live kernel) becomes a line naming the controls that move
    what follows it in a running notebook (a progress bar is dropped); the saved widget state
    is dropped, so the page loads no widget library; HTML outputs lose their links to external
    stylesheets (:func:`_local_html`). Everything else (figures, text, tables) is kept as executed.
    """
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    widgets = nb.metadata.pop("widgets", {})
    state = widgets.get(WIDGET_STATE, {}).get("state", {})
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        outputs = []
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
            named = ", ".join(f"<em>{c}</em>" for c in _controls(models))
            what = f"its controls ({named})" if named else "its controls"
            html = (
                f'<p class="{WIDGET_NOTE_CLASS}">&#127899; An interactive cell: in a running '
                f"notebook {what} move what is shown below. Here it is shown once, at the "
                f"starting values.</p>"
            )
            outputs.append(
                nbformat.v4.new_output(
                    "display_data", data={"text/html": html, "text/plain": "[interactive cell]"}
                )
            )
        cell.outputs = outputs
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
html_theme = "sphinx_book_theme"
html_theme_options = {{"show_toc_level": 2, "use_download_button": False}}
html_static_path = ["_static"]
html_css_files = ["course.css"]
html_last_updated_fmt = None
# MathJax 2 from jupyter-server-mathjax, copied into _static: no CDN. Its one combined
# configuration (TeX in, HTML-CSS out) and its one web font, STIX-Web, as the classic notebook
# configured them
mathjax_path = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full"
mathjax2_config = {{
    "tex2jax": {{
        "inlineMath": [["\\\\(", "\\\\)"]],
        "displayMath": [["\\\\[", "\\\\]"]],
        "processRefs": False,
        "processEnvironments": False,
    }},
    "HTML-CSS": {{
        "availableFonts": [],
        "preferredFont": None,
        "webFont": "STIX-Web",
        "imageFont": None,
    }},
    "showMathMenu": False,
    "messageStyle": "none",
}}
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
suppress_warnings = ["myst.header", "misc.highlighting_failure"]
"""

COURSE_CSS = f"""\
p.{WIDGET_NOTE_CLASS} {{ font-style: italic; border-left: 3px solid #4c72b0; padding-left: .6em; }}
"""


def _index(titles: list[tuple[str, str]], quick: bool) -> str:
    rows = "\n".join(f"{i + 1}. [{title}]({stem}.ipynb)" for i, (stem, title) in enumerate(titles))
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
JupyterLab (`jupyter lab notebooks/`) to move them.

## Lessons

{rows}

```{{toctree}}
:hidden:
:maxdepth: 1

{chr(10).join(stem + ".ipynb" for stem, _ in titles)}
```
"""


def _mathjax_folder() -> Path:
    try:
        import jupyter_server_mathjax
    except ImportError as error:  # pragma: no cover - pinned in environment.txt
        raise SiteError("the site needs jupyter-server-mathjax (environment.txt)") from error
    return Path(jupyter_server_mathjax.__file__).parent / "static"


def render(executions: list[Execution], out: Path, quick: bool, log=print) -> Path:
    """Write the Sphinx source of the site into ``out/source`` and render it to ``out/html``;
    the entry page."""
    source, html = out / "source", out / "html"
    if source.exists():
        shutil.rmtree(source)
    (source / "_static").mkdir(parents=True)
    titles = []
    for execution in executions:
        nb = prepare_page(nbformat.read(execution.path, as_version=4))
        titles.append((execution.path.stem, _title(nb, execution.path.stem)))
        nbformat.write(nb, source / execution.name)
    (source / "index.md").write_text(_index(titles, quick), encoding="utf-8")
    (source / "conf.py").write_text(SPHINX_CONF.format(), encoding="utf-8")
    (source / "_static" / "course.css").write_text(COURSE_CSS, encoding="utf-8")
    shutil.copytree(_mathjax_folder(), source / "_static" / "mathjax")
    command = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-E", str(source), str(html)]
    log("rendering: " + " ".join(command[2:]))
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise SiteError(f"sphinx-build failed ({done.returncode}):\n{done.stderr[-4000:]}")
    warnings = [line for line in done.stderr.splitlines() if "WARNING" in line]
    for line in warnings:
        log(f"  sphinx: {line}")
    return html / "index.html"


@dataclass(frozen=True)
class SiteReport:
    entry: Path
    executions: list[Execution]
    seconds: float

    def summary(self) -> str:
        ran = [e for e in self.executions if not e.reused]
        lines = [
            f"{e.name}: {'reused' if e.reused else 'executed'} ({e.seconds:.0f} s to execute)"
            for e in self.executions
        ]
        lines.append(
            f"site: {len(self.executions)} lessons ({len(ran)} executed now, "
            f"{len(self.executions) - len(ran)} reused) in {self.seconds:.0f} s; "
            f"open {self.entry}"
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
) -> SiteReport:
    """Execute (or reuse) every lesson, then render the site into ``out``."""
    start = time.perf_counter()
    cache = cache if cache is not None else ROOT / (QUICK_CACHE if quick else FULL_CACHE)
    executions = execute_lessons(source, cache, quick, force=force, command=command, log=log)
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
        )
    except SiteError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(report.summary())
    return 0
