"""Reproducing the paper's comparison: the protocol, the grid runner and its result files.

**Protocol** (the paper's public code, github.com/kaoulis/clusteredDQN,
``ModEorQuantsAgent.py`` and ``analysis.R``): learning starts after 1000 stored transitions; an
episode is *scored* once the base ε has decayed to ε_min + 0.01 (≈ 5500 steps into a run); a run
lasts for 1000 scored episodes and its score is the mean episode length over them. (The code
itself stops when its scored-episode counter reaches 1000, having played 999 scored episodes,
and its R script drops the row e = 0; we score 1000 — a difference of one episode in a
thousand.) A run whose agent keeps reaching 4000 steps would take up to 4 million steps, so
each run is capped at :data:`STEP_CAP` environment steps; a capped run is marked
``complete=False`` and scored on the episodes it finished (``results/paper/README.md`` says
which shipped runs reached the cap).

**Runner**: :func:`run_grid` trains every (config, seed) pair, one JSON file per pair, written
atomically (a temporary file, then a rename) by the parent process as soon as its group of
seeds finishes; a grid that is interrupted resumes where it stopped and skips the finished
files. Seeds of one config are trained together by :func:`~dqn_lessons.batched.train_many`.
Any :class:`concurrent.futures.Executor` runs the groups — local processes by default, or a
Dask cluster through ``distributed.Client(...).get_executor()``.

>>> from dqn_lessons.config import PAPER_CONFIGS
>>> protocol_config(PAPER_CONFIGS["norm8"]).score_below_epsilon
0.011
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import json
import math
import multiprocessing
import os
import subprocess
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from . import __version__
from .config import (
    BEYOND_CARTPOLE_CONFIGS,
    BEYOND_CONFIGS,
    PAPER_CODE_CONFIGS,
    PAPER_CONFIGS,
    PAPER_TEXT_CONFIGS,
    SLOW_PER_CONFIGS,
    DQNConfig,
    run_score,
    scored_episodes,
)
from .exploration import SCORING_MARGIN
from .seeding import check_seeds
from .validation import check_int

KNOWN_CONFIGS = {
    **PAPER_CONFIGS,
    **PAPER_TEXT_CONFIGS,
    **PAPER_CODE_CONFIGS,
    **BEYOND_CONFIGS,
    **BEYOND_CARTPOLE_CONFIGS,
    **SLOW_PER_CONFIGS,
}
"""Every config the runner knows by name: Table 1's seven, the text's modE, the code's network and
bins, lesson 09's, lesson 10's grid and its follow-up."""

SUITES = {
    "paper": list(PAPER_CONFIGS),
    "beyond": list(BEYOND_CARTPOLE_CONFIGS),
    "slow_per": list(SLOW_PER_CONFIGS),
}
"""``reproduce --suite``: Table 1 of the paper (lesson 08), lesson 10's tasks × memories, or
lesson 10's follow-up (LunarLander's uniform and prioritized replay at a quarter of the rate)."""

__all__ = [
    "SCORED_EPISODES",
    "STEP_CAP",
    "Run",
    "Results",
    "protocol_config",
    "median_run",
    "quick_config",
    "resolve_configs",
    "run_grid",
    "group_rate",
    "present_runs",
    "verify_runs",
    "Verification",
    "git_state",
    "load_results",
    "load_run",
    "save_result",
]

FORMAT = "dqn_lessons.run/1"
SCORED_EPISODES = 1000
"""Scored episodes per run (the paper's code)."""
STEP_CAP = 1_500_000
"""Environment steps after which a run stops even if it has not finished its scored
episodes: 1000 scored episodes at an average score of ≈ 1500. At the paper's scores (≈ 250) a
run takes ≈ 260 000 steps."""


def protocol_config(config: DQNConfig) -> DQNConfig:
    """``config`` under lesson 08's protocol: 1000 scored episodes, scored from ε ≤ ε_min + 0.01.

    A lesson-10 config (another task than the paper's CartPole) carries its own protocol, the
    tuned step budget (:func:`~dqn_lessons.config.zoo_config`), and is returned unchanged.
    """
    if not config.scores_by_length:
        return config
    return replace(
        config,
        episodes=SCORED_EPISODES,
        score_below_epsilon=round(config.epsilon_min + SCORING_MARGIN, 12),
        max_steps=STEP_CAP,
    )


def quick_config(config: DQNConfig) -> DQNConfig:
    """The same protocol on a tiny budget (CI and quick mode): the same code path, in seconds.

    Learning starts after 200 transitions, ε decays 10× faster (so scoring begins after
    ≈ 450 learning steps), and a run is 10 scored episodes, capped at 6000 steps. A lesson-10
    config runs 1000 steps: learning from 200 transitions, ε at its floor after 400 more.
    """
    if not config.scores_by_length:
        return replace(
            config,
            learning_starts=max(200, config.batch_size),
            epsilon_decay_steps=400,
            max_steps=1000,
            score_last_episodes=10 if config.score_last_episodes else None,
        )
    return replace(
        protocol_config(config),
        learning_starts=200,
        epsilon_decay=0.01,
        episodes=10,
        max_steps=6000,
    )


@dataclass(frozen=True)
class Run:
    """One (config, seed) run as stored in its result file.

    Attributes:
        name: the config's name (``"cl1"``, ``"norm8"``, …).
        seed: the seed.
        config: the full :class:`~dqn_lessons.config.DQNConfig`.
        scores: (episodes,) every episode's score, scored or not: int64 lengths on the
            paper's CartPole, float64 returns on lesson 10's tasks.
        epsilons, losses: (episodes,) float64 (losses are NaN before learning started).
        steps: environment steps; seconds: wall time of its group of seeds until it finished.
        learning_started, scoring_started: episode indices (-1: never).
        complete: False if the run hit its step cap before its scored episodes were done.
        meta: package version, git commit, whether the tree was clean (``git_clean``; None
            in files made before it was recorded), command, creation time.
    """

    name: str
    seed: int
    config: DQNConfig
    scores: np.ndarray
    epsilons: np.ndarray
    losses: np.ndarray
    steps: int
    seconds: float
    learning_started: int
    scoring_started: int
    complete: bool
    meta: dict = field(default_factory=dict)

    @property
    def scored(self) -> np.ndarray:
        """(n,): the scores of the scored episodes (:func:`~dqn_lessons.config.scored_episodes`)."""
        return scored_episodes(self.scores, self.scoring_started)

    @property
    def score(self) -> float:
        """The run's score (:func:`~dqn_lessons.config.run_score`): the mean of its scored
        episodes, or of the last ``config.score_last_episodes`` of them (ValueError if it has
        none)."""
        if self.scored.size == 0:
            raise ValueError(f"{self.name} seed {self.seed} has no scored episode")
        return run_score(self.scored, self.config.score_last_episodes)


class Results(dict):
    """``{config name: [Run, ...]}`` (runs sorted by seed), plus ``errors``: the files that
    could not be read, ``{path: reason}``."""

    def __init__(self, *args, errors: dict[str, str] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.errors = errors or {}

    def scores(self) -> dict[str, np.ndarray]:
        """``{name: (runs,) float64}``: each run's score, for :mod:`dqn_lessons.stats`."""
        return {name: np.array([run.score for run in runs]) for name, runs in self.items()}

    def scored(self) -> dict[str, list[np.ndarray]]:
        """``{name: [scored episode scores of each run]}``, for the running-average figures."""
        return {name: [run.scored for run in runs] for name, runs in self.items()}


# ----------------------------------------------------------------------------------------------
# Result files
# ----------------------------------------------------------------------------------------------


def run_path(out_dir: Path, name: str, seed: int) -> Path:
    """Where the result of (``name``, ``seed``) lives: ``out_dir/name/seed-0007.json``."""
    return Path(out_dir) / name / f"seed-{seed:04d}.json"


def _git(*args: str, cwd: Path) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout


def git_state(exclude: str | os.PathLike | None = None) -> tuple[str | None, bool | None]:
    """The package's git commit and whether its working tree is clean.

    Clean means: no tracked file modified and no untracked file, apart from those under
    ``exclude`` (the results folder a grid is writing into). ``(None, None)`` outside git.
    """
    here = Path(__file__).parent
    commit = (_git("rev-parse", "HEAD", cwd=here) or "").strip() or None
    top = (_git("rev-parse", "--show-toplevel", cwd=here) or "").strip()
    if commit is None or not top:
        return commit, None
    pathspec = ["--", "."]
    if exclude is not None:
        excluded = Path(os.path.abspath(exclude))
        try:
            relative = excluded.relative_to(Path(top).resolve())
            pathspec.append(f":(exclude){relative.as_posix()}")
        except ValueError:
            pass  # the results folder is outside the repository
    status = _git("status", "--porcelain", *pathspec, cwd=Path(top))
    return commit, None if status is None else status.strip() == ""


def _config_to_dict(config: DQNConfig) -> dict:
    data = dataclasses.asdict(config)
    data["hidden_sizes"] = list(config.hidden_sizes)
    return data


def _config_from_dict(data: dict) -> DQNConfig:
    data = dict(data)
    data["hidden_sizes"] = tuple(data["hidden_sizes"])
    return DQNConfig(**data)


def _floats(values: np.ndarray, digits: int = 6) -> list:
    """Floats rounded to ``digits`` significant digits; NaN as JSON null."""
    return [None if not math.isfinite(v) else float(f"{v:.{digits}g}") for v in values.tolist()]


def _result_record(result, meta: dict) -> dict:
    """A JSON-ready record of one :class:`~dqn_lessons.train.TrainResult`."""
    config = result.config
    scored = len(result.scored)
    return {
        "format": FORMAT,
        "name": config.name,
        "seed": config.seed,
        "config": _config_to_dict(config),
        "scores": result.scores.tolist(),
        "epsilons": _floats(result.epsilons),
        "losses": _floats(result.losses),
        "steps": int(result.steps),
        "seconds": round(float(result.seconds), 3),
        "learning_started": int(result.learning_started),
        "scoring_started": int(result.scoring_started),
        "complete": bool(scored >= config.episodes),
        **meta,
    }


PINNED_PATHS = {"MKL_CBWR": "AVX2", "ATEN_CPU_CAPABILITY": "avx2"}
"""The code paths :func:`pin_numeric_paths` asks MKL and torch for, by environment variable."""


def _cpuinfo() -> dict:
    """The first processor's fields of ``/proc/cpuinfo`` (empty where there is none)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            text = info.read().split("\n\n")[0]
    except OSError:
        return {}
    return {
        key.strip(): value.strip()
        for key, _, value in (line.partition(":") for line in text.splitlines())
    }


def pin_numeric_paths(environ=None, cpu_flags: str | None = None) -> dict:
    """Ask MKL and torch for their AVX2 code paths on any x86-64 processor that has AVX2.

    MKL and torch choose their vector code by the processor: AVX2 on one machine, AVX-512 on
    another, and each path rounds in its own order, so one config and seed give two different
    runs (a re-run on another machine parts after some ten thousand steps:
    ``results/paper/README.md``). ``MKL_CBWR=AVX2`` (MKL's conditional numerical
    reproducibility) and ``ATEN_CPU_CAPABILITY=avx2`` fix both to AVX2, which this machine
    class uses anyway (the same numbers, bit for bit, with and without). They must be set before
    torch is loaded: the command line calls this first, and every worker process of
    :func:`default_executor` on start. A variable already set is left alone; on a processor
    without AVX2 and FMA (or not x86-64) nothing is set.

    Returns:
        the variables (name → value) as they now are in ``environ``, or ``{}``.

    >>> env = {}
    >>> pin_numeric_paths(env, cpu_flags="fpu sse2 avx fma avx2")
    {'MKL_CBWR': 'AVX2', 'ATEN_CPU_CAPABILITY': 'avx2'}
    >>> pin_numeric_paths({}, cpu_flags="fpu sse2 avx")  # no AVX2: left to the libraries
    {}
    """
    environ = os.environ if environ is None else environ
    flags = set((cpu_flags if cpu_flags is not None else _cpuinfo().get("flags", "")).split())
    if not {"avx2", "fma"} <= flags:
        return {}
    for name, value in PINNED_PATHS.items():
        environ.setdefault(name, value)
    return {name: environ[name] for name in PINNED_PATHS}


def machine_record() -> dict:
    """The processor and numerical libraries a run was made with (``machine`` in a result file).

    Same config and seed give the same numbers *on the same kind of machine*: matrix products
    (MKL) and torch's own kernels pick their vector code by the processor (AVX2, AVX-512, …),
    and each rounds in its own order. Over hundreds of thousands of steps one flipped argmax is
    enough for a run to part, so ``verify`` names both machines when a re-run differs.
    ``pinned`` is what :func:`pin_numeric_paths` asked for (None where it did not).

    >>> sorted(machine_record())
    ['avx512', 'cpu', 'cpu_capability', 'cpu_id', 'gymnasium', 'numpy', 'pinned', 'python', 'torch']
    """
    import platform

    import gymnasium
    import torch

    info = _cpuinfo()
    return {
        "cpu": info.get("model name") or platform.processor() or platform.machine(),
        "cpu_id": " ".join(
            f"{key} {info[key]}"
            for key in ("vendor_id", "cpu family", "model", "stepping")
            if key in info
        )
        or None,
        "avx512": "avx512f" in info.get("flags", "").split() if info else None,
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "pinned": {name: os.environ.get(name) for name in PINNED_PATHS},
        "torch": torch.__version__,
        "numpy": np.__version__,
        "gymnasium": gymnasium.__version__,
        "python": platform.python_version(),
    }


def run_meta(command: str, out_dir: str | os.PathLike | None = None) -> dict:
    """What every result file records about how it was made: the package version, the git
    commit, whether the working tree was clean (``git_clean``; the results folder itself does
    not count) and the command. The machine (:func:`machine_record`) is added by whoever
    trains the run: in a grid that is the worker, which may be another computer."""
    commit, clean = git_state(exclude=out_dir)
    return {
        "package_version": __version__,
        "git_commit": commit,
        "git_clean": clean,
        "command": command,
    }


def save_result(result, out_dir: str | os.PathLike, command: str) -> Path:
    """Write one :class:`~dqn_lessons.train.TrainResult` into a results folder (atomically)."""
    created = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    meta = {**run_meta(command, out_dir), "machine": machine_record(), "created": created}
    record = _result_record(result, meta)
    path = run_path(Path(out_dir), record["name"], record["seed"])
    write_atomically(path, record)
    return path


def write_atomically(path: Path, record: dict) -> None:
    """Write ``record`` as JSON to ``path`` through a temporary file and a rename, so a
    reader (or an interrupted run) never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(record, f, separators=(",", ":"))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _array(record: dict, key: str, dtype) -> np.ndarray:
    values = record[key]
    if not isinstance(values, list):
        raise ValueError(f"{key!r} must be a list")
    if dtype is np.float64:
        values = [math.nan if v is None else v for v in values]
    elif any(isinstance(v, bool) or not isinstance(v, int) for v in values):
        raise ValueError(f"{key!r} must be whole numbers (episode lengths)")
    return np.asarray(values, dtype=dtype)


def load_run(path: str | os.PathLike) -> Run:
    """Read one result file. Raises ValueError naming the file and what is wrong with it."""
    path = Path(path)
    try:
        record = json.loads(path.read_text())
        if not isinstance(record, dict) or record.get("format") != FORMAT:
            raise ValueError(f"not a {FORMAT} result (format={record.get('format')!r})")
        config = _config_from_dict(record["config"])
        scores = _array(record, "scores", np.int64 if config.scores_by_length else np.float64)
        epsilons = _array(record, "epsilons", np.float64)
        losses = _array(record, "losses", np.float64)
        if not (scores.ndim == epsilons.ndim == losses.ndim == 1) or not (
            len(scores) == len(epsilons) == len(losses)
        ):
            raise ValueError("scores, epsilons and losses must be 1-D lists of one length")
        meta_keys = ("package_version", "git_commit", "git_clean", "command", "created", "machine")
        return Run(
            name=str(record["name"]),
            seed=int(record["seed"]),
            config=config,
            scores=scores,
            epsilons=epsilons,
            losses=losses,
            steps=int(record["steps"]),
            seconds=float(record["seconds"]),
            learning_started=int(record["learning_started"]),
            scoring_started=int(record["scoring_started"]),
            complete=bool(record["complete"]),
            meta={k: record.get(k) for k in meta_keys},
        )
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        reason = f"missing field {error}" if isinstance(error, KeyError) else str(error)
        raise ValueError(f"{path}: unreadable result file: {reason}") from error


def load_results(path: str | os.PathLike) -> Results:
    """Load every result file under ``path`` (a folder as written by :func:`run_grid`).

    A file that cannot be read is reported by name (a warning, and ``Results.errors``); the
    others are still loaded.

    Returns:
        :class:`Results`: ``{config name: [Run, ...]}`` with runs sorted by seed.

    Raises:
        ValueError: if ``path`` is not a folder.
    """
    root = Path(path)
    if not root.is_dir():
        raise ValueError(f"path must be a results folder, got {str(root)!r} (not a directory)")
    runs: dict[str, list[Run]] = {}
    errors: dict[str, str] = {}
    for file in sorted(root.rglob("seed-*.json")):
        try:
            run = load_run(file)
        except ValueError as error:
            errors[str(file)] = str(error)
            warnings.warn(str(error), stacklevel=2)
            continue
        runs.setdefault(run.name, []).append(run)
    ordered = {name: sorted(rs, key=lambda r: r.seed) for name, rs in sorted(runs.items())}
    return Results(ordered, errors=errors)


# ----------------------------------------------------------------------------------------------
# The grid
# ----------------------------------------------------------------------------------------------


def resolve_configs(configs: Iterable[str | DQNConfig] | Mapping[str, DQNConfig]) -> list:
    """Names of known configs (:data:`KNOWN_CONFIGS`: ``PAPER_CONFIGS``, ``PAPER_TEXT_CONFIGS``,
    ``PAPER_CODE_CONFIGS``, ``BEYOND_CONFIGS``, ``BEYOND_CARTPOLE_CONFIGS``,
    ``SLOW_PER_CONFIGS``; every config of the :data:`SUITES`) and/or DQNConfig objects → a list
    of DQNConfigs.

    Raises:
        ValueError: for an unknown name (listing the known ones) or two configs with one name.
    """
    if isinstance(configs, Mapping):
        configs = list(configs.values())
    if isinstance(configs, (str, DQNConfig)):
        configs = [configs]
    resolved = []
    for item in configs:
        if isinstance(item, DQNConfig):
            resolved.append(item)
        elif isinstance(item, str) and item in KNOWN_CONFIGS:
            resolved.append(KNOWN_CONFIGS[item])
        else:
            raise ValueError(f"configs: unknown config {item!r}; known: {', '.join(KNOWN_CONFIGS)}")
    names = [c.name for c in resolved]
    if len(set(names)) != len(names):
        raise ValueError(f"configs: names must be distinct, got {names}")
    if not resolved:
        raise ValueError("configs must name at least one config")
    return resolved


def _run_group(
    config: DQNConfig, seeds: Sequence[int], meta: dict, slots: int | None = None
) -> tuple[list[dict], float]:
    """Train ``config`` for ``seeds`` (in one process, at most ``slots`` at once) and return
    their JSON-ready records and the task's wall time in seconds.

    Top-level, so that process pools and Dask can pickle it. Always ``train_many``, even for
    one seed: its seeds are independent slices, so a run's numbers do not depend on which
    other seeds shared its task (a resumed grid redoes a run exactly). The single-agent
    ``train`` rounds differently (one stacked forward instead of batched products) and would
    give another, equally valid, run.
    """
    from .batched import train_many

    start = time.perf_counter()
    results = train_many(config, seeds, progress=False, slots=slots)
    seconds = time.perf_counter() - start
    created = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    # the machine of the worker that trained them (a Dask worker may be another computer)
    meta = {**meta, "machine": machine_record(), "created": created}
    return [_result_record(r, meta) for r in results], seconds


def default_executor(workers: int | None = None) -> concurrent.futures.Executor:
    """Local worker processes (``spawn``: a clean interpreter each), one per core by default,
    each with MKL's and torch's code paths pinned (:func:`pin_numeric_paths`)."""
    workers = workers or os.cpu_count() or 1
    return concurrent.futures.ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=pin_numeric_paths,  # runs before the worker loads torch
    )


def run_grid(
    configs,
    seeds: Iterable[int],
    out_dir: str | os.PathLike,
    executor: concurrent.futures.Executor | None = None,
    progress: bool = True,
    *,
    quick: bool = False,
    seeds_per_task: int = 10,
    command: str | None = None,
    force: bool = False,
    on_group: Callable[[str], None] | None = None,
    slots: int | None = None,
) -> list[Path]:
    """Run every (config, seed) pair under the protocol; skip pairs already on disk.

    Args:
        configs: names of :data:`KNOWN_CONFIGS` (Table 1's, the text's modE, the code's
            network and bins, lesson 09's, lesson 10's grid and its follow-up: any suite of
            :data:`SUITES`, ``paper``, ``beyond`` or ``slow_per``) and/or DQNConfig objects
            (their ``name`` names the result folder); the protocol (:func:`protocol_config`, or
            :func:`quick_config` when ``quick``) is applied to each.
        seeds: distinct ints >= 0.
        out_dir: the results folder; ``out_dir/<name>/seed-<seed>.json`` per run.
        executor: any ``concurrent.futures.Executor``; None: local processes, one per core
            (created and shut down here). For Dask:
            ``run_grid(..., executor=distributed.Client(address).get_executor())``.
        progress: a ``tqdm.auto`` bar over runs.
        quick: tiny budgets through the same code (CI, quick mode).
        seeds_per_task: seeds trained in one task (``train_many``); their files are written
            when the task ends.
        slots: at most this many of a task's seeds train at once (default: all of them);
            when one finishes, the task's next seed takes its slot (``train_many``'s
            ``slots``), so the group does not run its last seeds nearly alone. A seed's
            numbers do not depend on it.
        command: recorded in each file (the CLI passes its own command line).
        force: rerun pairs whose files exist too (each file is replaced atomically when its
            group finishes, so an interrupted forced run leaves old or new files, never half).
        on_group: called with one line per finished group (:func:`group_rate`): its seeds,
            seed-steps, wall time and time per seed-step, the rate to set beside
            ``benchmarks/bench_train_many.py``'s (the CLI prints it).

    Returns:
        The paths of all requested runs' files (existing and new), in (config, seed) order.
    """
    configs = resolve_configs(configs)
    seeds = check_seeds(seeds)
    check_int("seeds_per_task", seeds_per_task, 1)
    if slots is not None:
        check_int("slots", slots, 1)
    out_dir = Path(out_dir)
    prepare = quick_config if quick else protocol_config
    meta = run_meta(
        command or f"run_grid(configs={[c.name for c in configs]}, seeds={seeds}, quick={quick})",
        out_dir,
    )
    tasks = []
    for config in configs:
        missing = [s for s in seeds if force or not run_path(out_dir, config.name, s).exists()]
        for start in range(0, len(missing), seeds_per_task):
            tasks.append((prepare(config), missing[start : start + seeds_per_task]))

    total = len(configs) * len(seeds)
    bar = tqdm(
        total=total,
        initial=total - sum(len(s) for _, s in tasks),
        desc="runs",
        disable=not progress,
        unit="run",
    )
    own_executor = executor is None and bool(tasks)
    if own_executor:
        executor = default_executor(min(len(tasks), os.cpu_count() or 1))
    try:
        futures = [executor.submit(_run_group, cfg, group, meta, slots) for cfg, group in tasks]
        for future in concurrent.futures.as_completed(futures):
            records, seconds = future.result()
            for record in records:
                write_atomically(run_path(out_dir, record["name"], record["seed"]), record)
                bar.update(1)
            if on_group is not None and records:
                on_group(group_rate(records, seconds))
    finally:
        if own_executor:
            executor.shutdown(cancel_futures=True)
        bar.close()
    return [run_path(out_dir, c.name, s) for c in configs for s in seeds]


def group_rate(records: Sequence[Mapping], seconds: float | None = None) -> str:
    """One line on a finished group of seeds (result records of one config): its seeds, its
    seed-steps, its wall time and the wall time per seed-step.

    ``seconds``: the task's wall time; default the slowest seed's ``seconds`` (right for a
    group whose seeds all started together: it ran until its last seed finished).

    >>> group_rate([{"name": "cl1", "seed": 3, "steps": 250_000, "seconds": 100.0},
    ...             {"name": "cl1", "seed": 4, "steps": 150_000, "seconds": 60.0}])
    'cl1 seeds 3, 4: 0.40 M seed-steps in 100 s, 0.250 ms per seed-step'
    """
    steps = sum(int(r["steps"]) for r in records)
    if seconds is None:
        seconds = max(float(r["seconds"]) for r in records)
    seeds = ", ".join(str(r["seed"]) for r in records)
    rate = 1000 * seconds / steps if steps else float("nan")
    return (
        f"{records[0]['name']} seeds {seeds}: {steps / 1e6:.2f} M seed-steps in {seconds:.0f} s, "
        f"{rate:.3f} ms per seed-step"
    )


def present_runs(configs, seeds: Iterable[int], out_dir: str | os.PathLike) -> int:
    """How many of the requested (config, seed) result files already exist in ``out_dir``."""
    names = [c.name for c in resolve_configs(configs)]
    return sum(run_path(Path(out_dir), n, s).exists() for n in names for s in check_seeds(seeds))


# ----------------------------------------------------------------------------------------------
# Verify, don't trust
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Verification:
    """The outcome of re-running one stored run.

    Attributes:
        name, seed: the run.
        match: the re-run's scores equal the stored ones exactly (and so do steps and the
            episode where scoring began).
        detail: a sentence: the score, or where the two first differ.
        meta: the stored file's metadata (commit, clean tree, version, command).
    """

    name: str
    seed: int
    match: bool
    detail: str
    meta: dict


def _verify_group(config: DQNConfig, seeds: Sequence[int]) -> list[dict]:
    """Re-run stored runs of one config (top-level: pickled by process pools)."""
    from .batched import train_many

    machine = machine_record()
    return [
        {
            "scores": r.scores.tolist(),
            "steps": int(r.steps),
            "scoring_started": int(r.scoring_started),
            "machine": machine,
        }
        for r in train_many(config, seeds, progress=False)
    ]


def _describe_machine(machine: Mapping) -> str:
    pinned = machine.get("pinned") or {}
    paths = ", ".join(f"{k}={v}" for k, v in pinned.items() if v) or "paths not pinned"
    return (
        f"{machine.get('cpu')} [{machine.get('cpu_id')}] ({machine.get('cpu_capability')}, "
        f"{paths}, torch {machine.get('torch')}, numpy {machine.get('numpy')}, gymnasium "
        f"{machine.get('gymnasium')})"
    )


def machine_difference(stored: Mapping | None, here: Mapping | None) -> str:
    """A sentence on where two machine records differ (the parts that decide rounding), for a
    mismatch: a different processor or library is a possible cause; the same one is not.

    >>> a = {"cpu": "Intel Xeon", "cpu_capability": "AVX512", "torch": "2.13.0+cpu"}
    >>> machine_difference(a, a).startswith("made and re-run on the same kind of machine")
    True
    >>> "made on Intel Xeon [None] (AVX512, paths not pinned, torch 2.13.0+cpu" in (
    ...     machine_difference(a, dict(a, cpu="AMD EPYC", cpu_capability="AVX2")))
    True
    >>> machine_difference(a, dict(a, cpu_id="GenuineIntel 6 85", pinned={})).startswith(
    ...     "made and re-run on the same kind")  # keys the older file lacks do not count
    True
    """
    if here is None:
        return ""
    if not stored:
        return (
            "the file does not record its machine (made before result files did); a different "
            "processor or library version rounds differently, so this alone is no proof of a bug"
        )
    # Only what both records hold: a file made before a key was recorded (``cpu_id`` and
    # ``pinned`` came later) is not "another machine" for lacking it.
    keys = [
        k
        for k in ("cpu", "cpu_id", "cpu_capability", "pinned", "torch", "numpy", "gymnasium")
        if k in stored and k in here
    ]
    if all(stored[k] == here[k] for k in keys):
        return (
            "made and re-run on the same kind of machine (as far as the records tell): look "
            "for a change in the code"
        )
    return (
        f"made on {_describe_machine(stored)}, re-run on {_describe_machine(here)}: another "
        "processor or library rounds differently, so bitwise equality is not expected"
    )


def _compare(run: Run, fresh: dict) -> Verification:
    stored, again = run.scores.tolist(), fresh["scores"]
    if (
        stored == again
        and run.steps == fresh["steps"]
        and (run.scoring_started == fresh["scoring_started"])
    ):
        detail = f"match: {len(stored)} episodes, {run.steps:,} steps"
        if run.scored.size:
            detail += f", score {run.score:.1f}"
        return Verification(run.name, run.seed, True, detail, run.meta)
    first = next(
        (i for i, (a, b) in enumerate(zip(stored, again, strict=False)) if a != b),
        min(len(stored), len(again)),
    )
    detail = (
        f"MISMATCH: {len(stored)} stored episodes vs {len(again)} re-run, first difference at "
        f"episode {first}"
    )
    if first < min(len(stored), len(again)):
        detail += f" ({stored[first]} stored vs {again[first]} re-run)"
    why = machine_difference(run.meta.get("machine"), fresh.get("machine"))
    if why:
        detail += f"; {why}"
    return Verification(run.name, run.seed, False, detail, run.meta)


def verify_runs(
    path: str | os.PathLike,
    configs: Iterable[str] | None = None,
    sample: int | None = None,
    executor: concurrent.futures.Executor | None = None,
    progress: bool = False,
    seeds: Iterable[int] | None = None,
) -> list[Verification]:
    """Re-run stored runs from the config saved in their files; compare the scores exactly.

    Args:
        path: a results folder (as written by :func:`run_grid`).
        configs: names of the configs to check (default: every config in the folder).
        sample: check only the first ``sample`` seeds of each config (default: all).
        executor: runs one task per config (default: in this process, one after another).
        progress: a ``tqdm.auto`` bar over configs.
        seeds: check only these seeds of each config (default: all); every config checked
            must hold each of them. With ``sample``, the first ``sample`` of these.

    Returns:
        One :class:`Verification` per checked run, in (config, seed) order.

    Raises:
        ValueError: for a missing folder, an unknown config name, a bad ``sample``, or a seed
            of ``seeds`` that a checked config has no run of.
    """
    results = load_results(path)
    wanted = None if seeds is None else set(check_seeds(seeds))
    if configs is not None:
        configs = list(configs)
        unknown = [c for c in configs if c not in results]
        if unknown:
            raise ValueError(
                f"configs: no runs of {', '.join(unknown)} in {path}; present: "
                f"{', '.join(results) or 'none'}"
            )
    else:
        configs = list(results)
    if sample is not None:
        check_int("sample", sample, 1)
    groups = []
    for name in configs:
        runs = results[name]
        if wanted is not None:
            missing = sorted(wanted - {r.seed for r in runs})
            if missing:
                raise ValueError(
                    f"seeds: {name} has no run of seed {', '.join(map(str, missing))} in {path}"
                )
            runs = [r for r in runs if r.seed in wanted]
        runs = runs[:sample] if sample else runs
        base = runs[0].config
        stray = [r.seed for r in runs if replace(r.config, seed=base.seed) != base]
        if stray:  # runs of one name with different configs: re-run them one by one
            groups.extend((r.config, [r]) for r in runs)
        else:
            groups.append((base, runs))
    verifications: list[Verification] = []
    bar = tqdm(total=len(groups), desc="verify", disable=not progress, unit="config")
    if executor is None:
        outcomes = [_verify_group(cfg, [r.seed for r in runs]) for cfg, runs in groups]
        bar.update(len(groups))
    else:
        futures = [
            executor.submit(_verify_group, cfg, [r.seed for r in runs]) for cfg, runs in groups
        ]
        outcomes = []
        for future in futures:
            outcomes.append(future.result())
            bar.update(1)
    bar.close()
    for (_, runs), fresh in zip(groups, outcomes, strict=True):
        verifications.extend(_compare(run, again) for run, again in zip(runs, fresh, strict=True))
    return verifications


def median_run(runs: Sequence):
    """The run whose score is the median of its config's runs (the lower one for an even count).

    Raises:
        ValueError: for no runs.
    """
    runs = list(runs)
    if not runs:
        raise ValueError("runs must hold at least one run")
    ordered = sorted(runs, key=lambda run: run.score)
    return ordered[(len(ordered) - 1) // 2]
