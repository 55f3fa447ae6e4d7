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
