import subprocess
import sys

import pytest

from dqn_lessons.__main__ import main


def test_help_for_every_command():
    for args in ([], ["reproduce"], ["report"], ["train"]):
        out = subprocess.run([sys.executable, "-m", "dqn_lessons", *args, "--help"],
                             capture_output=True, text=True, check=True)
        assert "usage: python -m dqn_lessons" in out.stdout


def test_reproduce_then_report(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["reproduce", "--configs", "cl1,modE", "--seeds", "2", "--out", str(out),
                 "--quick", "--workers", "1", "--no-progress"]) == 0
    files = sorted(p.name for p in out.rglob("*.json"))
    assert files == sorted(["seed-0000.json", "seed-0001.json"] * 2)
    assert "python -m dqn_lessons reproduce --configs cl1,modE" in (
        (out / "cl1" / "seed-0000.json").read_text()
    )
    assert main(["report", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| cl1 | 2 |" in printed and "| modE | 2 |" in printed
    for name in ("table.md", "fig5_average_scores.png", "fig6_running_average.png",
                 "differences.png"):
        assert (out / name).exists(), name


def test_train_one_run(tmp_path, capsys):
    assert main(["train", "--config", "rec4", "--seed", "3", "--quick", "--out", str(tmp_path)]) == 0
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


def test_train_command_equals_the_grids_run(tmp_path):
    from dqn_lessons.experiments import load_run

    main(["reproduce", "--configs", "quant", "--seeds", "2", "--out", str(tmp_path / "grid"),
          "--quick", "--workers", "1", "--no-progress"])
    main(["train", "--config", "quant", "--seed", "1", "--quick", "--out", str(tmp_path / "one")])
    grid_run = load_run(tmp_path / "grid" / "quant" / "seed-0001.json")
    single = load_run(tmp_path / "one" / "quant" / "seed-0001.json")
    assert grid_run.scores.tolist() == single.scores.tolist()
