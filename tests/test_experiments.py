import concurrent.futures
import json
import os
import warnings
from dataclasses import replace

import numpy as np
import pytest

from dqn_lessons.config import PAPER_CONFIGS
from dqn_lessons.experiments import (
    STEP_CAP,
    load_results,
    load_run,
    protocol_config,
    quick_config,
    resolve_configs,
    run_grid,
    run_path,
    write_atomically,
)


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid")
    with concurrent.futures.ThreadPoolExecutor(1) as executor:
        paths = run_grid(
            ["cl1", "norm8"],
            [0, 1],
            out,
            executor=executor,
            progress=False,
            quick=True,
            command="pytest fixture",
        )
    return out, paths


def test_protocol_follows_the_papers_code():
    config = protocol_config(PAPER_CONFIGS["modE"])
    assert config.episodes == 1000 and config.score_below_epsilon == pytest.approx(0.011)
    assert config.max_steps == STEP_CAP and config.exploration == "modified"
    quick = quick_config(PAPER_CONFIGS["norm8"])
    assert quick.n_clusters == 8 and quick.episodes < 1000 and quick.max_steps < STEP_CAP


def test_one_file_per_run_with_its_provenance(grid):
    out, paths = grid
    assert paths == [run_path(out, n, s) for n in ("cl1", "norm8") for s in (0, 1)]
    assert all(p.exists() for p in paths)
    assert not list(out.rglob("*.tmp"))
    record = json.loads(paths[0].read_text())
    assert record["command"] == "pytest fixture"
    assert record["package_version"] and "git_commit" in record and record["created"]
    run = load_run(paths[0])
    assert run.config == replace(quick_config(PAPER_CONFIGS["cl1"]), seed=0)
    assert run.complete and len(run.scored) == run.config.episodes
    assert run.score == pytest.approx(run.scores[run.scoring_started :].mean())


def test_results_are_grouped_by_config_and_sorted_by_seed(grid):
    out, _ = grid
    results = load_results(out)
    assert list(results) == ["cl1", "norm8"] and not results.errors
    assert [r.seed for r in results["norm8"]] == [0, 1]
    scores = results.scores()
    assert scores["cl1"].shape == (2,) and np.isfinite(scores["cl1"]).all()
    assert [len(s) for s in results.scored()["cl1"]] == [10, 10]


def test_interrupted_grid_resumes_and_skips_finished_runs(grid, tmp_path):
    out, paths = grid
    target = tmp_path / "resume"
    for p in paths[:3]:  # as if the grid was stopped after three runs
        dest = target / p.relative_to(out)
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_bytes(p.read_bytes())
    before = {p: os.stat(p).st_mtime_ns for p in target.rglob("*.json")}
    with concurrent.futures.ThreadPoolExecutor(1) as executor:
        run_grid(["cl1", "norm8"], [0, 1], target, executor=executor, progress=False, quick=True)
    assert {p: os.stat(p).st_mtime_ns for p in before} == before  # untouched
    assert len(list(target.rglob("*.json"))) == 4
    # the redone run is the same run: same config + seed => same scores
    np.testing.assert_array_equal(
        load_run(target / paths[3].relative_to(out)).scores, load_run(paths[3]).scores
    )


def test_corrupt_file_is_reported_by_name_and_the_others_still_load(grid, tmp_path):
    out, paths = grid
    folder = tmp_path / "corrupt"
    for p in paths:
        dest = folder / p.relative_to(out)
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_bytes(p.read_bytes())
    broken = folder / "cl1" / "seed-0001.json"
    broken.write_text('{"format": "dqn_lessons.run/1", "scores": [1, 2')
    wrong = folder / "norm8" / "seed-0000.json"
    record = json.loads(wrong.read_text())
    del record["scores"]
    wrong.write_text(json.dumps(record))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = load_results(folder)
    assert set(results.errors) == {str(broken), str(wrong)}
    assert "missing field" in results.errors[str(wrong)]
    assert len(caught) == 2 and str(broken) in str(caught[0].message)
    assert [r.seed for r in results["cl1"]] == [0] and [r.seed for r in results["norm8"]] == [1]


def test_atomic_write_leaves_the_old_file_when_writing_fails(tmp_path):
    path = tmp_path / "a" / "seed-0000.json"
    write_atomically(path, {"x": 1})
    with pytest.raises(TypeError):
        write_atomically(path, {"x": object()})
    assert json.loads(path.read_text()) == {"x": 1}
    assert list(path.parent.iterdir()) == [path]


def test_a_grid_with_slots_writes_the_same_runs(grid, tmp_path):
    """Four seeds of a task in two slots (two seeds join a running group) give the files the
    fixture's groups of two wrote, score for score; the group's line names the task's time."""
    out, _ = grid
    lines = []
    with concurrent.futures.ThreadPoolExecutor(1) as executor:
        run_grid(
            ["cl1", "norm8"],
            [0, 1, 2, 3],
            tmp_path,
            executor=executor,
            progress=False,
            quick=True,
            seeds_per_task=4,
            slots=2,
            on_group=lines.append,
        )
    for name in ("cl1", "norm8"):
        for seed in (0, 1):
            again, before = (
                load_run(run_path(tmp_path, name, seed)),
                load_run(run_path(out, name, seed)),
            )
            np.testing.assert_array_equal(again.scores, before.scores)
            assert again.steps == before.steps
    assert len(lines) == 2 and all("seeds 0, 1, 2, 3:" in line for line in lines)
    with pytest.raises(ValueError, match="slots"):
        run_grid(["cl1"], [0], tmp_path, slots=0)


def test_bad_input(tmp_path):
    with pytest.raises(ValueError, match="unknown config 'cl2'"):
        resolve_configs(["cl1", "cl2"])
    with pytest.raises(ValueError, match="distinct"):
        resolve_configs(["cl1", PAPER_CONFIGS["cl1"]])
    with pytest.raises(ValueError, match="seeds"):
        run_grid(["cl1"], [-1], tmp_path)
    with pytest.raises(ValueError, match="seeds"):
        run_grid(["cl1"], [1, 1], tmp_path)
    with pytest.raises(ValueError, match="path"):
        load_results(tmp_path / "missing")
    with pytest.raises(ValueError, match="no scored episode"):
        run = load_run_with_no_scoring(tmp_path)
        run.score  # noqa: B018


def load_run_with_no_scoring(tmp_path):
    from dqn_lessons.experiments import save_result
    from dqn_lessons.train import train

    config = replace(PAPER_CONFIGS["cl1"], max_steps=300, score_below_epsilon=0.011)
    return load_run(save_result(train(config, progress=False), tmp_path, "test"))


def test_grid_runs_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=1,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address=None,
            processes=True,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        paths = run_grid(
            ["quant"], [0], tmp_path, executor=client.get_executor(), progress=False, quick=True
        )
    assert load_run(paths[0]).name == "quant"


# -- lesson 10's runs: returns as scores, their own protocol, the same files -------------------


def test_a_lesson_10_config_keeps_its_own_protocol():
    from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS

    config = BEYOND_CARTPOLE_CONFIGS["acrobot_norm8"]
    assert protocol_config(config) == config  # the tuned budget is the protocol
    quick = quick_config(config)
    assert quick.max_steps == 1000 and quick.n_clusters == 8 and quick.score_last_episodes == 10
    assert quick.env_id == "Acrobot-v1" and quick.loss == "huber"


def test_return_scores_round_trip_exactly_and_score_the_last_episodes(tmp_path):
    from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS
    from dqn_lessons.experiments import save_result
    from dqn_lessons.train import train

    config = replace(
        quick_config(BEYOND_CARTPOLE_CONFIGS["lunarlander_uniform"]),
        hidden_sizes=(16,),
        batch_size=16,
        memory_size=400,
        score_last_episodes=3,
    )
    result = train(config, progress=False)
    assert len(result.scores) > 3 and result.scores.dtype == np.float64
    run = load_run(save_result(result, tmp_path, "pytest"))
    np.testing.assert_array_equal(run.scores, result.scores)  # floats, bit for bit
    assert run.score == pytest.approx(result.scores[-3:].mean())


def test_a_float_score_in_a_cartpole_file_is_refused(tmp_path):
    from dqn_lessons.experiments import save_result
    from dqn_lessons.train import train

    config = replace(quick_config(PAPER_CONFIGS["cl1"]), max_steps=300, learning_starts=64)
    path = save_result(train(config, progress=False), tmp_path, "pytest")
    record = json.loads(path.read_text())
    record["scores"][0] += 0.5
    path.write_text(json.dumps(record))
    with pytest.raises(ValueError, match="whole numbers"):
        load_run(path)
