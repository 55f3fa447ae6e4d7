"""Lesson 10 (beyond CartPole: the tasks, the Zoo's settings, standardised distances): the quoted
values of its prose and the numbers that stand unmarked.

Cells of site/executed/10_beyond_cartpole.ipynb by id (lesson 10 is nbformat 4.5): 643869ac
prints each feature's standard deviation and share of the squared distance on a random policy's
states (section 2). That copy was executed before lesson 10 was split in two (issue 23); the
cells that stayed in lesson 10 kept their ids, so the same ids read the copy made after the split.
The settings quoted in sections 1 and 3 and in Try this 3 are computed from the package's
``zoo_config`` (the Zoo's tuned settings), so a changed setting changes the text it must hold.
"""

from __future__ import annotations

import re

import numpy as np

from prose.harness import Sources

LESSON = "10"
SHARES = "643869ac"  # section 2: std and share of each feature, per task
BATCH_CLUSTERS = 8  # k of norm8 and of the sentences that split a batch over 8 clusters
RARE_STEPS = 50  # "one successful MountainCar episode's last 50 steps"
STREAM_STEPS, STREAM_SEED = 5_000, 0  # the config cell's stream at full budget (section 2)
PAPER_EPSILON_MIN = 0.001  # the paper's ε floor (Table 1), the "paper's" of "70 to 100 times"


def zoo(env_id: str):
    from dqn_lessons.config import zoo_config

    return zoo_config(env_id)


def feature_lines(s: Sources, env_id: str) -> dict[str, tuple[float, float]]:
    """``{feature: (std, share in %)}`` as cell 643869ac printed them for one task."""
    text = s.outputs(LESSON, SHARES)
    block = re.search(rf"^{re.escape(env_id)} \(.*?\n((?:\s{{4}}.*\n?)+)", text, re.MULTILINE)
    assert block, f"lesson 10, cell {SHARES}: no block for {env_id}"
    found = {}
    for line in block.group(1).splitlines():
        match = re.match(
            r"^\s{4}(.+?)\s+std\s+([\d.]+)\s+share of the squared distance\s+([\d.]+)%", line
        )
        assert match, f"lesson 10, cell {SHARES}: cannot read {line!r}"
        found[match.group(1)] = (float(match.group(2)), float(match.group(3)))
    return found


def share(s: Sources, env_id: str, feature: str) -> str:
    return f"{feature_lines(s, env_id)[feature][1]:.1f}%"


def velocity_share(s: Sources) -> str:
    """MountainCar's velocity share; the prose says a raw distance is then almost the distance in
    position only, and the summary that the velocity hardly counts (below half its equal 50 %)."""
    lines = feature_lines(s, "MountainCar-v0")
    assert lines["velocity"][1] < 50 / 2
    return share(s, "MountainCar-v0", "velocity")


def acrobot_velocities(s: Sources) -> str:
    """The two angular velocities' summed share; the four cosines and sines are the rest, and
    each of them has less than half the equal share 1/6 (the summary: the angles hardly count)."""
    lines = feature_lines(s, "Acrobot-v1")
    velocities = lines["θ1 velocity"][1] + lines["θ2 velocity"][1]
    angles = [value for name, (_, value) in lines.items() if name.startswith(("cos", "sin"))]
    assert len(angles) == 4 and all(a < 100 / 6 / 2 for a in angles), angles
    assert velocities > 50, velocities  # "make up" the distance
    return f"{velocities:.1f}%"


def lunar_legs(s: Sources) -> str:
    """The leg contacts' shares, each below half the equal share 1/8 (they barely count)."""
    lines = feature_lines(s, "LunarLander-v3")
    left, right = lines["left leg contact"][1], lines["right leg contact"][1]
    assert max(left, right) < 100 / 8 / 2
    return f"{left:.1f}% and {right:.1f}%"


def velocity_in_thousandths(s: Sources) -> str:
    """Try this 1: the velocity's std times 1000 (about 7), larger than the position's."""
    lines = feature_lines(s, "MountainCar-v0")
    scaled = lines["velocity"][0] * 1000
    assert scaled > lines["position"][0], "the scaled velocity must have the larger spread"
    return f"{scaled:.0f}"


def one_feature_agreement(s: Sources, scale: tuple[float, float], feature: int) -> float:
    """The share of MountainCar's random-policy states (the stream of section 2 and Try this 1:
    ``random_states`` of the config cell's STREAM_STEPS and STREAM_SEED at full budget) that a
    raw-distance ClusterMemory (k = 4, distance on the state, the plot's capacity) puts in the
    cluster a memory seeing only ``feature`` puts them in, the two fed in lockstep."""
    return float(
        np.mean(
            assignments(scaled_stream(scale)) == assignments(scaled_stream(scale)[:, [feature]])
        )
    )


_STREAMS = {}


def scaled_stream(scale: tuple[float, float]) -> np.ndarray:
    if scale not in _STREAMS:
        from dqn_lessons.plots.lesson10 import random_states

        states = random_states("MountainCar-v0", steps=STREAM_STEPS, seed=STREAM_SEED)
        _STREAMS[scale] = (states * np.array(scale)).astype(np.float32)
    return _STREAMS[scale]


_ASSIGNED = {}


def assignments(states: np.ndarray, scaling: str = "none", k: int = 4) -> np.ndarray:
    """The cluster each state joined, as plot_standardised_clusters adds them (its capacity,
    ``len - len % k``): the cluster whose size or centre changed with the add (public API)."""
    from dqn_lessons.memory import ClusterMemory

    key = (states.tobytes(), states.shape, scaling)
    if key not in _ASSIGNED:
        memory = ClusterMemory(
            capacity=len(states) - len(states) % k,
            state_dim=states.shape[1],
            n_clusters=k,
            distance_on="state",
            distance_scaling=scaling,
            seed=0,
        )
        joined = []
        for state in states:
            sizes, centres = memory.cluster_sizes.copy(), memory.centres.copy()
            memory.add(state, 0, 0.0, state, False)
            moved = ~np.isclose(memory.centres, centres, equal_nan=True).all(axis=1)
            changed = np.flatnonzero((memory.cluster_sizes != sizes) | moved)
            assert len(changed) == 1, changed
            joined.append(int(changed[0]))
        _ASSIGNED[key] = np.array(joined)
    return _ASSIGNED[key]


def scaled_as_velocity(s: Sources) -> str:
    """Try this 1: velocity × 1000 makes raw clusters follow the velocity; the standardised
    clusters do not change (the same cluster for every state, so the same sizes)."""
    stretched = (1.0, 1000.0)
    same = assignments(scaled_stream((1.0, 1.0)), "standardised")
    assert np.array_equal(same, assignments(scaled_stream(stretched), "standardised"))
    return f"{100 * one_feature_agreement(s, stretched, 1):.2f}%"


def random_reaches_flag() -> str:
    """MountainCar: the random policy of the task table (100 seeded episodes) never reached the
    flag (a mean of exactly −200, the time limit's), so 'almost never' holds."""
    from dqn_lessons.tasks import random_policy_score

    return "almost never" if random_policy_score("MountainCar-v0") == -200 else "rarely"


def flag_far(s: Sources) -> str:
    """MountainCar's flag is more than 100 steps away in most episodes that reach it, even for
    the trained agents of the grid (results/beyond/mountaincar_uniform, lesson 11)."""
    returns = np.concatenate([run.scores for run in s.results("beyond")["mountaincar_uniform"]])
    reached = returns[returns > -200]
    return "often" if np.mean(reached < -100) > 0.5 else "sometimes"


def train_pattern(env_ids: list[str]) -> str:
    # section 3 also says the target network is copied every few hundred gradient steps
    assert all(100 <= zoo(e).target_update < 1000 for e in env_ids)
    patterns = {(zoo(e).gradient_steps, zoo(e).train_every) for e in env_ids}
    assert len(patterns) == 1, patterns
    ((steps, every),) = patterns
    return f"{steps} times every {every}"


def exploration_fraction(env_ids: list[str]) -> str:
    fractions = {
        round(100 * (zoo(e).learning_starts + zoo(e).epsilon_decay_steps) / zoo(e).max_steps)
        for e in env_ids
    }
    assert len(fractions) == 1, fractions
    return f"{fractions.pop()} %"


def floors() -> list[float]:
    return sorted({zoo(e).epsilon_min for e in ("Acrobot-v1", "MountainCar-v0", "LunarLander-v3")})


QUOTES = {
    # section 1: a uniform memory's share of a rare episode's steps (MountainCar's settings)
    "10.mc_memory": lambda s: f"{zoo('MountainCar-v0').memory_size:,}",
    "10.mc_batch": lambda s: str(zoo("MountainCar-v0").batch_size),
    "10.mc_rare_share": lambda s: (
        f"{zoo('MountainCar-v0').batch_size * RARE_STEPS / zoo('MountainCar-v0').memory_size:.2f}"
    ),
    "10.mc_cluster_share": lambda s: str(zoo("MountainCar-v0").batch_size // BATCH_CLUSTERS),
    "10.mc_random_reaches": lambda s: random_reaches_flag(),
    "10.mc_flag_far": flag_far,
    # section 2 (cell 643869ac), and the clusters of the MountainCar stream
    "10.raw_as_position": lambda s: f"{100 * one_feature_agreement(s, (1.0, 1.0), 0):.1f}%",
    "10.raw_as_velocity": lambda s: f"{100 * one_feature_agreement(s, (1.0, 1.0), 1):.1f}%",
    "10.scaled_as_velocity": scaled_as_velocity,
    "10.mc_velocity_share": velocity_share,
    "10.acrobot_velocity_share": acrobot_velocities,
    "10.lunar_legs_share": lunar_legs,
    # section 3: the Zoo's settings
    "10.train_acrobot_lunar": lambda s: train_pattern(["Acrobot-v1", "LunarLander-v3"]),
    "10.train_mountaincar": lambda s: train_pattern(["MountainCar-v0"]),
    "10.fraction_acrobot_lunar": lambda s: exploration_fraction(["Acrobot-v1", "LunarLander-v3"]),
    "10.fraction_mountaincar": lambda s: exploration_fraction(["MountainCar-v0"]),
    "10.eps_floors": lambda s: " or ".join(f"{f:g}" for f in reversed(floors())),
    "10.eps_floor_ratio": lambda s: " to ".join(f"{f / PAPER_EPSILON_MIN:.0f}" for f in floors()),
    # Try this 1 (cell 643869ac)
    "10.velocity_std_thousandths": velocity_in_thousandths,
    "10.position_std": lambda s: f"{feature_lines(s, 'MountainCar-v0')['position'][0]:.2f}",
    # section 2: why Σx² − n·mean² loses every digit at a mean of 1e9 (squares near 1e18)
    "10.float_spacing": lambda s: f"{np.spacing(1e18):.0f}",
    # Try this 3: LunarLander's memory over 8 clusters
    "10.lunar_memory": lambda s: f"{zoo('LunarLander-v3').memory_size:,}",
    "10.lunar_cluster_size": lambda s: str(zoo("LunarLander-v3").memory_size // BATCH_CLUSTERS),
    "10.lunar_batch": lambda s: str(zoo("LunarLander-v3").batch_size),
    "10.lunar_batch_share": lambda s: str(zoo("LunarLander-v3").batch_size // BATCH_CLUSTERS),
}

CONSTANTS = {
    "0": "definitions: a standard deviation of 0 (the zero rule), count 0, m2 stays 0, δ = 0",
    "0.01": "a spread of check 10.2's stream case (dqn_lessons/checks/lesson10.py)",
    "0.1": "standard deviations of check 10.2's hand-made cases",
    "1": "definitions: reward 1 per CartPole step, −1 per step, a spread of 1, divide by 1, "
    "|δ| = 1 (Huber's switch point), n = 1, ε from 1",
    "2": "E[(u_i − v_i)²] = 2 Var by definition; a standard deviation of check 10.2's cases",
    "10,000": "10,000 more steps: MountainCar's memory (zoo_config, the span 10.mc_memory)",
    "8": "k = 8 clusters of norm8 (a setting of the paper)",
    "10": "gradients clipped to norm 10 (zoo_config.max_grad_norm, SB3's default)",
    "40": "a case of check 10.1 (40 vectors)",
    "50": "the example's 50 steps of one successful episode (RARE_STEPS)",
    "64": "the paper's two hidden layers of 64 (Table 1)",
    "100": "gymnasium's 100-episode window and random_policy_score's 100 episodes; LunarLander's "
    "±100 landing/crash rewards (the env's definition)",
    "150": "a case of check 10.2 (150 states)",
    "200": "MountainCar's 200-step time limit (the env's definition)",
    "250": "the paper's CartPole clusters: 2000 / 8 (Table 1)",
    "256": "the Zoo's 256 × 256 networks (zoo_config.hidden_sizes)",
    "300": "a case of check 10.1 (300 vectors near 10⁹)",
    "400": "the first 400 MountainCar states the by-hand cell clusters (its code)",
    "1000": "units 1000 apart in check 10.2; Try this 1 multiplies the velocity by 1000",
    "2000": "the paper's memory of 2000 (Table 1)",
}
