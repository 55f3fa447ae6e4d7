"""Our single-agent ``train`` and ``train_many`` against Stable-Baselines3's DQN, per env step.

Both run the paper's settings on the paper's CartPole, side by side in one process: one
gradient step per environment step, batch 64, memory 2000, a 2 × 64 ReLU MLP, γ 0.95, Adam
1e-3, learning after 1000 stored transitions, ε from 1 down to 0.001. SB3 has no "no target
network" switch; ``target_update_interval=1`` with ``tau=1`` is the closest (a copy every
step). SB3 is timed with torch on 1 thread and on its default, and the faster is the yardstick.

Goals (issue #4): ``train`` ≥ 2× faster than SB3 per env step; ``train_many`` at S = 16
≥ 10× faster per seed-step.

    pip install -r benchmarks/requirements.txt   # stable-baselines3, pandas
    python benchmarks/bench_vs_sb3.py [--steps N]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import torch

from dqn_lessons.agent import torch_threads
from dqn_lessons.batched import train_many
from dqn_lessons.config import PAPER_CONFIGS
from dqn_lessons.envs import make_cartpole
from dqn_lessons.train import train


def time_sb3(steps: int, threads: int) -> float:
    from stable_baselines3 import DQN

    with torch_threads(threads):
        model = DQN(
            "MlpPolicy",
            make_cartpole(),
            learning_rate=1e-3,
            buffer_size=2000,
            learning_starts=1000,
            batch_size=64,
            tau=1.0,
            gamma=0.95,
            train_freq=1,
            gradient_steps=1,
            target_update_interval=1,
            exploration_fraction=0.5,
            exploration_initial_eps=1.0,
            exploration_final_eps=0.001,
            policy_kwargs={"net_arch": [64, 64]},
            seed=0,
            device="cpu",
            verbose=0,
        )
        start = time.perf_counter()
        model.learn(total_timesteps=steps)
        return (time.perf_counter() - start) / steps


def time_train(steps: int) -> float:
    config = replace(PAPER_CONFIGS["cl1"], episodes=10**9, max_steps=steps)
    result = train(config, progress=False)
    return result.seconds / result.steps


def time_train_many(steps: int, n_seeds: int, threads: int = 1) -> float:
    config = replace(PAPER_CONFIGS["cl1"], episodes=10**9, max_steps=steps)
    start = time.perf_counter()
    results = train_many(config, list(range(n_seeds)), progress=False, threads=threads)
    return (time.perf_counter() - start) / sum(r.steps for r in results)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8000, help="env steps per run (>= 2000)")
    args = parser.parse_args()
    default_threads = torch.get_num_threads()
    sb3 = {t: time_sb3(args.steps, t) for t in sorted({1, default_threads})}
    yardstick = min(sb3.values())
    ours = time_train(args.steps)
    # one process, 1 thread (what each grid worker uses) and 2 threads (one process alone on
    # the 2-core machine: the batched products of 16 seeds are big enough to split)
    many = {t: time_train_many(args.steps, 16, threads=t) for t in (1, 2)}

    print(f"{args.steps} env steps per run; torch {torch.__version__}")
    print(f"{'what':42s} {'ms / env step':>14s} {'speed-up vs SB3':>16s}")
    for threads, value in sb3.items():
        label = f"Stable-Baselines3 DQN, {threads} thread(s)"
        print(f"{label:42s} {value * 1e3:14.3f} {yardstick / value:15.2f}x")
    print(f"{'dqn_lessons.train':42s} {ours * 1e3:14.3f} {yardstick / ours:15.2f}x   goal >= 2x")
    for threads, value in many.items():
        label = f"dqn_lessons.train_many, S = 16, {threads} thread(s)"
        print(f"{label:42s} {value * 1e3:14.3f} {yardstick / value:15.2f}x   goal >= 10x")


if __name__ == "__main__":
    main()
