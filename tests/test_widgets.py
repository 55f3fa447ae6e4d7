"""Every widget of every lesson, moved in a live kernel (nbmake only renders them).

Each lesson that uses ipywidgets is probed in the kernel nbmake executes it in: conftest.py
runs the code of tests/widget_probe.py as one more cell after the lesson's (quick mode, which
the kernel inherits from conftest.py), then :func:`check_probe` reads its report. Every value
widget wired to an ``interactive`` or with a callback of its own (``interactive_output``,
``observe``) is set to its minimum, a value between and its maximum (a dropdown: its options),
and each assignment must run the callback without an exception, show a figure and show
something different from the value before. A widget that fails fails the lesson's nbmake item,
with the widget, the value and what went wrong. Response times are measured and reported; a
move slower than a second is reported as a warning, not a failure (a timing target belongs in a
benchmark, not in a test that flakes on a loaded machine) — set ``DQN_LESSONS_WIDGET_SECONDS``
to make a budget fail. Buttons are clicked only where their work is cheap in quick mode
(``CLICK_BUTTONS``); elsewhere the report says it skipped them.

The measured times are written to ``build/widget-timings/<lesson>.json`` and printed (``pytest
-rA`` shows them). The tests in this file run the same probe and checks on small notebooks of
their own: a failure there points at the harness, and they show that the checks can fail.
"""

from __future__ import annotations

import json
import os
import pathlib
import time
import warnings

import nbformat
import pytest

from dqn_lessons._execution import HeadlessClient

MARKER = "@@WIDGET_PROBE@@"  # the probe's report line (tests/widget_probe.py)

ROOT = pathlib.Path(__file__).parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
PROBE = pathlib.Path(__file__).with_name("widget_probe.py")

# A widget should answer within a second for what it recomputes (issue 6). Slower moves are
# reported as warnings; with DQN_LESSONS_WIDGET_SECONDS set, a slower move fails the test.
RESPONSE_SECONDS = 1.0
ENFORCED_SECONDS = os.environ.get("DQN_LESSONS_WIDGET_SECONDS")
# Notebooks whose buttons are cheap enough in quick mode to be clicked (min and max of the
# widgets beside them). A button's work may take longer than a slider's: it has a progress bar.
CLICK_BUTTONS = {"03_dqn_cartpole.ipynb", "08_reproducing_the_paper.ipynb"}
BUTTON_SECONDS = 120.0
# A callback may refuse a combination of values (lesson 04: maximum below minimum) with a
# message that starts like this instead of a figure: that is handling the edge, not failing.
REFUSAL = "refused:"
# Widget problems already reported to the lesson's author: notebook stem -> {text in the
# failure message: why}. The test xfails while only these fail (a new problem still fails it)
# and says so when they no longer occur: then delete the entry.
KNOWN_PROBLEMS: dict[str, dict[str, str]] = {}


def uses_widgets(path: pathlib.Path) -> bool:
    nb = nbformat.read(path, as_version=4)
    return any("ipywidgets" in cell.source for cell in nb.cells if cell.cell_type == "code")


WIDGET_NOTEBOOKS = [p for p in NOTEBOOKS if uses_widgets(p)]


def probe_source(path: pathlib.Path, click_buttons: bool | None = None) -> str:
    """The cell that moves every widget of ``path`` (run after the lesson's cells); buttons are
    clicked for the lessons of ``CLICK_BUTTONS`` unless ``click_buttons`` says otherwise."""
    click = path.name in CLICK_BUTTONS if click_buttons is None else click_buttons
    return PROBE.read_text() + f"\nprobe(click_buttons={click!r}, budget={RESPONSE_SECONDS!r})\n"


def report_of(probe_cell) -> dict:
    """The probe's JSON report from its executed cell's outputs."""
    assert probe_cell is not None and probe_cell.get("outputs") is not None, "the probe never ran"
    text = "".join(o.get("text", "") for o in probe_cell.outputs if o.output_type == "stream")
    errors = [o for o in probe_cell.outputs if o.output_type == "error"]
    assert not errors, "\n".join("\n".join(o["traceback"]) for o in errors)
    lines = [line for line in text.splitlines() if line.startswith(MARKER)]
    assert lines, f"the probe printed no report:\n{text[-2000:]}"
    return json.loads(lines[-1][len(MARKER) :])


def run_probe(path: pathlib.Path, click_buttons: bool) -> tuple[dict, float]:
    """Execute ``path`` in a fresh kernel, then the probe in the same kernel; its report."""
    nb = nbformat.read(path, as_version=4)
    # nbclient without its Output-widget mimic: the mimic's shell messages could leave an
    # interact cell waiting forever for its reply (jupyter/nbclient#312, dqn_lessons/_execution.py)
    client = HeadlessClient(
        nb,
        kernel_name="python3",
        timeout=300,  # per cell: quick-mode cells take seconds; a stalled kernel fails fast
        startup_timeout=180,
        resources={"metadata": {"path": str(path.parent)}},
    )
    source = probe_source(path, click_buttons)
    probe_cell = nbformat.v4.new_code_cell(source)
    start = time.perf_counter()
    with client.setup_kernel():
        for index, cell in enumerate(nb.cells):
            client.execute_cell(cell, index)
        executed = time.perf_counter() - start
        nb.cells.append(probe_cell)
        client.execute_cell(probe_cell, len(nb.cells) - 1)
    return report_of(probe_cell), executed


def problems_of(step: dict, budget: float | None) -> list[str]:
    found = []
    if step["errors"]:
        found.append("raised:\n" + step["errors"][-1])
    if not step["figures"] and not step["text"].startswith(REFUSAL):
        found.append(f"showed no figure (text: {step['text']!r})")
    if not step["changed"]:
        found.append("showed the same output as the value before")
    if budget is not None and step["seconds"] > budget:
        found.append(f"took {step['seconds']:.2f} s (budget {budget:.1f} s)")
    return found


def check_probe(path: pathlib.Path, probe_cell, config=None) -> None:
    """Fail (AssertionError) if a widget of lesson ``path`` misbehaved in ``probe_cell``, the
    probe cell conftest.py ran after the lesson's cells in nbmake's kernel; print every move's
    time and write them to build/widget-timings/<lesson>.json."""
    report = report_of(probe_cell)
    check_report(path, report, ROOT / "build" / "widget-timings")


def check_report(path: pathlib.Path, report: dict, timings: pathlib.Path) -> None:
    assert report["interactives"] or report["buttons"], (
        f"{path.name} imports ipywidgets but made no interactive and no button"
    )
    failures, slow, lines = [], [], [f"{path.name}: the widget probe"]
    for container in report["interactives"]:
        for widget in container["widgets"]:
            for step in widget["steps"]:
                label = f"{container['name']} {widget['widget']} = {step.get('value')}"
                if "skipped" in step:
                    lines.append(f"  {label}: SKIPPED {step['skipped']}")
                    continue
                shown = f"{step['figures']} figure(s)" if step["figures"] else repr(step["text"])
                lines.append(f"  {label}: {step['seconds']:.3f} s, {shown}")
                budget = float(ENFORCED_SECONDS) if ENFORCED_SECONDS else None
                failures += [f"{label} {problem}" for problem in problems_of(step, budget)]
                if step["seconds"] > RESPONSE_SECONDS:
                    slow.append(f"{label}: {step['seconds']:.2f} s")
    for button in report["buttons"]:
        if "skipped" in button:
            lines.append(f"  {button['widget']}: SKIPPED {button['skipped']}")
            continue
        for step in button["steps"]:
            label = f"{button['widget']} clicked with {step['value']}"
            lines.append(f"  {label}: {step['seconds']:.3f} s, {step['figures']} figure(s)")
            failures += [f"{label} {problem}" for problem in problems_of(step, BUTTON_SECONDS)]
    if report["standalone"]:
        lines.append(f"  value widgets outside an interactive: {report['standalone']}")
    timings.mkdir(parents=True, exist_ok=True)
    (timings / f"{path.stem}.json").write_text(json.dumps(report, indent=1))
    print("\n".join(lines))
    if slow:
        warnings.warn(
            f"{path.name}: {len(slow)} widget move(s) over {RESPONSE_SECONDS:.0f} s: "
            + "; ".join(slow),
            stacklevel=1,
        )
    known = KNOWN_PROBLEMS.get(path.stem, {})
    new = [f for f in failures if not any(key in f for key in known)]
    assert not new, "\n".join(new)
    seen = [key for key in known if any(key in f for f in failures)]
    for key in known:
        if key not in seen:
            print(f"KNOWN_PROBLEMS[{path.stem!r}][{key!r}] did not occur: delete it if fixed")
    if seen:
        pytest.xfail("; ".join(known[key] for key in seen))


# The lessons' widgets are checked inside each lesson's nbmake run (conftest.py runs the probe
# after the lesson's cells). The tests below run the same probe and checks on notebooks of
# their own, so that a failure here points at the harness, and show that it can fail.

TINY_SETUP = """\
%matplotlib inline
import ipywidgets as widgets
import matplotlib.pyplot as plt
"""
GOOD = """\
def show(k=2):
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot(range(k + 1))
    plt.show()

widgets.interact(show, k=widgets.IntSlider(value=2, min=1, max=5, description="k"));
"""
BROKEN = """\
def raises(k=2):
    if k == 5:
        raise ValueError("k = 5 is not handled")
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot(range(k + 1))
    plt.show()

def same(k=2):
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1])
    plt.show()

widgets.interact(raises, k=widgets.IntSlider(value=2, min=1, max=5, description="k"))
widgets.interact(same, k=widgets.IntSlider(value=2, min=1, max=5, description="k"));
"""


def tiny_notebook(tmp_path, name, source) -> pathlib.Path:
    nb = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_code_cell(TINY_SETUP), nbformat.v4.new_code_cell(source)]
    )
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3"}
    path = tmp_path / f"{name}.ipynb"
    nbformat.write(nb, path)
    return path


def test_every_lesson_with_widgets_is_probed():
    """conftest.py probes a lesson when it uses ipywidgets; most lessons do."""
    assert len(WIDGET_NOTEBOOKS) >= 7, [p.name for p in WIDGET_NOTEBOOKS]
    for path in WIDGET_NOTEBOOKS:
        assert "probe(click_buttons=" in probe_source(path)


def test_the_probe_passes_a_good_widget(tmp_path):
    path = tiny_notebook(tmp_path, "good", GOOD)
    report, _ = run_probe(path, click_buttons=False)
    [container] = report["interactives"]
    [widget] = container["widgets"]
    assert [step["value"] for step in widget["steps"]] == [
        "1",
        "3",
        "5",
    ]  # as the report shows them
    check_report(path, report, tmp_path / "timings")
    assert (tmp_path / "timings" / "good.json").exists()


def test_the_probe_fails_a_widget_that_raises_or_never_changes(tmp_path):
    path = tiny_notebook(tmp_path, "broken", BROKEN)
    report, _ = run_probe(path, click_buttons=False)
    with pytest.raises(AssertionError) as failure:
        check_report(path, report, tmp_path / "timings")
    message = str(failure.value)
    assert "raised" in message and "k = 5 is not handled" in message, message
    assert "showed the same output as the value before" in message, message
