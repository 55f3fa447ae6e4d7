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
