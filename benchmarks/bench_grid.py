"""A real grid task beside ``train_many``'s own benchmark, in one run, on one core.

``bench_train_many.py`` times ``train_many`` over a fixed number of steps per seed, every seed
running from the first step to the last. A task of the reproduction grid is different: its
seeds stop when they have their 1000 scored episodes, after anything from about 20 000 to
350 000 steps, and a group of seeds started together then runs its last seeds nearly alone,
although a step of one seed costs almost as much as a step of six (the fixed cost of a
batched gradient step). This script measures, one after another in this process:

1. the benchmark's figure: ``train_many`` of the config, S seeds, ``--steps`` steps each;
2. a real task of lesson 08's protocol (``run_grid``'s ``_run_group``) without slots: the
   seeds in groups of S, each group running until its last seed finishes;
3. the same seeds in one task with S slots: when a seed finishes, the next takes its slot;

and prints the wall time and the process's CPU time per seed-step of each, their ratios to 1,
and whether 2 and 3 gave every seed the same scores (they must: a seed's numbers do not depend
on its group). The CPU time counts only this process's work, so its ratios hold even when other
processes share the cores (the wall-time ratios then mix the code with the load). Then it
projects the wall time of ``reproduce --seeds 32`` of Table 1's seven configs on two worker
processes from the measured rate of 3 and the shipped runs' lengths.

    python benchmarks/bench_grid.py [--config norm8] [--seeds 8] [--slots 4] [--steps 6000]
    python benchmarks/bench_grid.py --quick     # the same code on tiny budgets (seconds)

On a shared machine read the CPU columns: other processes on the same cores slow the wall
time of all three parts, and by different amounts when the load changes between them.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from dqn_lessons.batched import train_many
from dqn_lessons.config import PAPER_CONFIGS
from dqn_lessons.experiments import _run_group, protocol_config, quick_config

TABLE_1 = ("cl1", "quant", "modE", "rec4", "rec8", "norm4", "norm8")
RESULTS = Path(__file__).resolve().parents[1] / "results" / "paper"


def benchmark_rate(name: str, n_seeds: int, steps: int) -> tuple[float, float]:
    """Wall and CPU ms per seed-step of ``train_many`` over a fixed budget (bench_train_many's
    way)."""
    config = replace(PAPER_CONFIGS[name], episodes=10**9, max_steps=steps)
    start, cpu = time.perf_counter(), time.process_time()
    train_many(config, list(range(n_seeds)), progress=False)
    seed_steps = steps * n_seeds
    return (
        1e3 * (time.perf_counter() - start) / seed_steps,
        1e3 * (time.process_time() - cpu) / seed_steps,
    )


def task_rate(config, seeds: list[int], group: int, slots: int | None):
    """ms per seed-step of real grid tasks: ``seeds`` in tasks of ``group``, ``slots`` at once."""
    records, seconds = [], 0.0
    cpu = time.process_time()
    for start in range(0, len(seeds), group):
        done, wall = _run_group(config, seeds[start : start + group], {}, slots)
        records += done
        seconds += wall
    cpu = time.process_time() - cpu
    steps = sum(r["steps"] for r in records)
    scores = {r["seed"]: r["scores"] for r in records}
    return 1e3 * seconds / steps, 1e3 * cpu / steps, seconds, steps, scores


def shipped_steps_per_run() -> float | None:
    """The mean length (env steps) of the shipped Table 1 runs, or None if there are none."""
    steps = [
        json.loads(path.read_text())["steps"]
        for name in TABLE_1
        for path in sorted((RESULTS / name).glob("seed-*.json"))
    ]
    return float(np.mean(steps)) if steps else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="norm8", choices=sorted(PAPER_CONFIGS))
    parser.add_argument("--seeds", type=int, default=8, help="seeds of the real task (8)")
    parser.add_argument("--slots", type=int, default=4, help="seeds at once, S (4)")
    parser.add_argument("--steps", type=int, default=6000, help="benchmark steps per seed")
    parser.add_argument("--first-seed", type=int, default=100, help="first seed (100)")
    parser.add_argument("--quick", action="store_true", help="tiny budgets: a smoke run")
    args = parser.parse_args()
    if not 1 <= args.slots <= args.seeds:
        raise SystemExit(f"--slots must be in [1, --seeds], got {args.slots}")
    base = PAPER_CONFIGS[args.config]
    config = quick_config(base) if args.quick else protocol_config(base)
    steps = 1500 if args.quick else args.steps
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    print(
        f"{args.config}: {args.seeds} seeds of lesson 08's protocol"
        + (" (quick budgets)" if args.quick else "")
        + f", S = {args.slots}; benchmark {steps} steps a seed\n"
    )

    bench, bench_cpu = benchmark_rate(args.config, args.slots, steps)
    rows = [
        (f"benchmark: train_many, S = {args.slots}, {steps} steps", bench, bench_cpu, None, None)
    ]
    grouped, grouped_cpu, grouped_s, grouped_steps, grouped_scores = task_rate(
        config, seeds, args.slots, None
    )
    rows.append(
        (f"real tasks: groups of {args.slots}", grouped, grouped_cpu, grouped_s, grouped_steps)
    )
    slotted, slotted_cpu, slotted_s, slotted_steps, slotted_scores = task_rate(
        config, seeds, args.seeds, args.slots
    )
    rows.append(
        (
            f"real task: {args.seeds} seeds, {args.slots} slots",
            slotted,
            slotted_cpu,
            slotted_s,
            slotted_steps,
        )
    )

    print(
        f"{'run':40s} {'wall ms/step':>12s} {'x bench':>8s} {'CPU ms/step':>12s} {'x bench':>8s}"
        f" {'wall s':>7s} {'M steps':>8s}"
    )
    for label, rate, cpu_rate, seconds, n_steps in rows:
        wall = "" if seconds is None else f"{seconds:7.0f}"
        million = "" if n_steps is None else f"{n_steps / 1e6:8.2f}"
        print(
            f"{label:40s} {rate:12.3f} {rate / bench:7.2f}x {cpu_rate:12.3f}"
            f" {cpu_rate / bench_cpu:7.2f}x {wall:>7s} {million:>8s}"
        )
    print(
        "(ms/step: per seed-step; CPU: this process's CPU time, which other processes do not move)"
    )
    same = grouped_scores == slotted_scores
    print(f"\nslots gave every seed the same scores as groups: {same}")
    print(
        f"slots / groups, time per seed-step: wall {slotted / grouped:.2f}, "
        f"CPU {slotted_cpu / grouped_cpu:.2f} (below 1: slots are faster)"
    )

    per_run = shipped_steps_per_run()
    if per_run is not None and not args.quick:
        seed_steps = len(TABLE_1) * 32 * per_run
        hours = seed_steps * slotted / 1e3 / 3600 / 2
        print(
            f"\nreproduce --seeds 32 of Table 1 ({len(TABLE_1)} configs, {per_run / 1e3:.0f} k "
            f"steps a run on average in results/paper): {seed_steps / 1e6:.0f} M seed-steps; at "
            f"{slotted:.3f} ms per seed-step (wall) on each of 2 workers ≈ {hours:.1f} h"
        )
    if not same:
        raise SystemExit("slots changed a seed's scores")


if __name__ == "__main__":
    main()
