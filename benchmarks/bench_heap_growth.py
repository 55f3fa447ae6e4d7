"""The resident memory of ``train_many`` on LunarLander, with and without heap trimming.

On LunarLander the C heap of a ``train_many`` process grew by about 0.3 MB per step with 10
seeds until the machine ran out of memory (most likely fragmentation: Box2D's small allocations
split up the space the batched gradient step's tensors free; see
:func:`dqn_lessons.batched.release_free_memory`).
``train_many`` now calls glibc's ``malloc_trim`` every ``TRIM_EVERY`` steps. This script runs
the same group twice, each in a fresh process so that each starts from a clean heap: once as
shipped and once with the trimming switched off, and prints the growth of the resident size
and the time per step of each, and their ratios.

    python benchmarks/bench_heap_growth.py [--steps 3000] [--seeds 10]
        [--config lunarlander_uniform]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, os, sys, time
from dataclasses import replace
import dqn_lessons.batched as batched
from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS

name, steps, seeds, trim = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "on"
if not trim:
    batched.release_free_memory = lambda: False


def rss_mib():
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


config = replace(BEYOND_CARTPOLE_CONFIGS[name], max_steps=steps)
before, start = rss_mib(), time.perf_counter()
batched.train_many(config, list(range(seeds)), progress=False)
seconds = time.perf_counter() - start
print(json.dumps({"growth": rss_mib() - before, "ms_per_step": 1e3 * seconds / steps}))
"""


def run(config: str, steps: int, seeds: int, trim: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, config, str(steps), str(seeds), trim],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="lunarlander_uniform", help="a lesson-10 config")
    parser.add_argument("--steps", type=int, default=3000, help="steps of the group (>= 1000)")
    parser.add_argument("--seeds", type=int, default=10, help="seeds in the group")
    args = parser.parse_args()
    if args.steps < 1000:
        raise ValueError(f"steps must be >= 1000, got {args.steps}")
    if not sys.platform.startswith("linux"):
        raise ValueError(f"this benchmark reads /proc and needs Linux, got {sys.platform!r}")
    print(f"{args.config}, {args.seeds} seeds, {args.steps} steps, each run in a fresh process")
    results = {trim: run(args.config, args.steps, args.seeds, trim) for trim in ("off", "on")}
    for trim, r in results.items():
        print(
            f"trimming {trim:3s}: resident size grew by {r['growth']:7.1f} MiB, "
            f"{r['ms_per_step']:6.2f} ms per step"
        )
    off, on = results["off"], results["on"]
    print(
        f"growth on / off: {on['growth'] / max(off['growth'], 1e-9):.2f}; "
        f"time per step on / off: {on['ms_per_step'] / off['ms_per_step']:.2f}"
    )


if __name__ == "__main__":
    main()
