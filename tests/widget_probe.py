"""Kernel-side half of tests/test_widgets.py: drive every widget a notebook created.

tests/test_widgets.py executes a notebook in a live kernel, then sends the source of this file
into that same kernel and calls :func:`probe`. Nothing here runs in the pytest process (the
module only has to import cleanly, for ``--doctest-modules``).

For every ``ipywidgets.interactive`` the notebook made (``widgets.interact`` makes one), each
value widget it is wired to (slider, dropdown, toggle, checkbox) is set to its minimum, one value
between and its maximum (a selection: every option, or first / middle / last when there are
more than four). Each assignment runs the callback synchronously; we capture what it displays
(IPython's ``capture_output`` stands in for the front end) and record a fingerprint of the
rendered PNGs and the text, the time it took, and any exception (``interactive`` hands an
exception to ``showtraceback``, which we intercept). Buttons are clicked only when the caller
asks for it (their work can be long), each standalone value widget beside them set first to
its minimum, then to its maximum.
"""

from __future__ import annotations

import hashlib
import io
import json
import re
import time
import traceback
from unittest import mock

MARKER = "@@WIDGET_PROBE@@"
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]|\r")


def _kinds():
    from ipywidgets import widgets as w

    bounded = (w.widget_int._BoundedInt, w.widget_float._BoundedFloat)
    log = w.widget_float._BoundedLogFloat
    progress = (w.IntProgress, w.FloatProgress)
    selection = w.widget_selection
    return (
        bounded,
        log,
        progress,
        selection._Selection,
        w.widget_bool._Bool,
        selection._MultipleSelection,
    )


def kind(widget) -> str | None:
    """``"range"``, ``"log"``, ``"selection"``, ``"multiple"``, ``"bool"``, or None for a
    widget that is not an input."""
    bounded, log, progress, selection, boolean, multiple = _kinds()
    if isinstance(widget, progress):
        return None
    if isinstance(widget, log):
        return "log"
    if isinstance(widget, bounded):
        return "range"
    if isinstance(widget, selection):
        return "selection"
    if isinstance(widget, boolean):
        return "bool"
    if isinstance(widget, multiple):
        return "multiple"
    return None


def _option_values(widget) -> list:
    return [v[1] if isinstance(v, tuple) else v for v in widget.options]


def user_observers(widget) -> list:
    """Callbacks that code outside the widget registered on its value (``observe``,
    ``interactive_output``), not the widget's own validators."""
    found = []
    for name in ("value", "index"):
        for callback in widget._trait_notifiers.get(name, {}).get("change", []):
            if getattr(callback, "__self__", None) is widget:
                continue
            if type(callback).__name__ == "ObserveHandler":
                continue
            found.append(callback)
    return found


def targets(widget) -> list:
    """The values to visit: min, a value between, max (or the options), never starting at the
    current value, so every assignment is a change."""
    k = kind(widget)
    if k == "range":
        step = widget.step or 1
        n_steps = int(round((widget.max - widget.min) / step))
        middle = widget.min + (n_steps // 2) * step
        if isinstance(widget.min, float):
            middle = round(middle, 12)
        values = [widget.min, middle, widget.max]
    elif k == "log":
        step = widget.step or 1
        n_steps = int(round((widget.max - widget.min) / step))
        exponents = [widget.min, widget.min + (n_steps // 2) * step, widget.max]
        values = [widget.base**e for e in exponents]
    elif k == "selection":
        n = len(widget.options)
        indices = list(range(n)) if n <= 4 else [0, n // 2, n - 1]
        values = [widget.options[i] for i in indices]
        values = [v[1] if isinstance(v, tuple) else v for v in values]
    elif k == "multiple":
        options = _option_values(widget)
        values = [(options[0],), tuple(options), (options[len(options) // 2],)]
    elif k == "bool":
        values = [not widget.value, widget.value]
    else:
        return []
    unique = []
    for value in values:
        if value not in unique:
            unique.append(value)
    if unique and unique[0] == widget.value:
        unique.reverse()
    return unique


def _ends(widget) -> list:
    """The two extremes of a widget: min and max, first and last option, False and True."""
    k = kind(widget)
    if k == "range":
        return [widget.min, widget.max]
    if k == "log":
        return [widget.base**widget.min, widget.base**widget.max]
    if k == "selection":
        values = _option_values(widget)
        return [values[0], values[-1]]
    if k == "multiple":
        values = _option_values(widget)
        return [(values[0],), tuple(values)]
    return [False, True]


def _png_bytes(data) -> bytes:
    import base64

    return data if isinstance(data, bytes) else base64.b64decode(data)


def _fingerprint(outputs, stdout: str, result) -> tuple[str, int, str]:
    digest = hashlib.sha256()
    n_png = 0
    texts = []
    for output in outputs:
        data = output.data
        if "image/png" in data:
            n_png += 1
            digest.update(_png_bytes(data["image/png"]))
        elif "text/plain" in data:
            texts.append(data["text/plain"])
    try:
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        Figure = ()
    if isinstance(result, Figure):
        buffer = io.BytesIO()
        result.savefig(buffer, format="png")
        n_png += 1
        digest.update(buffer.getvalue())
    text = _ANSI.sub("", stdout).strip()
    texts.append(text)
    digest.update("\n".join(texts).encode())
    return digest.hexdigest()[:16], n_png, "\n".join(t for t in texts if t)[:500]


def _run(action, result_of=lambda: None) -> dict:
    """Run ``action()`` as the front end would see it; return what it showed."""
    from IPython import get_ipython
    from IPython.utils.capture import capture_output

    ip = get_ipython()
    errors = []

    def record_traceback(*args, **kwargs):
        errors.append(traceback.format_exc())

    with mock.patch.object(ip, "showtraceback", record_traceback), capture_output() as captured:
        # ipykernel's shell re-parents its display publisher when an Output widget is entered;
        # IPython's capturing publisher has nothing to re-parent.
        ip.display_pub.set_parent = lambda parent: None
        start = time.perf_counter()
        try:
            action()
        except Exception:  # a traitlets observer raising: the front end would show it too
            errors.append(traceback.format_exc())
        seconds = time.perf_counter() - start
    fingerprint, n_png, text = _fingerprint(captured.outputs, captured.stdout, result_of())
    stderr = _ANSI.sub("", captured.stderr)
    if "Traceback" in stderr:
        errors.append(stderr)
    return {
        "seconds": round(seconds, 4),
        "fingerprint": fingerprint,
        "figures": n_png,
        "text": text,
        "errors": errors,
    }


def _describe(widget) -> str:
    name = getattr(widget, "_kwarg", None) or widget.description or widget.__class__.__name__
    return f"{widget.__class__.__name__}({name!r})"


def probe(click_buttons: bool = False, budget: float = 1.0) -> None:
    """Exercise every widget; print one JSON line after :data:`MARKER`.

    A step slower than ``budget`` seconds is timed twice more (the same value, through
    ``update``) and keeps its fastest time: one slow answer on a loaded machine is noise.
    """
    import ipywidgets
    from ipywidgets.widgets.widget import _instances

    alive = list(_instances.values())
    interactives = [w for w in alive if isinstance(w, ipywidgets.interactive)]
    wired = {id(c) for i in interactives for c in i.kwargs_widgets}
    report = {"interactives": [], "standalone": [], "buttons": []}

    for number, container in enumerate(interactives):
        entry = {
            "name": f"{number}:{getattr(container.f, '__name__', 'callback')}",
            "widgets": [],
        }
        baseline = _run(container.update, lambda c=container: c.result)
        for widget in container.kwargs_widgets:
            start_value = widget.value
            steps = []
            previous = baseline
            for value in targets(widget):

                def assign(widget=widget, value=value):
                    widget.value = value

                shown = _run(assign, lambda c=container: c.result)
                shown["value"] = repr(value)
                shown["changed"] = shown["fingerprint"] != previous["fingerprint"]
                if shown["seconds"] > budget and not shown["errors"]:
                    again = [_run(container.update)["seconds"] for _ in range(2)]
                    shown["first_seconds"] = shown["seconds"]
                    shown["seconds"] = min([shown["seconds"], *again])
                steps.append(shown)
                previous = shown
            if not steps:
                steps.append({"skipped": f"no values to visit for {widget.__class__.__name__}"})
            # back to the notebook's value, so the next widget starts from the lesson's state
            _run(lambda widget=widget, value=start_value: setattr(widget, "value", value))
            entry["widgets"].append({"widget": _describe(widget), "steps": steps})
        report["interactives"].append(entry)

    # value widgets with a callback of their own (``interactive_output``, ``observe``)
    observed = [w for w in alive if kind(w) and id(w) not in wired and user_observers(w)]
    if observed:
        entry = {"name": "observed", "widgets": []}
        for widget in observed:
            start_value, steps, previous = widget.value, [], None
            for value in targets(widget):
                shown = _run(lambda widget=widget, value=value: setattr(widget, "value", value))
                shown["value"] = repr(value)
                shown["changed"] = previous is None or shown["fingerprint"] != previous
                previous = shown["fingerprint"]
                steps.append(shown)
            _run(lambda widget=widget, value=start_value: setattr(widget, "value", value))
            entry["widgets"].append({"widget": _describe(widget), "steps": steps})
        report["interactives"].append(entry)
    done = wired | {id(w) for w in observed}
    standalone = [w for w in alive if kind(w) and id(w) not in done]
    report["standalone"] = [_describe(w) for w in standalone]
    buttons = [w for w in alive if isinstance(w, ipywidgets.Button)]
    buttons = [b for b in buttons if b._click_handlers.callbacks]
    for button in buttons:
        entry = {"widget": _describe(button), "steps": []}
        if not click_buttons:
            entry["skipped"] = "not clicked: long work behind a button (the caller chose)"
        else:
            sweeps = (
                [[(w, _ends(w)[0]) for w in standalone], [(w, _ends(w)[-1]) for w in standalone]]
                if standalone
                else [[]]
            )
            previous = None
            for settings in sweeps:
                for widget, value in settings:
                    widget.value = value
                shown = _run(button.click)
                shown["value"] = ", ".join(f"{_describe(w)}={v!r}" for w, v in settings) or "-"
                shown["changed"] = previous is None or shown["fingerprint"] != previous
                previous = shown["fingerprint"]
                entry["steps"].append(shown)
        report["buttons"].append(entry)
    print(MARKER + json.dumps(report))
