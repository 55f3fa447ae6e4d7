"""Our single-agent ``train`` and ``train_many`` against Stable-Baselines3's DQN, per env step.

Both run the paper's settings on the paper's CartPole, side by side in one process: one
gradient step per environment step, batch 64, memory 2000, a 2 × 64 ReLU MLP, γ 0.95, Adam
1e-3, learning after 1000 stored transitions, ε from 1 down to 0.001. SB3 has no "no target
network" switch; ``target_update_interval=1`` with ``tau=1`` is the closest (a copy every
step). SB3 is timed with torch on 1 thread and on its default, and the faster is the yardstick.

Goals (issue #4): ``train`` ≥ 2× faster than SB3 per env step; ``train_many`` at S = 16
≥ 10× faster per seed-step.

``--tasks acrobot,mountaincar,lunarlander`` (or ``all``) also times lesson 10's tasks at the
RL Baselines3 Zoo's tuned settings (:func:`dqn_lessons.config.zoo_config`: a 2 × 256 MLP,
batch 128, Huber loss, clipping at 10, ``train_freq`` × ``gradient_steps``): SB3 with exactly
the Zoo's values, beside ``train`` and ``train_many`` with S = 10 (the grid's group) on the
same task (goal: ≥ 2× faster per env step). Its last column is a floor: a bare torch gradient
step at the Zoo's sizes (target forward, forward, Huber, backward, clipping, fused Adam, one
thread, no environment, no memory), times the Zoo's gradient steps per env step. No
implementation of those settings can be faster per env step than that on one core, so
SB3 / floor is the largest speed-up one seed at a time could reach.

    pip install -r benchmarks/requirements.txt   # stable-baselines3, pandas
    python benchmarks/bench_vs_sb3.py [--steps N] [--tasks all]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import torch

from dqn_lessons.agent import torch_threads
from dqn_lessons.batched import train_many
from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS, PAPER_CONFIGS, ZOO_HYPERPARAMETERS
from dqn_lessons.envs import make_cartpole, make_env
from dqn_lessons.tasks import TASKS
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


def time_sb3_task(task: str, steps: int, threads: int) -> float:
    """SB3's DQN with the Zoo's values for ``task``, as the Zoo would run it."""
    from stable_baselines3 import DQN

    env_id = TASKS[task].env_id
    zoo = ZOO_HYPERPARAMETERS[env_id]
    lr, batch, size, starts, gamma = (
        zoo.learning_rate,
        zoo.batch_size,
        zoo.buffer_size,
        zoo.learning_starts,
        zoo.gamma,
    )
    target, freq, grad = zoo.target_update_interval, zoo.train_freq, zoo.gradient_steps
    fraction, final = zoo.exploration_fraction, zoo.exploration_final_eps
    with torch_threads(threads):
        model = DQN(
            "MlpPolicy",
            make_env(env_id),
            learning_rate=lr,
            buffer_size=size,
            learning_starts=starts,
            batch_size=batch,
            gamma=gamma,
            target_update_interval=target,
            train_freq=freq,
            gradient_steps=grad,
            exploration_fraction=fraction,
            exploration_final_eps=final,
            policy_kwargs={"net_arch": [256, 256]},
            seed=0,
            device="cpu",
            verbose=0,
        )
        start = time.perf_counter()
        model.learn(total_timesteps=steps)
        return (time.perf_counter() - start) / steps


def time_task(task: str, steps: int, n_seeds: int | None = None) -> float:
    """``train`` (n_seeds None) or ``train_many`` on ``task``'s uniform-memory config."""
    config = replace(BEYOND_CARTPOLE_CONFIGS[f"{task}_uniform"], max_steps=steps)
    start = time.perf_counter()
    if n_seeds is None:
        result = train(config, progress=False)
        return result.seconds / result.steps
    results = train_many(config, list(range(n_seeds)), progress=False)
    return (time.perf_counter() - start) / sum(r.steps for r in results)


def time_gradient_floor(task: str, n_steps: int = 200, repeats: int = 5) -> float:
    """Seconds per env step of bare gradient steps at the Zoo's sizes for ``task``, 1 thread.

    One step: the target net's forward pass on the next states, the online net's on the
    states, the Huber loss of the TD errors, backward, clipping the norm at 10, fused Adam.
    Random inputs of the task's shapes; no environment, no memory, no exploration. The
    figure is the fastest of ``repeats`` blocks of ``n_steps`` steps (as :mod:`timeit`
    advises: a slower block measures the machine's other work, not the floor).
    """
    spec = TASKS[task]
    zoo = ZOO_HYPERPARAMETERS[spec.env_id]
    lr, batch, gamma = zoo.learning_rate, zoo.batch_size, zoo.gamma
    freq, grad = zoo.train_freq, zoo.gradient_steps
    grad = freq if grad == -1 else grad
    env = make_env(spec.env_id)
    state_dim, n_actions = env.observation_space.shape[0], int(env.action_space.n)
    env.close()
    generator = torch.Generator().manual_seed(0)

    def mlp() -> torch.nn.Module:
        return torch.nn.Sequential(
            torch.nn.Linear(state_dim, 256),
            torch.nn.ReLU(),
            torch.nn.Linear(256, 256),
            torch.nn.ReLU(),
            torch.nn.Linear(256, n_actions),
        )

    with torch_threads(1):
        online, target = mlp(), mlp()
        target.load_state_dict(online.state_dict())
        optimizer = torch.optim.Adam(online.parameters(), lr=lr, fused=True)
        states = torch.randn(batch, state_dim, generator=generator)
        next_states = torch.randn(batch, state_dim, generator=generator)
        actions = torch.randint(n_actions, (batch, 1), generator=generator)
        rewards = torch.randn(batch, generator=generator)
        done = torch.zeros(batch)

        def step() -> None:
            with torch.no_grad():
                y = rewards + gamma * (1 - done) * target(next_states).max(1).values
            q = online(states).gather(1, actions).squeeze(1)
            loss = torch.nn.functional.smooth_l1_loss(q, y)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(online.parameters(), 10.0)
            optimizer.step()

        for _ in range(50):  # warm-up: allocator, Adam's state
            step()
        blocks = []
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(n_steps):
                step()
            blocks.append((time.perf_counter() - start) / n_steps)
    return min(blocks) * grad / freq


def bench_tasks(tasks: list[str], steps: int) -> None:
    print(f"\nlesson 10's tasks at the Zoo's settings, {steps} env steps per run")
    print(
        f"{'task':12s} {'SB3 ms/step':>12s} {'train':>16s} {'train_many S=10':>20s} "
        f"{'floor (SB3/floor)':>20s}"
    )
    for task in tasks:
        sb3 = min(time_sb3_task(task, steps, t) for t in sorted({1, torch.get_num_threads()}))
        one = time_task(task, steps)
        many = time_task(task, steps, n_seeds=10)
        floor = time_gradient_floor(task)
        print(
            f"{task:12s} {sb3 * 1e3:12.3f} {one * 1e3:8.3f} ({sb3 / one:4.2f}x) "
            f"{many * 1e3:11.3f} ({sb3 / many:4.2f}x) {floor * 1e3:11.3f} ({sb3 / floor:4.2f}x)"
            "   goal >= 2x"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8000, help="env steps per run (>= 2000)")
    parser.add_argument(
        "--tasks",
        default="",
        help="also lesson 10's tasks: comma-separated from acrobot,mountaincar,lunarlander or all",
    )
    parser.add_argument(
        "--no-cartpole", action="store_true", help="skip the paper's CartPole comparison"
    )
    args = parser.parse_args()
    tasks = list(TASKS) if args.tasks == "all" else [t for t in args.tasks.split(",") if t]
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        parser.error(f"--tasks: unknown {unknown}; choose from {list(TASKS)} or all")
    if args.no_cartpole:
        bench_tasks(tasks, args.steps)
        return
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
    if tasks:
        bench_tasks(tasks, args.steps)


if __name__ == "__main__":
    main()
