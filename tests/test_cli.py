import json
import subprocess
import sys

import pytest

from dqn_lessons.__main__ import main
from dqn_lessons.experiments import load_run


def test_help_for_every_command():
    for args in ([], ["reproduce"], ["verify"], ["report"], ["train"], ["exercises"], ["site"]):
        out = subprocess.run(
            [sys.executable, "-m", "dqn_lessons", *args, "--help"],
            capture_output=True,
            text=True,
            check=True,
        )
        assert "usage: python -m dqn_lessons" in out.stdout


def quick_grid(out, *extra):
    return main(
        [
            "reproduce",
            "--configs",
            "cl1,norm4",
            "--seeds",
            "2",
            "--out",
            str(out),
            "--quick",
            "--workers",
            "1",
            "--no-progress",
            "--allow-dirty",
            *extra,
        ]
    )


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """One quick grid (cl1 and norm4 × seeds 0, 1) made once by ``reproduce``, and what it
    printed; a test that changes files works on its own copy (``grid_copy``)."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("grid") / "results"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert quick_grid(out) == 0
    return out, printed.getvalue()


@pytest.fixture
def grid_copy(grid, tmp_path):
    import shutil

    return shutil.copytree(grid[0], tmp_path / "results")


def test_reproduce_then_report(grid_copy, capsys):
    out = grid_copy
    files = sorted(p.name for p in out.rglob("*.json"))
    assert files == sorted(["seed-0000.json", "seed-0001.json"] * 2)
    assert "python -m dqn_lessons reproduce --configs cl1,norm4" in (
        (out / "cl1" / "seed-0000.json").read_text()
    )
    assert main(["report", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| cl1 | 2 |" in printed and "| norm4 | 2 |" in printed
    for name in (
        "table.md",
        "fig5_average_scores.png",
        "fig6_running_average.png",
        "differences.png",
    ):
        assert (out / name).exists(), name


def test_train_one_run(tmp_path, capsys):
    assert (
        main(["train", "--config", "rec4", "--seed", "3", "--quick", "--out", str(tmp_path)]) == 0
    )
    assert "rec4 seed 3: score" in capsys.readouterr().out
    assert (tmp_path / "rec4" / "seed-0003.json").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["reproduce", "--configs", "cl9"], "unknown config(s) cl9"),
        (["reproduce", "--seeds", "-2"], "expected an int >= 0"),
        (["train", "--config", "nope"], "unknown config(s) nope"),
    ],
)
def test_bad_arguments_are_clear_errors(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_report_of_a_missing_or_unreadable_folder(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert "not a directory" in capsys.readouterr().err
    (tmp_path / "cl1").mkdir()
    (tmp_path / "cl1" / "seed-0000.json").write_text("not json")
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "skipped" in err and "seed-0000.json" in err and "no readable result files" in err


def test_train_command_equals_the_grids_run(grid, tmp_path):
    from dqn_lessons.experiments import load_run

    main(["train", "--config", "norm4", "--seed", "1", "--quick", "--out", str(tmp_path / "one")])
    grid_run = load_run(grid[0] / "norm4" / "seed-0001.json")
    single = load_run(tmp_path / "one" / "norm4" / "seed-0001.json")
    assert grid_run.scores.tolist() == single.scores.tolist()


def test_reproduce_says_what_is_present_and_force_reruns(grid, grid_copy, capsys):
    out = grid_copy
    assert "0 of 4 runs present" in grid[1]  # what the first reproduce into it printed
    # one line per finished group (seeds 0 and 1 of each config trained together), with its rate
    groups = [line for line in grid[1].splitlines() if "ms per seed-step" in line]
    assert sorted(line.split(" seeds ")[0] for line in groups) == ["cl1", "norm4"], grid[1]
    assert all(" seeds 0, 1: " in line and "M seed-steps in" in line for line in groups)
    before = (out / "cl1" / "seed-0001.json").read_text()
    assert quick_grid(out) == 0
    printed = capsys.readouterr().out
    assert "4 of 4 runs present" in printed and "nothing to do" in printed
    assert "--force" in printed and "verify" in printed
    assert quick_grid(out, "--force", "--slots", "1") == 0  # one seed at a time, handed on
    assert "running 4 (--force" in capsys.readouterr().out
    after = (out / "cl1" / "seed-0001.json").read_text()
    assert json.loads(after)["scores"] == json.loads(before)["scores"]
    assert json.loads(after)["created"] >= json.loads(before)["created"]
    assert not list(out.rglob("*.tmp"))


def test_reproduce_refuses_a_dirty_tree(tmp_path, capsys, monkeypatch):
    import dqn_lessons.experiments as experiments

    monkeypatch.setattr(experiments, "git_state", lambda exclude=None: ("0123456789abcdef", False))
    argv = [
        "reproduce",
        "--configs",
        "cl1",
        "--seeds",
        "1",
        "--out",
        str(tmp_path),
        "--quick",
        "--workers",
        "1",
        "--no-progress",
    ]
    assert main(argv) == 2
    assert "uncommitted changes" in capsys.readouterr().err
    assert not list(tmp_path.rglob("*.json"))


def test_result_files_record_the_tree_state(grid):
    from dqn_lessons.experiments import (
        PINNED_PATHS,
        git_state,
        load_run,
        machine_record,
        pin_numeric_paths,
    )

    meta = load_run(grid[0] / "cl1" / "seed-0000.json").meta
    commit, clean = git_state(exclude=grid[0])
    assert meta["git_commit"] == commit and meta["git_clean"] == clean
    assert meta["package_version"]
    here = machine_record()
    assert {k: v for k, v in meta["machine"].items() if k != "pinned"} == {
        k: v for k, v in here.items() if k != "pinned"
    }
    # the grid's worker processes pinned MKL's and torch's code paths before loading torch
    expected = PINNED_PATHS if pin_numeric_paths({}) else dict.fromkeys(PINNED_PATHS)
    assert meta["machine"]["pinned"] == expected


def test_the_command_line_pins_the_code_paths_before_torch_loads(tmp_path):
    """``python -m dqn_lessons`` sets the variables first thing, so a run in its own process
    (``train``, ``verify --workers 1``) is pinned too; a variable the user set is kept."""
    import os

    from dqn_lessons.experiments import PINNED_PATHS, load_run, pin_numeric_paths

    if not pin_numeric_paths({}):
        pytest.skip("no AVX2 on this processor: nothing is pinned")
    env = {k: v for k, v in os.environ.items() if k not in PINNED_PATHS}
    env["MKL_CBWR"] = "COMPATIBLE"  # the user's choice wins
    argv = ["train", "--config", "cl1", "--quick", "--out", str(tmp_path)]
    subprocess.run([sys.executable, "-m", "dqn_lessons", *argv], env=env, check=True)
    machine = load_run(tmp_path / "cl1" / "seed-0000.json").meta["machine"]
    assert machine["pinned"] == {"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "avx2"}
    assert machine["cpu_capability"] == "AVX2"


def test_verify_matches_and_catches_a_changed_file(grid_copy, capsys, monkeypatch):
    from dqn_lessons.experiments import pin_numeric_paths

    tmp_path = grid_copy
    # as `python -m dqn_lessons verify` would have (main() runs in this process here)
    for name, value in pin_numeric_paths({}).items():
        monkeypatch.setenv(name, value)
    assert main(["verify", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "4 of 4 runs match exactly" in printed and printed.count("match:") == 4
    assert main(["verify", str(tmp_path), "--configs", "norm4", "--sample", "1"]) == 0
    assert "1 of 1 runs match exactly" in capsys.readouterr().out
    # a tampered copy (in this test's folder only) must be caught
    path = tmp_path / "cl1" / "seed-0001.json"
    record = json.loads(path.read_text())
    record["scores"][3] += 1
    path.write_text(json.dumps(record))
    assert main(["verify", str(tmp_path), "--configs", "cl1"]) == 1
    printed = capsys.readouterr().out
    assert "MISMATCH" in printed and "episode 3" in printed and "1 of 2 runs match" in printed
    # --seeds picks runs by seed: the untouched seed alone matches, the tampered one alone not
    assert main(["verify", str(tmp_path), "--configs", "cl1", "--seeds", "0"]) == 0
    assert "1 of 1 runs match exactly" in capsys.readouterr().out
    assert main(["verify", str(tmp_path), "--configs", "cl1", "--seeds", "1"]) == 1
    printed = capsys.readouterr().out
    assert "seed 1 " in printed and "seed 0 " not in printed and "0 of 1 runs match" in printed
    # made here, re-run here: the mismatch is the code's, not the machine's
    assert "same kind of machine" in printed
    # a file made on another processor: verify names both machines
    record["machine"] = dict(record["machine"], cpu="Another CPU", cpu_capability="AVX512")
    path.write_text(json.dumps(record))
    assert main(["verify", str(tmp_path), "--configs", "cl1"]) == 1
    printed = capsys.readouterr().out
    assert (
        "made on Another CPU [" in printed
        and "] (AVX512, MKL_CBWR=" in printed
        and "bitwise equality is not expected" in printed
    )
    # a file from before `cpu_id` and `pinned` were recorded is not "another machine" for it
    here = load_run(tmp_path / "cl1" / "seed-0000.json").meta["machine"]
    record["machine"] = {k: v for k, v in here.items() if k not in ("cpu_id", "pinned")}
    path.write_text(json.dumps(record))
    assert main(["verify", str(tmp_path), "--configs", "cl1"]) == 1
    assert "same kind of machine" in capsys.readouterr().out
    # a file from before machine records
    del record["machine"]
    path.write_text(json.dumps(record))
    assert main(["verify", str(tmp_path), "--configs", "cl1"]) == 1
    assert "does not record its machine" in capsys.readouterr().out


def test_verify_bad_input(grid, tmp_path, capsys):
    assert main(["verify", str(tmp_path / "none")]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert main(["verify", str(grid[0]), "--configs", "rec8"]) == 2
    assert "no runs of rec8" in capsys.readouterr().err
    assert main(["verify", str(grid[0]), "--seeds", "0,7"]) == 2
    assert "has no run of seed 7" in capsys.readouterr().err
    for bad in ("3-1", "0,0", "x", ""):
        with pytest.raises(SystemExit):
            main(["verify", str(grid[0]), "--seeds", bad])
        assert "--seeds" in capsys.readouterr().err


def test_the_beyond_suite_runs_reports_and_verifies(tmp_path, capsys, monkeypatch):
    """``--suite beyond`` picks lesson 10's configs and folder; report and verify take them."""
    from dqn_lessons.__main__ import build_parser
    from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS

    monkeypatch.chdir(tmp_path)  # the default folder, results/beyond, lands here
    args = build_parser().parse_args(["reproduce", "--suite", "beyond", "--quick"])
    assert args.suite == "beyond" and args.configs is None and args.out is None
    argv = ["reproduce", "--suite", "beyond", "--configs", "mountaincar_uniform,mountaincar_norm8"]
    argv += ["--seeds", "2", "--quick", "--workers", "1", "--no-progress", "--allow-dirty"]
    assert main(argv) == 0
    out = tmp_path / "results" / "beyond"
    assert sorted(p.parent.name for p in out.rglob("seed-*.json")) == sorted(
        ["mountaincar_uniform", "mountaincar_norm8"] * 2
    )
    record = json.loads((out / "mountaincar_norm8" / "seed-0001.json").read_text())
    assert record["config"]["env_id"] == "MountainCar-v0"
    assert all(isinstance(v, float) for v in record["scores"])  # returns, not lengths
    assert record["config"]["n_clusters"] == BEYOND_CARTPOLE_CONFIGS["mountaincar_norm8"].n_clusters
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "## MountainCar-v0" in printed and "| mountaincar_norm8 | 2 |" in printed
    assert (out / "summary.png").exists()
    assert main(["verify", str(out), "--configs", "mountaincar_norm8", "--sample", "1"]) == 0
    assert "1 of 1 runs match exactly" in capsys.readouterr().out
