import numpy as np
import pytest

from dqn_lessons.envs import make_cartpole, make_frozen_lake


def run_until_done(env, action=0):
    rewards = []
    while True:
        _, reward, terminated, truncated, _ = env.step(action)
        rewards.append(reward)
        if terminated or truncated:
            return rewards, terminated, truncated


def test_cartpole_terminating_step_gets_final_reward():
    env = make_cartpole(final_reward=0.0)
    env.reset(seed=0)
    rewards, terminated, truncated = run_until_done(env, action=0)  # always left: falls fast
    assert terminated and not truncated
    assert rewards[-1] == 0.0
    assert all(r == 1.0 for r in rewards[:-1])


def test_cartpole_custom_final_reward():
    env = make_cartpole(final_reward=-5.0)
    env.reset(seed=0)
    rewards, terminated, _ = run_until_done(env)
    assert terminated and rewards[-1] == -5.0


def test_cartpole_truncation_is_not_termination_and_keeps_reward():
    env = make_cartpole(max_episode_steps=5)
    env.reset(seed=0)
    rewards, terminated, truncated = run_until_done(env, action=1)
    assert truncated and not terminated
    assert rewards == [1.0] * 5


def test_cartpole_default_limit_is_the_papers_4000():
    env = make_cartpole()
    assert env.spec.max_episode_steps == 4000
    obs, _ = env.reset(seed=3)
    assert obs.shape == (4,) and obs.dtype == np.float32


def test_cartpole_renders_rgb_frames():
    env = make_cartpole(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"max_episode_steps": 2.5}, "max_episode_steps"),
        ({"render_mode": "video"}, "render_mode"),
    ],
)
def test_cartpole_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        make_cartpole(**kwargs)


def test_frozen_lake_has_transition_table():
    env = make_frozen_lake(is_slippery=False)
    P = env.unwrapped.P
    assert len(P) == 16
    for s in P:
        for a in P[s]:
            assert sum(p for p, *_ in P[s][a]) == pytest.approx(1.0)


def test_frozen_lake_bad_map():
    with pytest.raises(ValueError, match="map_name"):
        make_frozen_lake(map_name="3x3")


# -- make_env: every task of the course ---------------------------------------------------------

from dqn_lessons.envs import ENVIRONMENTS, make_env  # noqa: E402


@pytest.mark.parametrize(
    "env_id, limit, dims, actions",
    [
        ("CartPole-v1", 500, 4, 2),
        ("Acrobot-v1", 500, 6, 3),
        ("MountainCar-v0", 200, 2, 3),
        ("LunarLander-v3", 1000, 8, 4),
    ],
)
def test_make_env_builds_each_task_with_gymnasiums_limits(env_id, limit, dims, actions):
    assert env_id in ENVIRONMENTS
    env = make_env(env_id)
    obs, _ = env.reset(seed=0)
    assert env.spec.max_episode_steps == limit
    assert obs.shape == (dims,) and int(env.action_space.n) == actions
    env.close()


def test_make_env_cartpole_is_the_papers_cartpole():
    a, b = make_env("CartPole-v1", 4000, 0.0), make_cartpole()
    a.reset(seed=3), b.reset(seed=3)
    for step in range(200):
        ra, rb = a.step(step % 2), b.step(step % 2)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        if ra[2] or ra[3]:
            break
    assert a.spec.max_episode_steps == 4000


def test_make_env_keeps_the_tasks_own_reward_unless_asked():
    env = make_env("MountainCar-v0", max_episode_steps=5)
    env.reset(seed=0)
    rewards = [env.step(1)[1] for _ in range(5)]
    assert rewards == [-1.0] * 5  # MountainCar: -1 per step, truncated at the limit


def test_make_env_rejects_bad_input_by_name():
    with pytest.raises(ValueError, match="env_id"):
        make_env("Pong-v5")
    with pytest.raises(ValueError, match="max_episode_steps"):
        make_env("Acrobot-v1", max_episode_steps=0)
    with pytest.raises(ValueError, match="render_mode"):
        make_env("Acrobot-v1", render_mode="ansi")


# -- gymnasium's own checker, and recreating an env from its spec -------------------------------

import gymnasium as gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

EVERY_ENV = {
    "make_cartpole()": lambda: make_cartpole(),
    "make_cartpole(final_reward=-5)": lambda: make_cartpole(
        max_episode_steps=50, final_reward=-5.0
    ),
    "make_frozen_lake()": lambda: make_frozen_lake(),
    "make_frozen_lake('8x8', False)": lambda: make_frozen_lake("8x8", is_slippery=False),
    **{f"make_env({env_id!r})": (lambda e=env_id: make_env(e)) for env_id in ENVIRONMENTS},
    **{
        f"make_env({env_id!r}, 300, 0.0)": (lambda e=env_id: make_env(e, 300, 0.0))
        for env_id in ENVIRONMENTS
    },
}


@pytest.mark.parametrize("name", list(EVERY_ENV))
def test_every_env_passes_gymnasiums_env_checker(name, monkeypatch):
    # check_env also re-makes the env from its spec in each declared render mode ("human"
    # included): a dummy video driver lets pygame do that without a display.
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = EVERY_ENV[name]()
    check_env(env)  # raises on any failure (a wrapper whose spec cannot rebuild it, among them)
    env.close()


@pytest.mark.parametrize("final_reward", [0.0, -5.0])
def test_an_env_made_from_its_spec_is_the_same_env(final_reward):
    env = make_env("CartPole-v1", 300, final_reward)
    again = gym.make(env.spec)
    assert again.spec == env.spec and again.spec.max_episode_steps == 300
    for e in (env, again):
        e.reset(seed=4)
    for _ in range(300):  # always left: the pole falls, and the final step gets final_reward
        a, b = env.step(0), again.step(0)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
        if a[2] or a[3]:
            break
    assert a[2] and a[1] == final_reward


def test_a_paper_cartpole_pickles_and_comes_back_the_same():
    import pickle

    env = make_cartpole()
    env.reset(seed=2)
    copy = pickle.loads(pickle.dumps(env))
    for action in (0, 1, 1, 0, 0):
        a, b = env.step(action), copy.step(action)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
