"""How ``train_many`` scales with the number of seeds S, and what the full grid would cost.

For S = 1, 4, 8, 16, 32 it trains the paper's cl1 for the same number of environment steps
per seed and prints the wall time per seed-step, next to the single-agent ``train`` measured in
the same run. Then it projects the wall time of the full reproduction (7 configurations × 10
seeds under lesson 08's protocol) from the S = 10 figure, and measures the peak resident
memory of a ``train_many`` run at S = 32 in a fresh subprocess.

    python benchmarks/bench_train_many.py [--steps N] [--quick]
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from dataclasses import replace

from dqn_lessons.batched import train_many
from dqn_lessons.config import PAPER_CONFIGS
from dqn_lessons.train import train

RSS_PROBE = """
import resource, sys
from dataclasses import replace
from dqn_lessons.batched import train_many
from dqn_lessons.config import PAPER_CONFIGS
steps = int(sys.argv[1])
config = replace(PAPER_CONFIGS["norm8"], episodes=10**9, max_steps=steps)
train_many(config, list(range(32)), progress=False)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)  # KiB on Linux
"""


def per_seed_step(steps: int, n_seeds: int) -> float:
    config = replace(PAPER_CONFIGS["cl1"], episodes=10**9, max_steps=steps)
    start = time.perf_counter()
    train_many(config, list(range(n_seeds)), progress=False)
    return (time.perf_counter() - start) / (steps * n_seeds)


def grid_steps_per_run(average_score: float = 250.0) -> float:
    """Env steps of one run of lesson 08's protocol at a given average score.

    1000 random steps before learning; learning steps until ε = 0.999^t ≤ 0.011; then
    1000 scored episodes of ``average_score`` steps each.
    """
    warm_up = 1000 + math.log(0.011) / math.log(0.999)
    return warm_up + 1000 * average_score


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6000, help="env steps per seed (>= 2000)")
    parser.add_argument("--quick", action="store_true", help="S = 1, 4 only; no RSS probe")
    args = parser.parse_args()
    sizes = (1, 4) if args.quick else (1, 4, 8, 10, 16, 32)

    single_config = replace(PAPER_CONFIGS["cl1"], episodes=10**9, max_steps=args.steps)
    single = train(single_config, progress=False).seconds / args.steps
    print(f"{args.steps} env steps per seed (the first 1000 are random, without learning)")
    print(f"{'run':28s} {'ms / seed-step':>15s} {'speed-up vs train':>18s}")
    print(f"{'train (one agent)':28s} {single * 1e3:15.3f} {1.0:17.2f}x")
    timings = {}
    for n in sizes:
        timings[n] = per_seed_step(args.steps, n)
        print(f"{f'train_many, S = {n}':28s} {timings[n] * 1e3:15.3f} {single / timings[n]:17.2f}x")

    if not args.quick:
        runs, per_run = 7 * 10, grid_steps_per_run()
        seed_steps = runs * per_run
        one_core = seed_steps * timings[10]
        print(
            f"\nfull grid: 7 configs × 10 seeds ≈ {seed_steps / 1e6:.1f} M seed-steps at an "
            f"average score of 250; at S = 10: {one_core / 60:.0f} min on one core, "
            f"≈ {one_core / 120:.0f} min with one process per core on 2 cores"
        )
        out = subprocess.run(
            [sys.executable, "-c", RSS_PROBE, str(args.steps)],
            capture_output=True,
            text=True,
            check=True,
        )
        print(
            f"peak RSS of train_many(norm8, S = 32): {int(out.stdout.split()[-1]) / 1024:.0f} MiB"
        )


if __name__ == "__main__":
    main()
