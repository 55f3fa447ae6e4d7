"""Lessons driven in a real browser: Voila serves 06 and 07, JupyterLab runs 07; headless Chromium.

A Voila server (127.0.0.1, a free port, a random token, quick mode) renders each lesson; Debian's
``chromium``, launched through the ``playwright`` package (never ``playwright install``), waits
for the page to finish executing, moves the cluster-count slider with the keyboard (one step
right, Home = k = 1, End = the maximum) and picks every other option of the weighting dropdown.
After each move the figure (the ``<img>`` in the widget's output) must change and no traceback
may appear. Screenshots go to the test's tmp_path; the server (and its kernels) is always
stopped. ``test_harness_on_a_tiny_notebook`` runs the same driver on a notebook of its own, so a
failure there points at the harness (Voila, Chromium, Playwright), not at a lesson.

``test_lesson_07_in_jupyterlab`` starts JupyterLab the same way (fresh settings: no notebook
windowing, no news pop-up; ``--allow-root`` as root) on a copy of lesson 07, runs every cell through
the UI (Run → Run All Cells), waits until every cell has its execution count and the kernel is idle,
then clicks the cluster-count slider's track at its maximum and minimum and picks every other
weighting: each time the interact's output must show exactly one figure, a new one, and no cell
a traceback.

Skipped, with the reason, only when no Chromium executable can be found.
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

import nbformat
import pytest

pytestmark = pytest.mark.browser

ROOT = pathlib.Path(__file__).parent.parent
NOTEBOOKS = ROOT / "notebooks"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
SERVER_SECONDS = 120  # for Voila to answer HTTP
PAGE_SECONDS = 300  # for a lesson to execute top to bottom (quick mode, a loaded machine)
ANSWER_SECONDS = 60  # for one widget move to show its new figure
SLIDER_LABEL = "clusters k"
DROPDOWN_LABEL = "weighting"
TRACEBACK_WORDS = ("Traceback", "Error")


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (Voila starts its kernels in sessions of their own)."""
    found, stack = [], [pid]
    while stack:
        parent = stack.pop()
        try:
            text = pathlib.Path(f"/proc/{parent}/task/{parent}/children").read_text()
        except OSError:
            continue
        children = [int(child) for child in text.split()]
        found += children
        stack += children
    return found


def stop(process: subprocess.Popen) -> None:
    """Stop Voila's process group and whatever it started, politely then by force."""
    below = descendants(process.pid)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGTERM)
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=20)
    for pid in below:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


@contextlib.contextmanager
def voila_server(root: pathlib.Path, log_path: pathlib.Path):
    """Serve the notebooks under ``root``; yield ``url(name)`` of a notebook's dashboard."""
    port, token = free_port(), secrets.token_urlsafe(16)
    env = dict(os.environ, DQN_LESSONS_QUICK="1", SDL_VIDEODRIVER="dummy")
    # Voila through dqn_lessons._execution: the same Voila, with nbclient's Output-widget mimic
    # made safe (its shell messages could leave an interact cell waiting forever for its reply,
    # jupyter/nbclient#312). Voila needs the mimic: the page shows an Output widget's outputs
    # from the kernel's state, which the mimic fills while the notebook executes.
    command = [
        sys.executable, "-m", "dqn_lessons._execution", "voila", str(root),
        "--no-browser",
        f"--port={port}",
        "--Voila.ip=127.0.0.1",
        f"--token={token}",
        "--show_tracebacks=True",
        "--NotebookClient.timeout=900",
    ]  # fmt: skip
    with open(log_path, "wb") as log:
        process = subprocess.Popen(
            command, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + SERVER_SECONDS
        while True:
            if process.poll() is not None:
                pytest.fail(f"voila exited with {process.returncode}:\n{log_path.read_text()}")
            try:
                with urllib.request.urlopen(f"{base}/?token={token}", timeout=10) as answer:
                    if answer.status == 200:
                        break
            except (urllib.error.URLError, OSError):
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"voila did not answer in {SERVER_SECONDS} s:\n{log_path.read_text()}")
            time.sleep(0.5)
        yield lambda name: f"{base}/voila/render/{name}?token={token}"
    finally:
        stop(process)


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.skip("no chromium executable on PATH (Debian: apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


@pytest.fixture(scope="module")
def lessons_server(tmp_path_factory):
    log = tmp_path_factory.mktemp("voila") / "voila.log"
    with voila_server(NOTEBOOKS, log) as url:
        yield url


def figure_of(output) -> str:
    """The ``src`` of the figure in a widget output ("" while it is being redrawn)."""
    images = output.locator("img")
    return images.first.get_attribute("src") or "" if images.count() else ""


def check_no_traceback(page, output, what: str) -> None:
    shown = output.inner_text()
    for word in TRACEBACK_WORDS:
        assert word not in shown, f"{what}: the widget output shows {word!r}:\n{shown[-3000:]}"
    assert "Traceback" not in page.locator("body").inner_text(), f"{what}: a traceback on the page"


def wait_for_new_figure(page, output, before: str, what: str) -> str:
    deadline = time.monotonic() + ANSWER_SECONDS
    while time.monotonic() < deadline:
        now = figure_of(output)
        if now and now != before:
            check_no_traceback(page, output, what)
            return now
        check_no_traceback(page, output, what)
        page.wait_for_timeout(250)
    pytest.fail(f"{what}: the figure did not change within {ANSWER_SECONDS} s")


def drive(browser, url: str, shots: pathlib.Path, stem: str, dropdown: bool) -> list[str]:
    """Open a dashboard, move the slider (and the dropdown); return what was done and timed."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page_errors = []
    page.on("pageerror", lambda error: page_errors.append(str(error)))
    done = []
    try:
        start = time.monotonic()
        page.goto(url, timeout=PAGE_SECONDS * 1000, wait_until="load")
        page.wait_for_selector("#loading", state="hidden", timeout=PAGE_SECONDS * 1000)
        label = page.locator(".widget-label", has_text=SLIDER_LABEL)
        interact = page.locator(".widget-interact", has=label).first
        interact.locator(".widget-output img").first.wait_for(timeout=PAGE_SECONDS * 1000)
        done.append(f"{stem}: page executed in {time.monotonic() - start:.0f} s")
        output = interact.locator(".widget-output").first
        check_no_traceback(page, output, f"{stem} after loading")
        figure = figure_of(output)
        interact.scroll_into_view_if_needed()
        interact.screenshot(path=shots / f"{stem}_0_loaded.png")

        handle = interact.locator(".noUi-handle").first
        moves = [("ArrowRight", None), ("Home", "aria-valuemin"), ("End", "aria-valuemax")]
        for number, (key, expected) in enumerate(moves, start=1):
            before_value = handle.get_attribute("aria-valuenow")
            handle.focus()
            moved = time.monotonic()
            page.keyboard.press(key)
            what = f"{stem}: slider {key} from k = {before_value}"
            figure = wait_for_new_figure(page, output, figure, what)
            value = handle.get_attribute("aria-valuenow")
            if expected:
                assert float(value) == float(handle.get_attribute(expected)), what
            done.append(f"{what} to {value}: new figure in {time.monotonic() - moved:.2f} s")
            interact.screenshot(path=shots / f"{stem}_{number}_k{float(value):.0f}.png")

        if dropdown:
            select = interact.locator(".widget-dropdown select").first
            options = select.locator("option").all_inner_texts()
            current = select.evaluate("element => element.selectedOptions[0].text")
            for option in [o for o in options if o != current] + [current]:
                moved = time.monotonic()
                select.select_option(label=option)
                what = f"{stem}: {DROPDOWN_LABEL} -> {option}"
                figure = wait_for_new_figure(page, output, figure, what)
                done.append(f"{what}: new figure in {time.monotonic() - moved:.2f} s")
                interact.screenshot(path=shots / f"{stem}_{DROPDOWN_LABEL}_{option}.png")
        interact.screenshot(path=shots / f"{stem}_demo.png")  # k at its maximum: for the README
        page.screenshot(path=shots / f"{stem}_page.png", full_page=True)
        assert not page_errors, f"{stem}: JavaScript errors: {page_errors}"
    except BaseException:
        with contextlib.suppress(Exception):
            page.screenshot(path=shots / f"{stem}_failure.png", full_page=True)
        raise
    finally:
        page.close()
    return done


TINY_NOTEBOOK = """\
%matplotlib inline
import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np


def show(n_clusters, weighting):
    fig, ax = plt.subplots(figsize=(4, 3))
    power = {"uniform": 0, "normalised": 1, "reciprocal": 2}[weighting]
    ax.bar(np.arange(n_clusters), np.arange(1, n_clusters + 1) ** power)
    ax.set_title(f"k = {n_clusters}, {weighting}")
    plt.show()


widgets.interact(
    show,
    n_clusters=widgets.IntSlider(value=3, min=1, max=8, description="clusters k",
                                 continuous_update=False),
    weighting=widgets.Dropdown(options=["uniform", "normalised", "reciprocal"],
                               value="normalised", description="weighting"),
);
"""


def test_harness_on_a_tiny_notebook(browser, tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nb.cells = [nbformat.v4.new_code_cell(TINY_NOTEBOOK)]
    served = tmp_path / "served"
    served.mkdir()
    nbformat.write(nb, served / "tiny.ipynb")
    with voila_server(served, tmp_path / "voila.log") as url:
        done = drive(browser, url("tiny.ipynb"), tmp_path, "tiny", dropdown=True)
    print("\n".join(done))


@pytest.mark.parametrize(
    ("stem", "dropdown"),
    [("06_cluster_memory", False), ("07_weighted_cluster_sampling", True)],
)
def test_lesson_in_browser(browser, lessons_server, tmp_path, stem, dropdown):
    done = drive(browser, lessons_server(f"{stem}.ipynb"), tmp_path, stem, dropdown)
    print("\n".join(done) + f"\nscreenshots: {tmp_path}")


# --- JupyterLab: the learner's front end -------------------------------------------------------

LAB_LESSON = "07_weighted_cluster_sampling.ipynb"
# Fresh user settings for the server under test: every cell in the DOM (no windowing, so every
# prompt and output can be read) and no news / update notifications over the notebook.
LAB_SETTINGS = {
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {
        "fetchNews": "false",
        "checkForUpdates": False,
    },
}


@contextlib.contextmanager
def jupyterlab_server(root: pathlib.Path, state: pathlib.Path):
    """JupyterLab on 127.0.0.1 (a free port, a random token, quick mode) serving ``root``;
    yield ``url(path)`` of a notebook opened in JupyterLab. Always stopped, kernels included."""
    port, token = free_port(), secrets.token_urlsafe(16)
    for name, settings in LAB_SETTINGS.items():
        path = state / "settings" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(settings))
    env = dict(
        os.environ,
        DQN_LESSONS_QUICK="1",
        SDL_VIDEODRIVER="dummy",
        JUPYTERLAB_SETTINGS_DIR=str(state / "settings"),
        JUPYTERLAB_WORKSPACES_DIR=str(state / "workspaces"),
        JUPYTER_RUNTIME_DIR=str(state / "runtime"),
    )
    command = [
        sys.executable, "-m", "jupyterlab", "--no-browser",
        "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={port}", "--ServerApp.port_retries=0",
        f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
    ]  # fmt: skip
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        command.append("--allow-root")
    log_path = state / "jupyterlab.log"
    with open(log_path, "wb") as log:
        process = subprocess.Popen(
            command, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + SERVER_SECONDS
        while True:
            if process.poll() is not None:
                pytest.fail(
                    f"jupyter lab exited with {process.returncode}:\n{log_path.read_text()}"
                )
            try:
                with urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=10) as r:
                    if r.status == 200:
                        break
            except (urllib.error.URLError, OSError):
                pass
            if time.monotonic() > deadline:
                pytest.fail(
                    f"jupyter lab did not answer in {SERVER_SECONDS} s:\n{log_path.read_text()}"
                )
            time.sleep(0.5)
        yield lambda name: f"{base}/lab/tree/{name}?token={token}"
    finally:
        stop(process)


_PROMPT = re.compile(r"^\[(\d+|\*| )\]:$")


def lab_cells_state(page) -> tuple[str, list[str]]:
    """The kernel's execution status and the input prompt of every code cell."""
    status = page.locator(".jp-NotebookPanel .jp-Notebook-ExecutionIndicator").first
    prompts = page.locator(".jp-NotebookPanel .jp-CodeCell .jp-InputArea-prompt")
    texts = [" ".join(t.split()) for t in prompts.all_text_contents()]
    return status.get_attribute("data-status") or "", texts


def wait_for_all_cells_run(page, seconds: float) -> str:
    """Wait until every code cell has an execution count and the kernel is idle (twice in a
    row, 1 s apart, so the gap between two queued cells does not count as done)."""
    deadline, settled = time.monotonic() + seconds, 0
    status, prompts = "", []
    while time.monotonic() < deadline:
        status, prompts = lab_cells_state(page)
        done = prompts and all(re.fullmatch(r"\[\d+\]:", p) for p in prompts)
        settled = settled + 1 if done and status == "idle" else 0
        if settled >= 2:
            return status
        page.wait_for_timeout(1000)
    pytest.fail(f"the notebook did not finish in {seconds} s: kernel {status!r}, prompts {prompts}")


def check_lab_outputs(page, what: str) -> None:
    outputs = page.locator(".jp-NotebookPanel .jp-OutputArea")
    shown = "\n".join(outputs.all_text_contents())
    assert "Traceback" not in shown, f"{what}: a cell shows a traceback:\n{shown[-3000:]}"
    errors = page.locator(".jp-NotebookPanel .jp-OutputArea-output[data-mime-type*='stderr']")
    for text in errors.all_text_contents():
        assert "Error" not in text, f"{what}: a cell shows an error:\n{text[-3000:]}"


def one_figure(output, what: str) -> str:
    """The interact's output holds exactly one figure (not a stale one beside the new): its src."""
    count = output.locator("img").count()
    assert count == 1, f"{what}: the interact's output shows {count} figures, not 1"
    return output.locator("img").first.get_attribute("src") or ""


def wait_for_new_lab_figure(page, output, before: str, what: str) -> str:
    deadline = time.monotonic() + ANSWER_SECONDS
    while time.monotonic() < deadline:
        images = output.locator("img")
        if images.count() == 1 and (images.first.get_attribute("src") or "") not in ("", before):
            page.wait_for_timeout(300)  # a second figure would show by now
            check_lab_outputs(page, what)
            return one_figure(output, what)
        page.wait_for_timeout(250)
    pytest.fail(f"{what}: the figure did not change within {ANSWER_SECONDS} s")


@pytest.fixture
def lab_root(tmp_path):
    root = tmp_path / "notebooks"
    root.mkdir()
    shutil.copy(NOTEBOOKS / LAB_LESSON, root / LAB_LESSON)
    return root


@pytest.mark.timeout(900)  # server + kernel start, Run All Cells, 4 moves; ~9 min at load 18
def test_lesson_07_in_jupyterlab(browser, lab_root, tmp_path):
    """Lesson 07 in JupyterLab: Run → Run All Cells, then the slider and the dropdown."""
    done = []
    with jupyterlab_server(lab_root, tmp_path) as url:
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page_errors = []
        page.on("pageerror", lambda error: page_errors.append(str(error)))
        try:
            start = time.monotonic()
            page.goto(url(LAB_LESSON), timeout=PAGE_SECONDS * 1000, wait_until="load")
            status = page.locator(".jp-NotebookPanel .jp-Notebook-ExecutionIndicator").first
            page.wait_for_function(
                "() => document.querySelector('.jp-NotebookPanel "
                ".jp-Notebook-ExecutionIndicator')?.dataset.status === 'idle'",
                timeout=PAGE_SECONDS * 1000,
            )
            done.append(f"JupyterLab opened {LAB_LESSON}, kernel idle in "
                        f"{time.monotonic() - start:.0f} s")  # fmt: skip
            page.locator(".jp-NotebookPanel .jp-Notebook").first.click()  # focus the notebook
            page.locator(".lm-MenuBar-item", has_text="Run").first.click()
            run_all = page.locator(".lm-Menu-itemLabel", has_text=re.compile(r"^Run All Cells$"))
            run_all.first.click()
            started = time.monotonic()
            wait_for_all_cells_run(page, PAGE_SECONDS)
            done.append(f"Run → Run All Cells: done, kernel {status.get_attribute('data-status')}"
                        f", in {time.monotonic() - started:.0f} s")  # fmt: skip
            check_lab_outputs(page, "after Run All Cells")

            label = page.locator(".widget-label", has_text=SLIDER_LABEL)
            interact = page.locator(".widget-interact", has=label).first
            output = interact.locator(".widget-output").first
            output.locator("img").first.wait_for(timeout=ANSWER_SECONDS * 1000)
            figure = one_figure(output, "after Run All Cells")
            interact.scroll_into_view_if_needed()
            interact.screenshot(path=tmp_path / "jupyterlab_07_loaded.png")

            # the slider: a click near each end of its track (noUiSlider moves the handle there)
            track = interact.locator(".noUi-target").first
            handle = interact.locator(".noUi-handle").first
            for side in ("max", "min"):
                before = handle.get_attribute("aria-valuenow")
                box = track.bounding_box()
                x = box["width"] - 2 if side == "max" else 2
                moved = time.monotonic()
                track.click(position={"x": x, "y": box["height"] / 2})
                what = f"slider from k = {before} to its {side}"
                figure = wait_for_new_lab_figure(page, output, figure, what)
                value = handle.get_attribute("aria-valuenow")
                assert float(value) == float(handle.get_attribute(f"aria-value{side}")), what
                done.append(f"{what} (k = {value}): new figure in {time.monotonic() - moved:.2f} s")
                interact.screenshot(path=tmp_path / f"jupyterlab_07_k{float(value):.0f}.png")

            select = interact.locator(".widget-dropdown select").first
            current = select.evaluate("element => element.selectedOptions[0].text")
            options = select.locator("option").all_inner_texts()
            for option in [o for o in options if o != current]:
                moved = time.monotonic()
                select.select_option(label=option)
                what = f"{DROPDOWN_LABEL} -> {option}"
                figure = wait_for_new_lab_figure(page, output, figure, what)
                done.append(f"{what}: new figure in {time.monotonic() - moved:.2f} s")
                interact.screenshot(path=tmp_path / f"jupyterlab_07_{option}.png")
            page.screenshot(path=tmp_path / "jupyterlab_07_page.png")
            assert not page_errors, f"JavaScript errors: {page_errors}"
        except BaseException:
            with contextlib.suppress(Exception):
                page.screenshot(path=tmp_path / "jupyterlab_07_failure.png", full_page=True)
            raise
        finally:
            page.close()
    print("\n".join(done) + f"\nscreenshots: {tmp_path}")
