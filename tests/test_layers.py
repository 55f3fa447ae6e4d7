"""Layers point down (STYLE 12): the plots draw and import computations; nothing that computes
imports the plots. Read from each module's source (its import statements), not by importing."""

import ast
from pathlib import Path

import pytest

import dqn_lessons

PACKAGE = Path(dqn_lessons.__file__).parent

# The modules that draw or write figures: the plots themselves and the report (it saves the
# lessons' figures as files). Everything else computes.
MAY_IMPORT_PLOTS = {"plots", "report.py"}


def plots_imports(path: Path) -> list[str]:
    """The import statements of ``path`` that reach ``dqn_lessons.plots`` (absolute or relative,
    at module level or inside a function)."""
    module_parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the module's package
                base = list(module_parts[: len(module_parts) - node.level])
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [target] + [f"{target}.{alias.name}" for alias in node.names]
        else:
            continue
        if any(
            name == "dqn_lessons.plots" or name.startswith("dqn_lessons.plots.") for name in names
        ):
            found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    return found


def computing_modules() -> list[Path]:
    return sorted(
        path
        for path in PACKAGE.rglob("*.py")
        if path.relative_to(PACKAGE).parts[0] not in MAY_IMPORT_PLOTS
    )


@pytest.mark.parametrize("path", computing_modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_a_computing_module_imports_nothing_from_plots(path):
    assert plots_imports(path) == []


def test_the_issue_s_modules_are_among_those_checked():
    checked = {str(p.relative_to(PACKAGE)) for p in computing_modules()}
    assert {"multiagent.py", "tasks.py", "checks/lesson04.py", "checks/lesson05.py"} <= checked
    assert {"train.py", "batched.py", "memory.py", "exploration.py", "verdicts.py"} <= checked


def test_the_import_finder_sees_every_form_of_import(tmp_path, monkeypatch):
    # the checker itself must be able to fail: each of these lines reaches the plots
    fake = PACKAGE / "checks" / "lesson04.py"
    for line in (
        "from dqn_lessons.plots.exploration import epsilon_schedule",
        "from dqn_lessons import plots",
        "import dqn_lessons.plots.training",
        "from ..plots import training",
        "from ..plots.training import memory_states",
        "def f():\n    from ..plots.tasks import plot_task_summary",
    ):
        source = tmp_path / "lesson04.py"
        source.write_text(line + "\n")
        monkeypatch.setattr(Path, "read_text", lambda self, _s=source: _s.open().read())
        assert plots_imports(fake), line
        monkeypatch.undo()
    source.write_text("from ..exploration import epsilon_schedule\nimport numpy as np\n")
    monkeypatch.setattr(Path, "read_text", lambda self, _s=source: _s.open().read())
    assert plots_imports(fake) == []


MOVED = {
    # old home in the plots: (new home, names)
    "dqn_lessons.plots.training": ("dqn_lessons.memory", ["memory_states", "feature_coverage"]),
    "dqn_lessons.plots.exploration": (
        "dqn_lessons.exploration",
        ["epsilon_schedule", "EpsilonTrace", "demo_episode_lengths", "DEMO_EPISODE_LENGTHS"],
    ),
    "dqn_lessons.plots.quantile": (
        "dqn_lessons.binning",
        ["equal_width_bins", "qcut_bins", "rank_bin_counts", "batch_coverage", "tie_heavy_sample"],
    ),
    "dqn_lessons.plots.reproduction": (
        "dqn_lessons.readings",
        ["paper_claims", "format_claims", "Claim", "HOLDS", "CANNOT_TELL"],
    ),
    "dqn_lessons.plots.lesson10": ("dqn_lessons.readings", ["step_size_reading", "FOLLOW_UP"]),
    "dqn_lessons.plots.clusters": ("dqn_lessons.memory", ["WEIGHTINGS"]),
}


@pytest.mark.parametrize("old", list(MOVED))
def test_what_moved_out_of_the_plots_keeps_its_old_name(old):
    import importlib

    new, names = MOVED[old]
    old_module, new_module = importlib.import_module(old), importlib.import_module(new)
    for name in names:
        assert getattr(old_module, name) is getattr(new_module, name), name


def test_each_set_of_allowed_values_is_defined_once():
    from dqn_lessons import config, exploration, memory

    assert config.WEIGHTINGS is memory.WEIGHTINGS
    assert config.MEMORIES is memory.MEMORIES
    assert config.BINNINGS is memory.QUANTILE_BINNINGS
    assert config.DISTANCES is memory.DISTANCES_ON
    assert config.DISTANCE_SCALINGS is memory.DISTANCE_SCALINGS
    assert config.EXPLORATIONS is exploration.EXPLORATIONS
    assert config.EPSILON_MODES is exploration.MODES
    assert config.EPSILON_RULES is exploration.RULES
