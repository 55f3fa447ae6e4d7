"""Environments of the course.

``make_cartpole`` builds gymnasium's ``CartPole-v1`` with the two changes the paper made
(§III-A): episodes may last 4000 steps instead of 500, and the step that *terminates* the
episode (pole beyond ±12°, cart beyond ±2.4) earns ``final_reward`` (0) instead of 1.

=============  =====================================================
observation    ``float32[4]``: cart position, cart velocity, pole angle (rad), pole angular velocity
action         ``0`` push left, ``1`` push right
reward         1 per step; ``final_reward`` on the terminating step
terminated     pole or cart out of bounds (a real end: no bootstrap)
truncated      ``max_episode_steps`` reached (time limit: the state still has value)
=============  =====================================================

>>> env = make_cartpole()
>>> obs, info = env.reset(seed=0)
>>> obs.shape, env.spec.max_episode_steps
((4,), 4000)
"""

from __future__ import annotations

import gymnasium as gym

__all__ = ["ENVIRONMENTS", "FinalRewardWrapper", "make_cartpole", "make_env", "make_frozen_lake"]

ENVIRONMENTS = ("CartPole-v1", "Acrobot-v1", "MountainCar-v0", "LunarLander-v3")
"""The tasks a training run can use: the paper's CartPole and lesson 10's three."""


class FinalRewardWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Replace the reward of the step that terminates an episode by ``final_reward``.

    Only ``terminated`` steps are changed; a step that is merely ``truncated`` (the time
    limit) keeps its ordinary reward, because the agent did nothing wrong there.

    The wrapper records its constructor arguments (``RecordConstructorArgs``), so the wrapped
    env's ``spec`` lists it with its ``final_reward`` and ``gymnasium.make(env.spec)`` rebuilds
    the same env — what vector envs, ``gymnasium.utils.env_checker.check_env`` and other
    libraries do with a spec.

    >>> env = make_cartpole(final_reward=-1.0)
    >>> [(w.name, w.kwargs) for w in env.spec.additional_wrappers]
    [('FinalRewardWrapper', {'final_reward': -1.0})]
    >>> gym.make(env.spec).final_reward
    -1.0
    """

    def __init__(self, env: gym.Env, final_reward: float = 0.0):
        gym.utils.RecordConstructorArgs.__init__(self, final_reward=final_reward)
        super().__init__(env)
        self.final_reward = float(final_reward)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated:
            reward = self.final_reward
        return obs, reward, terminated, truncated, info


def make_cartpole(
    max_episode_steps: int = 4000, final_reward: float = 0.0, render_mode: str | None = None
) -> gym.Env:
    """CartPole-v1 as in the paper: a longer time limit and a different final reward.

    Args:
        max_episode_steps: time limit of an episode (the paper: 4000; gymnasium: 500).
        final_reward: reward of the terminating step (the paper: 0; gymnasium: 1).
        render_mode: ``None``, ``"rgb_array"`` (frames for an inline animation) or
            ``"human"`` (a pygame window).

    Returns:
        A ``gymnasium.Env``. Reaching the limit gives ``truncated=True, terminated=False``.

    Raises:
        ValueError: for a ``max_episode_steps`` below 1 or an unknown ``render_mode``.

    >>> env = make_cartpole(max_episode_steps=3)
    >>> _ = env.reset(seed=1)
    >>> [env.step(0)[1:4] for _ in range(3)][-1]
    (1.0, False, True)
    """
    if int(max_episode_steps) != max_episode_steps or max_episode_steps < 1:
        raise ValueError(f"max_episode_steps must be an int >= 1, got {max_episode_steps!r}")
    if render_mode not in (None, "rgb_array", "human"):
        raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
    env = gym.make("CartPole-v1", max_episode_steps=int(max_episode_steps), render_mode=render_mode)
    return FinalRewardWrapper(env, final_reward)


def make_env(
    env_id: str = "CartPole-v1",
    max_episode_steps: int | None = None,
    final_reward: float | None = None,
    render_mode: str | None = None,
) -> gym.Env:
    """Any of the course's tasks, by gymnasium id (what a :class:`~dqn_lessons.DQNConfig` names).

    Args:
        env_id: one of :data:`ENVIRONMENTS`. ``"LunarLander-v3"`` needs ``box2d``
            (``gymnasium[box2d]``, in the course's install).
        max_episode_steps: the time limit (None: gymnasium's own, e.g. 200 for MountainCar).
        final_reward: the reward of a terminating step (None: the environment's own reward).
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.

    ``make_env("CartPole-v1", 4000, 0.0)`` is :func:`make_cartpole`'s paper CartPole.

    >>> env = make_env("MountainCar-v0")
    >>> env.spec.max_episode_steps, env.observation_space.shape, int(env.action_space.n)
    (200, (2,), 3)
    """
    if env_id not in ENVIRONMENTS:
        raise ValueError(f"env_id must be one of {ENVIRONMENTS}, got {env_id!r}")
    if max_episode_steps is not None and (
        int(max_episode_steps) != max_episode_steps or max_episode_steps < 1
    ):
        raise ValueError(
            f"max_episode_steps must be an int >= 1 or None, got {max_episode_steps!r}"
        )
    if render_mode not in (None, "rgb_array", "human"):
        raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
    kwargs = {} if max_episode_steps is None else {"max_episode_steps": int(max_episode_steps)}
    try:
        env = gym.make(env_id, render_mode=render_mode, **kwargs)
    except gym.error.DependencyNotInstalled as error:
        raise ValueError(
            f"env_id={env_id!r} needs an extra package: pip install 'gymnasium[box2d]' ({error})"
        ) from error
    return env if final_reward is None else FinalRewardWrapper(env, final_reward)


def make_frozen_lake(
    map_name: str = "4x4", is_slippery: bool = True, render_mode: str | None = None
) -> gym.Env:
    """FrozenLake from gymnasium's toy-text family, whose ``env.unwrapped.P`` is the full MDP.

    Args:
        map_name: ``"4x4"`` or ``"8x8"``.
        is_slippery: if True the agent moves in the intended direction with probability 1/3
            and to each perpendicular side with 1/3.
        render_mode: ``None``, ``"ansi"`` or ``"rgb_array"``.

    >>> env = make_frozen_lake()
    >>> len(env.unwrapped.P), int(env.action_space.n)
    (16, 4)
    """
    if map_name not in ("4x4", "8x8"):
        raise ValueError(f"map_name must be '4x4' or '8x8', got {map_name!r}")
    if render_mode not in (None, "ansi", "rgb_array", "human"):
        raise ValueError(
            f"render_mode must be None, 'ansi', 'rgb_array' or 'human', got {render_mode!r}"
        )
    return gym.make(
        "FrozenLake-v1", map_name=map_name, is_slippery=bool(is_slippery), render_mode=render_mode
    )
