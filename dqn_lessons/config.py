"""Configuration of a DQN training run, and the paper's configurations (Table 1).

``DQNConfig`` is a frozen dataclass: a variant is made with ``dataclasses.replace``, never by
mutating a shared object. Every field is documented where it is declared.

>>> from dataclasses import replace
>>> cfg = PAPER_CONFIGS["cl1"]
>>> cfg.memory_size, cfg.batch_size, cfg.gamma, cfg.hidden_sizes
(2000, 64, 0.95, (64, 64))
>>> replace(cfg, seed=3).seed
3
>>> sorted(PAPER_CONFIGS)
['cl1', 'modE', 'norm4', 'norm8', 'quant', 'rec4', 'rec8']
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import numpy as np

from .envs import ENVIRONMENTS
from .exploration import EXPLORATIONS
from .exploration import MODES as EPSILON_MODES
from .exploration import RULES as EPSILON_RULES
from .memory import DISTANCE_SCALINGS, DISTANCES_ON, MEMORIES, QUANTILE_BINNINGS, WEIGHTINGS
from .validation import check_choice, check_int, check_real

__all__ = [
    "DQNConfig",
    "PAPER_CONFIGS",
    "PAPER_TEXT_CONFIGS",
    "PAPER_CODE_CONFIGS",
    "BEYOND_CONFIGS",
    "BEYOND_CARTPOLE_CONFIGS",
    "BEYOND_MEMORIES",
    "SLOW_PER_CONFIGS",
    "ZOO_SOURCE",
    "ZOO_HYPERPARAMETERS",
    "ZooSettings",
    "zoo_config",
    "scored_episodes",
    "run_score",
    "ENVIRONMENTS",
    "MEMORIES",
    "WEIGHTINGS",
    "EXPLORATIONS",
    "EPSILON_RULES",
]

# Each set of allowed values is defined once, beside the class that implements its choices
# (imported above). INITS and LOSSES are defined here, and the network and the agent import them
# (defining them beside those would make this module load torch).
DISTANCES = DISTANCES_ON
BINNINGS = QUANTILE_BINNINGS
INITS = ("he_uniform", "torch_default")
"""Initial weights of the Q-network (:class:`~dqn_lessons.networks.QNetwork`)."""
LOSSES = ("mse", "huber")
"""The TD loss of :func:`~dqn_lessons.agent.td_loss`."""


@dataclass(frozen=True)
class DQNConfig:
    """Everything that defines one training run. Defaults are the paper's plain DQN (cl1).

    A field that only one memory or ε rule reads (:data:`READ_ONLY_BY`: the cluster
    memory's ``n_clusters``, ``weighting``, ``distance_on``, ``distance_scaling``; the quantile
    memory's ``quantile_binning``; prioritized replay's ``per_*``; the ε schedules' own
    parameters) must keep its default under any other: ``DQNConfig(memory="quantile",
    n_clusters=4)`` raises a ``ValueError`` instead of training a quantile memory that ignores
    the 4.
    """

    name: str = "cl1"
    """A label for plots and result files."""

    seed: int = 0
    """Seed of every random choice in the run (environment, exploration, memory, weights)."""

    episodes: int = 1000
    """Stop after this many completed episodes ..."""

    max_steps: int | None = None
    """... or after this many environment steps, whichever comes first (None: no step cap).
    An episode cut short by ``max_steps`` is not counted in the scores."""

    score_below_epsilon: float | None = None
    """If set, ``episodes`` counts only *scored* episodes: those that begin once the base ε
    has fallen to this value or below (the paper's code: ``epsilon_min + 0.01``). Earlier
    episodes are still recorded; ``TrainResult.scoring_started`` says where scoring began.
    None: every episode counts."""

    env_id: str = "CartPole-v1"
    """The gymnasium task: ``"CartPole-v1"`` (the paper's, see :func:`~dqn_lessons.envs.make_env`),
    ``"Acrobot-v1"``, ``"MountainCar-v0"`` or ``"LunarLander-v3"`` (lesson 10). On CartPole an
    episode's score is its length (the paper's); on the others it is its return."""

    score_last_episodes: int | None = None
    """If set, a run's score is the mean of its last this many scored episodes (lesson 10: 100,
    the window of gymnasium's "solved" thresholds); None: of all its scored episodes (the
    paper's protocol)."""

    max_episode_steps: int = 4000
    """Time limit of one episode (the paper raised CartPole's 500 to 4000; lesson 10's tasks
    keep gymnasium's: Acrobot 500, MountainCar 200, LunarLander 1000)."""

    final_reward: float | None = 0.0
    """Reward of the terminating step (the paper: 0 instead of gymnasium's 1); None keeps the
    environment's own reward."""

    memory: str = "uniform"
    """Replay memory: ``"uniform"`` (ReplayMemory), ``"quantile"``, ``"cluster"`` or
    ``"prioritized"`` (PER, the paper's related-work baseline)."""

    memory_size: int = 2000
    """Capacity of the replay memory, in transitions."""

    batch_size: int = 64
    """Transitions per learning step."""

    n_clusters: int = 1
    """Clusters of a ``"cluster"`` memory (the paper: 4 or 8)."""

    weighting: str = "uniform"
    """How a cluster memory shares the batch: ``"uniform"``, ``"normalised"`` or ``"reciprocal"``."""

    distance_on: str = "transition"
    """What a cluster memory measures distance on when adding: the whole transition
    (the paper and its code) or only the ``"state"``."""

    distance_scaling: str = "none"
    """Cluster memory: distances on the raw features (``"none"``, the paper) or on features
    divided by their running standard deviation (``"standardised"``, so that no feature
    decides by its units alone; lesson 10)."""

    quantile_binning: str = "rank"
    """Bins of a quantile memory: equal-count ``"rank"`` bins (the course's), equal-``"width"``
    bins with empty bins refilled, or ``"width_fallback"``: the paper's code's equal-width bins,
    a feature with an empty bin drawing all its share uniformly (:class:`QuantileMemory`)."""

    per_alpha: float = 0.6
    """Prioritized replay: how strongly priorities shape sampling (0: uniform)."""

    per_beta: float = 0.4
    """Prioritized replay: the importance-sampling exponent at the start, annealed to 1."""

    per_beta_steps: int = 100_000
    """Prioritized replay: learning steps over which β rises linearly to 1 (Schaul et al.
    anneal over the whole run; a paper-protocol run has ≈ 250 000 learning steps)."""

    learning_starts: int = 1000
    """Learning (and ε decay) begins once the memory holds this many transitions; until then
    every action is random. The same rule holds for every memory type: a cluster memory draws
    with replacement, so it can sample as soon as any cluster is non-empty (the paper's code
    instead waited until each of the k clusters held 1000/k)."""

    train_every: int = 1
    """Learn every ``train_every`` environment steps (the paper: 1; SB3's ``train_freq``)."""

    gradient_steps: int = 1
    """Gradient steps each time the agent learns, each on a fresh batch (the paper: 1; SB3's
    ``gradient_steps``, where -1 means ``train_freq``)."""

    loss: str = "mse"
    """``"mse"``: the mean squared TD error (the paper's code); ``"huber"``: the smooth L1
    loss of Stable-Baselines3's DQN (squared below 1, linear above)."""

    max_grad_norm: float | None = None
    """Clip each seed's gradient to this L2 norm before the Adam step (SB3's DQN: 10); None:
    no clipping (the paper)."""

    gamma: float = 0.95
    """Discount factor γ of the Bellman target."""

    learning_rate: float = 1e-3
    """Adam's learning rate (Keras' default, which the paper's code used)."""

    hidden_sizes: tuple[int, ...] = (64, 64)
    """Hidden layers of the Q-network (the paper's text: 2 × 64 ReLU; its code: 3 × 64)."""

    init: str = "he_uniform"
    """Weight initialisation: ``"he_uniform"`` (the paper's code) or ``"torch_default"``."""

    exploration: str = "epsilon"
    """``"epsilon"`` (EpsilonGreedy), ``"modified"`` (the paper's ModifiedEpsilonGreedy) or
    ``"linear"`` (LinearEpsilonGreedy: SB3's linear fall over ``epsilon_decay_steps``)."""

    epsilon_start: float = 1.0
    """ε when learning begins."""

    epsilon_min: float = 0.001
    """Floor of the decaying ε."""

    epsilon_decay: float = 0.001
    """Per learning step, ε ← max(ε_min, ε·(1 − decay))."""

    epsilon_decay_steps: int = 10_000
    """``"linear"`` exploration: learning steps over which ε falls from ``epsilon_start`` to
    ``epsilon_min`` (SB3: ``exploration_fraction`` × the step budget)."""

    epsilon_max: float = 0.1
    """Ceiling of the modified schedule's rise (ignored by ``"epsilon"``)."""

    epsilon_increment: float = 0.001
    """Step of the modified schedule's rise: added (linear) or a factor 1 + increment
    (geometric). The paper's text gives no value: 0.001 is this course's choice; its code
    multiplies by 1.1 (geometric, 0.1)."""

    epsilon_mode: str = "linear"
    """Shape of the modified schedule's rise: ``"linear"`` (the paper's text) or ``"geometric"``
    (its code)."""

    epsilon_rule: str = "text"
    """When the modified schedule rises and where it returns: ``"text"`` (the paper's text: past
    the average of all episodes, back to the base) or ``"code"`` (its public code: only once
    scoring has begun, past the average of the scored episodes, may overshoot the maximum by one
    step, back to ε_min). See :class:`~dqn_lessons.exploration.ModifiedEpsilonGreedy`."""

    target_update: int = 0
    """Copy the online network into a target network every this many learning steps
    (0: no target network, the paper's setting: the target uses the online network)."""

    double_dqn: bool = False
    """Double DQN target: the online network picks a′, the target network values it
    (needs ``target_update > 0``)."""

    def __post_init__(self) -> None:
        check_int("seed", self.seed, 0)
        check_int("episodes", self.episodes, 1)
        if self.max_steps is not None:
            check_int("max_steps", self.max_steps, 1)
        if self.score_below_epsilon is not None:
            check_real("score_below_epsilon", self.score_below_epsilon, 0.0, 1.0)
            if self.score_below_epsilon < self.epsilon_min:
                raise ValueError(
                    f"score_below_epsilon must be >= epsilon_min ({self.epsilon_min}), "
                    f"got {self.score_below_epsilon}: scoring would never begin"
                )
        check_int("max_episode_steps", self.max_episode_steps, 1)
        if self.score_last_episodes is not None:
            check_int("score_last_episodes", self.score_last_episodes, 1)
        check_int("memory_size", self.memory_size, 1)
        check_int("batch_size", self.batch_size, 1)
        check_int("n_clusters", self.n_clusters, 1, self.memory_size)
        check_int("learning_starts", self.learning_starts, 1, self.memory_size)
        check_int("train_every", self.train_every, 1)
        check_int("gradient_steps", self.gradient_steps, 1)
        check_int("epsilon_decay_steps", self.epsilon_decay_steps, 1)
        check_choice("env_id", self.env_id, ENVIRONMENTS)
        check_choice("loss", self.loss, LOSSES)
        check_choice("distance_scaling", self.distance_scaling, DISTANCE_SCALINGS)
        if self.max_grad_norm is not None:
            check_real("max_grad_norm", self.max_grad_norm, 0.0, math.inf, low_open=True)
        check_int("per_beta_steps", self.per_beta_steps, 0)
        check_real("per_alpha", self.per_alpha, 0.0, math.inf)
        check_real("per_beta", self.per_beta, 0.0, 1.0)
        check_int("target_update", self.target_update, 0)
        check_choice("memory", self.memory, MEMORIES)
        check_choice("weighting", self.weighting, WEIGHTINGS)
        check_choice("distance_on", self.distance_on, DISTANCES)
        check_choice("quantile_binning", self.quantile_binning, BINNINGS)
        check_choice("exploration", self.exploration, EXPLORATIONS)
        check_choice("epsilon_mode", self.epsilon_mode, EPSILON_MODES)
        check_choice("epsilon_rule", self.epsilon_rule, EPSILON_RULES)
        check_choice("init", self.init, INITS)
        _check_read_only_where_it_matters(self)
        if self.double_dqn and self.target_update == 0:
            raise ValueError("double_dqn=True needs a target network: set target_update >= 1")
        if self.learning_starts < self.batch_size and self.memory != "cluster":
            raise ValueError(
                f"learning_starts must be >= batch_size ({self.batch_size}), "
                f"got {self.learning_starts}"
            )
        if not (isinstance(self.hidden_sizes, tuple) and self.hidden_sizes) or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden_sizes
        ):
            raise ValueError(
                f"hidden_sizes must be a non-empty tuple of ints >= 1, got {self.hidden_sizes!r}"
            )
        check_real("gamma", self.gamma, 0.0, 1.0)
        check_real("learning_rate", self.learning_rate, 0.0, math.inf, low_open=True)
        if self.final_reward is not None:
            check_real("final_reward", self.final_reward, -math.inf, math.inf)
        for name in ("epsilon_start", "epsilon_min", "epsilon_max"):
            check_real(name, getattr(self, name), 0.0, 1.0)
        check_real("epsilon_decay", self.epsilon_decay, 0.0, 1.0, high_open=True)
        check_real("epsilon_increment", self.epsilon_increment, 0.0, math.inf)
        if self.epsilon_min > self.epsilon_start:
            raise ValueError(
                f"epsilon_min must be <= epsilon_start ({self.epsilon_start}), "
                f"got {self.epsilon_min}"
            )
        if self.exploration == "modified" and self.epsilon_max < self.epsilon_min:
            raise ValueError(
                f"epsilon_max must be >= epsilon_min ({self.epsilon_min}), got {self.epsilon_max}"
            )

    @property
    def scores_by_length(self) -> bool:
        """True if an episode's score is its length (the paper's CartPole), else its return."""
        return self.env_id == "CartPole-v1"

    def describe(self) -> str:
        """One line per field that differs from the defaults (cl1)."""
        default = DQNConfig()
        lines = [
            f"{f.name} = {getattr(self, f.name)!r}"
            for f in fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        ]
        return "\n".join(lines) or "the paper's plain DQN (cl1) defaults"


READ_ONLY_BY: dict[str, tuple[str, tuple[str, ...]]] = {
    "n_clusters": ("memory", ("cluster",)),
    "weighting": ("memory", ("cluster",)),
    "distance_on": ("memory", ("cluster",)),
    "distance_scaling": ("memory", ("cluster",)),
    "quantile_binning": ("memory", ("quantile",)),
    "per_alpha": ("memory", ("prioritized",)),
    "per_beta": ("memory", ("prioritized",)),
    "epsilon_decay": ("exploration", ("epsilon", "modified")),
    "epsilon_decay_steps": ("exploration", ("linear",)),
    "epsilon_max": ("exploration", ("modified",)),
    "epsilon_increment": ("exploration", ("modified",)),
    "epsilon_mode": ("exploration", ("modified",)),
    "epsilon_rule": ("exploration", ("modified",)),
}
"""The fields only some memories or ε rules read: ``field: (the field that chooses, the
choices that read it)``. Set (away from its default) for any other choice, such a field would
be silently ignored, so :class:`DQNConfig` rejects it.

One field of that kind is left out on purpose: ``per_beta_steps``. :func:`zoo_config` sets it
to a task's learning-step budget for every memory (so that swapping the memory for
``"prioritized"`` keeps β's rise over the whole run), lesson 10's result files store it so for
all eight memories, and ``dataclasses.replace(zoo_config(...), max_steps=...)`` (quick mode,
the short runs of lesson 10) keeps it; other memories ignore it."""


def _check_read_only_where_it_matters(config: DQNConfig) -> None:
    """Reject a field of :data:`READ_ONLY_BY` set away from its default where it is not read."""
    defaults = {f.name: f.default for f in fields(config)}
    for name, (chooser, readers) in READ_ONLY_BY.items():
        value, default, chosen = getattr(config, name), defaults[name], getattr(config, chooser)
        if chosen in readers or value == default:
            continue
        readers_text = " or ".join(repr(r) for r in readers)
        raise ValueError(
            f"{name} must be {default!r} (its default) unless {chooser} is {readers_text} "
            f"(which {'reads' if len(readers) == 1 else 'read'} it); got {name}={value!r} with "
            f"{chooser}={chosen!r}"
        )


_CL1 = DQNConfig(name="cl1")

PAPER_CONFIGS: dict[str, DQNConfig] = {
    "cl1": _CL1,
    # Modified ε-greedy as the paper's code ran it (its numbers come from the code): once
    # scoring has begun, ε × 1.1 per step past the scored episodes' average, toward 0.1.
    "modE": replace(
        _CL1,
        name="modE",
        exploration="modified",
        epsilon_max=0.1,
        epsilon_rule="code",
        epsilon_mode="geometric",
        epsilon_increment=0.1,
    ),
    # Quantile sampling: 64 / 4 features = 16 rank bins per feature.
    "quant": replace(_CL1, name="quant", memory="quantile"),
    "rec4": replace(_CL1, name="rec4", memory="cluster", n_clusters=4, weighting="reciprocal"),
    "rec8": replace(_CL1, name="rec8", memory="cluster", n_clusters=8, weighting="reciprocal"),
    "norm4": replace(_CL1, name="norm4", memory="cluster", n_clusters=4, weighting="normalised"),
    "norm8": replace(_CL1, name="norm8", memory="cluster", n_clusters=8, weighting="normalised"),
}
"""Table 1 of the paper. Shared by all: memory 2000, batch 64, γ 0.95, Adam, 2 × 64 ReLU,
ε decay 0.001 per learning step to a floor of 0.001, CartPole with 4000-step episodes and a
final reward of 0, learning after 1000 stored transitions (the paper's code). ``modE`` follows
the paper's code (``epsilon_rule="code"``); :data:`PAPER_TEXT_CONFIGS` has the text's rule."""


PAPER_TEXT_CONFIGS: dict[str, DQNConfig] = {
    # Modified ε-greedy as the paper's text describes it: a linear rise past the average of all
    # completed episodes, capped at 0.1, back to the decaying base. The text gives no
    # increment; 0.001 per step is this course's choice.
    "modE_text": replace(
        _CL1,
        name="modE_text",
        exploration="modified",
        epsilon_max=0.1,
        epsilon_rule="text",
        epsilon_mode="linear",
        epsilon_increment=0.001,
    ),
}
"""Where the paper's text and code differ and the code made the paper's numbers, the text's
version, run under the same protocol (lessons 04 and 08)."""


PAPER_CODE_CONFIGS: dict[str, DQNConfig] = {
    # The paper's code builds Dense(64) + 2 more Dense(64) before the output: 3 hidden layers
    # (the text's Table 1 says 2). The headline comparison, cl1 against norm8, under that net.
    "cl1_3x64": replace(_CL1, name="cl1_3x64", hidden_sizes=(64, 64, 64)),
    "norm8_3x64": replace(PAPER_CONFIGS["norm8"], name="norm8_3x64", hidden_sizes=(64, 64, 64)),
    # The code's quantile sampling: 16 equal-width bins per feature (pandas.cut), and when a
    # feature has an empty bin, 16 uniform draws for it instead (its except branch).
    "quant_width": replace(
        PAPER_CONFIGS["quant"], name="quant_width", quantile_binning="width_fallback"
    ),
}
"""Where the paper's public code differs from its text in the network or the bins, the code's
version under the same protocol (lesson 08): the rows to hold beside the paper's numbers."""


BEYOND_CONFIGS: dict[str, DQNConfig] = {
    # Prioritized experience replay (Schaul et al., 2016), the paper's related work (§II-B).
    "per": replace(_CL1, name="per", memory="prioritized"),
    # A target network copied every 500 learning steps, and Double DQN on top of it.
    "cl1_target": replace(_CL1, name="cl1_target", target_update=500),
    "cl1_double": replace(_CL1, name="cl1_double", target_update=500, double_dqn=True),
    "norm8_target": replace(PAPER_CONFIGS["norm8"], name="norm8_target", target_update=500),
    "norm8_double": replace(
        PAPER_CONFIGS["norm8"], name="norm8_double", target_update=500, double_dqn=True
    ),
}
"""Lesson 09's configurations beyond the paper, under the same protocol and seeds."""


# ----------------------------------------------------------------------------------------------
# Lesson 10: beyond CartPole
# ----------------------------------------------------------------------------------------------

ZOO_SOURCE = (
    "RL Baselines3 Zoo, hyperparams/dqn.yml (github.com/DLR-RM/rl-baselines3-zoo, "
    "commit ce95481b), marked 'Tuned' there; with Stable-Baselines3 DQN's defaults"
)
"""Where lesson 10's settings come from."""


class ZooSettings(NamedTuple):
    """One task's tuned DQN settings in the RL Baselines3 Zoo (:data:`ZOO_SOURCE`), named as
    the Zoo names them; all three tasks use ``net_arch [256, 256]``."""

    short: str
    """The task's short name (``acrobot``, ``mountaincar``, ``lunarlander``)."""
    n_timesteps: int
    """The step budget."""
    learning_rate: float
    batch_size: int
    buffer_size: int
    learning_starts: int
    gamma: float
    target_update_interval: int
    """In environment steps (:func:`zoo_config` converts it to learning steps)."""
    train_freq: int
    gradient_steps: int
    """Gradient steps per ``train_freq`` environment steps; -1 means ``train_freq``."""
    exploration_fraction: float
    exploration_final_eps: float


ZOO_HYPERPARAMETERS: dict[str, ZooSettings] = {
    "Acrobot-v1": ZooSettings(
        short="acrobot",
        n_timesteps=100_000,
        learning_rate=6.3e-4,
        batch_size=128,
        buffer_size=50_000,
        learning_starts=0,
        gamma=0.99,
        target_update_interval=250,
        train_freq=4,
        gradient_steps=-1,
        exploration_fraction=0.12,
        exploration_final_eps=0.1,
    ),
    "MountainCar-v0": ZooSettings(
        short="mountaincar",
        n_timesteps=120_000,
        learning_rate=4e-3,
        batch_size=128,
        buffer_size=10_000,
        learning_starts=1000,
        gamma=0.98,
        target_update_interval=600,
        train_freq=16,
        gradient_steps=8,
        exploration_fraction=0.2,
        exploration_final_eps=0.07,
    ),
    # The Zoo tuned LunarLander-v2; gymnasium 1.x has only v3 (the same task, bugs fixed).
    "LunarLander-v3": ZooSettings(
        short="lunarlander",
        n_timesteps=100_000,
        learning_rate=6.3e-4,
        batch_size=128,
        buffer_size=50_000,
        learning_starts=0,
        gamma=0.99,
        target_update_interval=250,
        train_freq=4,
        gradient_steps=-1,
        exploration_fraction=0.12,
        exploration_final_eps=0.1,
    ),
}
"""Lesson 10's tasks and the Zoo's settings for each (:class:`ZooSettings`)."""
_TIME_LIMITS = {"Acrobot-v1": 500, "MountainCar-v0": 200, "LunarLander-v3": 1000}


def zoo_config(env_id: str) -> DQNConfig:
    """The uniform-memory DQN of ``env_id`` with the Zoo's tuned settings (:data:`ZOO_SOURCE`).

    What SB3 does and how it maps onto :class:`DQNConfig` (the only two departures say so):

    * Huber loss, gradients clipped to norm 10, Adam, torch's default initialisation, γ, the
      learning rate, the batch, the memory size, ``train_freq`` → ``train_every`` and
      ``gradient_steps`` (-1 means one per collected step) as the Zoo gives them;
    * the target network is copied every ``target_update_interval`` *environment* steps; here
      it is counted in learning (gradient) steps, so the interval is converted: 250 env steps
      at 4 gradient steps per 4 env steps = 250, MountainCar's 600 at 8 per 16 = 300;
    * (departure) learning starts once the memory holds ``max(learning_starts, batch_size)``
      transitions (the Zoo's 0 would sample a batch of 128 from 4 transitions; here a seed
      needs one full batch first);
    * (departure) ε is 1 until learning starts, then falls linearly to ``exploration_final_eps``,
      reaching it at the same step as SB3's schedule (``exploration_fraction`` × the budget;
      SB3's ε already falls a little during MountainCar's first 1000 random steps);
    * the budget is the Zoo's ``n_timesteps`` (``max_steps``); an episode's score is its
      return, and a run's score is the mean return of its last 100 episodes
      (``score_last_episodes``); the time limit is gymnasium's.

    >>> cfg = zoo_config("MountainCar-v0")
    >>> cfg.name, cfg.max_steps, cfg.memory_size, cfg.train_every, cfg.gradient_steps
    ('mountaincar_uniform', 120000, 10000, 16, 8)
    >>> cfg.target_update, cfg.epsilon_decay_steps, cfg.epsilon_min, cfg.loss
    (300, 23000, 0.07, 'huber')
    """
    if env_id not in ZOO_HYPERPARAMETERS:
        raise ValueError(f"env_id must be one of {tuple(ZOO_HYPERPARAMETERS)}, got {env_id!r}")
    zoo = ZOO_HYPERPARAMETERS[env_id]
    budget, batch, freq, final = (
        zoo.n_timesteps,
        zoo.batch_size,
        zoo.train_freq,
        zoo.exploration_final_eps,
    )
    grad = freq if zoo.gradient_steps == -1 else zoo.gradient_steps
    starts = max(zoo.learning_starts, batch)
    return DQNConfig(
        name=f"{zoo.short}_uniform",
        env_id=env_id,
        episodes=10**9,  # never the stopping rule: the step budget is
        max_steps=budget,
        score_last_episodes=100,
        max_episode_steps=_TIME_LIMITS[env_id],
        final_reward=None,
        memory="uniform",
        memory_size=zoo.buffer_size,
        batch_size=batch,
        learning_starts=starts,
        train_every=freq,
        gradient_steps=grad,
        gamma=zoo.gamma,
        learning_rate=zoo.learning_rate,
        hidden_sizes=(256, 256),
        init="torch_default",
        loss="huber",
        max_grad_norm=10.0,
        exploration="linear",
        epsilon_start=1.0,
        epsilon_min=final,
        epsilon_decay_steps=round(zoo.exploration_fraction * budget) - starts,
        target_update=zoo.target_update_interval * grad // freq,
        per_beta_steps=budget * grad // freq,
    )


BEYOND_MEMORIES: dict[str, dict] = {
    "uniform": {},
    "quant": {"memory": "quantile"},
    "norm4": {"memory": "cluster", "n_clusters": 4, "weighting": "normalised"},
    "norm8": {"memory": "cluster", "n_clusters": 8, "weighting": "normalised"},
    "rec4": {"memory": "cluster", "n_clusters": 4, "weighting": "reciprocal"},
    "rec8": {"memory": "cluster", "n_clusters": 8, "weighting": "reciprocal"},
    "norm8_std": {
        "memory": "cluster",
        "n_clusters": 8,
        "weighting": "normalised",
        "distance_scaling": "standardised",
    },
    "per": {"memory": "prioritized"},
}
"""Lesson 10's memories: the only thing varied within an environment."""

BEYOND_CARTPOLE_CONFIGS: dict[str, DQNConfig] = {
    f"{zoo_config(env).name.split('_')[0]}_{memory}": replace(
        zoo_config(env), name=f"{zoo_config(env).name.split('_')[0]}_{memory}", **changes
    )
    for env in ZOO_HYPERPARAMETERS
    for memory, changes in BEYOND_MEMORIES.items()
}
"""Lesson 11's grid (lesson 10's tasks and settings): each of :data:`ZOO_HYPERPARAMETERS`' environments × each of :data:`BEYOND_MEMORIES`,
named ``<task>_<memory>`` (``acrobot_uniform``, ``lunarlander_norm8_std``, …)."""

SLOW_PER_FACTOR = 4
"""Schaul et al. (2016, §4) lower DQN's step size by this factor for prioritized replay: its
samples have larger TD errors, so its gradient steps are larger."""

SLOW_PER_CONFIGS: dict[str, DQNConfig] = {
    f"lunarlander_{memory}_lr4": replace(
        BEYOND_CARTPOLE_CONFIGS[f"lunarlander_{memory}"],
        name=f"lunarlander_{memory}_lr4",
        learning_rate=BEYOND_CARTPOLE_CONFIGS[f"lunarlander_{memory}"].learning_rate
        / SLOW_PER_FACTOR,
    )
    for memory in ("uniform", "per")
}
"""Lesson 11's follow-up: is prioritized replay's loss on LunarLander its step size?

The grid's LunarLander runs with the Zoo's learning rate (6.3e-4, tuned for uniform replay);
these two run with a quarter of it, as Schaul et al. did for PER — prioritized replay, and
uniform replay as its control (a lower rate could help or hurt every memory). Everything else,
seeds included, is the grid's. ``reproduce --suite slow_per`` writes them to ``results/slow_per``.

>>> {name: config.learning_rate for name, config in SLOW_PER_CONFIGS.items()}
{'lunarlander_uniform_lr4': 0.0001575, 'lunarlander_per_lr4': 0.0001575}
"""


def scored_episodes(scores: np.ndarray, scoring_started: int) -> np.ndarray:
    """The scores of a run's scored episodes: those from ``scoring_started`` on (none if
    scoring never began, ``scoring_started == -1``).

    >>> scored_episodes(np.array([9, 12, 30, 41]), 2).tolist(), scored_episodes(np.array([9]), -1).size
    ([30, 41], 0)
    """
    scores = np.asarray(scores)
    return scores[:0] if scoring_started < 0 else scores[scoring_started:]


def run_score(scored: np.ndarray, last_episodes: int | None = None) -> float:
    """A run's score: the mean of its scored episodes, or of the last ``last_episodes`` of
    them (``DQNConfig.score_last_episodes``: lesson 10's tasks).

    Raises:
        ValueError: if there is no scored episode.

    >>> run_score(np.array([30, 41])), run_score(np.array([10.0, 20.0, 60.0]), last_episodes=2)
    (35.5, 40.0)
    """
    scored = np.asarray(scored)
    if scored.size == 0:
        raise ValueError("the run has no scored episode: it has no score")
    return float(scored[-last_episodes:].mean() if last_episodes else scored.mean())
