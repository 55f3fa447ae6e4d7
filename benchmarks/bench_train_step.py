"""How close is one full training step to the bare cost of its learning step?

Measured side by side in one process, on the paper's settings (memory 2000, batch 64,
γ 0.95, Adam, 2 × 64 ReLU):

* floor: a bare torch forward + backward + Adam step on a fixed batch of 64 (two forwards:
  Q(s) and Q(s′)), the cheapest a DQN learning step can be written naively;
* agent.learn: our learning step alone (one stacked forward for Q(s) and Q(s′));
* train step: one whole step of ``dqn_lessons.train`` (act + env step + store + sample +
  learn), measured as the wall time of a training run divided by its learning steps
  (ε-greedy, uniform memory), and the same with each memory type.

Goal (issue #2): train step ≤ 1.3 × floor; memory's share of a step ≤ 10 %.

    python benchmarks/bench_train_step.py [--quick]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import torch

from dqn_lessons.agent import DQNAgent, torch_threads
from dqn_lessons.config import PAPER_CONFIGS
from dqn_lessons.memory import ReplayMemory
from dqn_lessons.train import build_memory, train


def median_time(fn, repeats: int, inner: int) -> float:
    """Median over ``repeats`` of the mean time of ``inner`` calls, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - start) / inner)
    return float(np.median(times))


def random_memory(memory, n: int, rng: np.random.Generator):
    states = rng.normal(0, 0.5, size=(n + 1, 4)).astype(np.float32)
    for i in range(n):
        memory.add(states[i], int(rng.integers(2)), 1.0, states[i + 1], bool(rng.random() < 0.05))
    return memory


def floor_step(batch, net_seed: int = 0):
    """A bare forward + backward + Adam step, written the plain way (two forwards)."""
    generator = torch.Generator().manual_seed(net_seed)
    net = torch.nn.Sequential(
        torch.nn.Linear(4, 64),
        torch.nn.ReLU(),
        torch.nn.Linear(64, 64),
        torch.nn.ReLU(),
        torch.nn.Linear(64, 2),
    )
    for p in net.parameters():
        with torch.no_grad():
            p.uniform_(-0.1, 0.1, generator=generator)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    s, s2 = torch.from_numpy(batch.states), torch.from_numpy(batch.next_states)
    a = torch.from_numpy(batch.actions).unsqueeze(1)
    r, d = torch.from_numpy(batch.rewards), torch.from_numpy(batch.terminated)

    def step():
        with torch.no_grad():
            y = r + 0.95 * (1 - d) * net(s2).max(1).values
        q = net(s).gather(1, a).squeeze(1)
        loss = torch.nn.functional.mse_loss(q, y)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    return step


def per_learning_step(config) -> float:
    result = train(config, progress=False)
    learning_steps = result.steps - config.learning_starts
    return result.seconds / learning_steps, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small budgets (a smoke run)")
    args = parser.parse_args()
    repeats, inner = (3, 200) if args.quick else (7, 1000)
    steps = 3000 if args.quick else 21000

    rng = np.random.default_rng(0)
    memory = random_memory(ReplayMemory(2000, 4, seed=1), 2000, rng)
    batch = memory.sample(64)
    default_threads = torch.get_num_threads()
    floors = {}
    for threads in sorted({1, default_threads}):
        with torch_threads(threads):
            floors[threads] = median_time(floor_step(batch), repeats, inner)
    # The yardstick is the faster of the two floors, so the ratio is not flattered.
    floor = min(floors.values())
    torch.set_num_threads(1)  # what train() uses
    agent = DQNAgent(4, 2, PAPER_CONFIGS["cl1"], np.random.default_rng(0))
    learn = median_time(lambda: agent.learn(batch), repeats, inner)
    state, probe_state = batch.states[0], batch.states[1]
    act = median_time(lambda: agent.act(state, 0.0), repeats, inner)

    print(f"torch {torch.__version__}; train() runs torch on 1 thread")
    print(f"{'what':44s} {'ms':>8s} {'× floor':>8s}")
    for threads, value in floors.items():
        label = f"floor: bare fwd+bwd+Adam, {threads} thread(s)"
        print(f"{label:44s} {value * 1e3:8.3f} {value / floor:8.2f}")
    print(f"{'agent.learn (1 stacked forward)':44s} {learn * 1e3:8.3f} {learn / floor:8.2f}")
    print(f"{'agent.act (greedy, one state)':44s} {act * 1e3:8.3f} {act / floor:8.2f}")

    for name in ("cl1", "quant", "norm8"):
        config = replace(PAPER_CONFIGS[name], episodes=10**9, max_steps=steps)
        mem = random_memory(build_memory(config, 4, np.random.default_rng(2)), 2000, rng)
        add = median_time(lambda m=mem: m.add(state, 1, 1.0, probe_state, False), repeats, inner)
        sample = median_time(lambda m=mem: m.sample(64, state=probe_state), repeats, inner)
        step, _ = per_learning_step(config)
        share = (add + sample) / step
        print(
            f"{'train step ' + name + ' (act+env+store+sample+learn)':44s} {step * 1e3:8.3f} "
            f"{step / floor:8.2f}   memory add {add * 1e6:6.1f} µs, sample {sample * 1e6:6.1f} µs"
            f" = {share:5.1%} of the step"
        )
    print("goal: train step (cl1) <= 1.30 x floor; memory share <= 10 %")


if __name__ == "__main__":
    main()
