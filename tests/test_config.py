import dataclasses

import pytest

from dqn_lessons.config import PAPER_CONFIGS, PAPER_TEXT_CONFIGS, DQNConfig


def test_paper_config_names():
    assert PAPER_CONFIGS.keys() == {"cl1", "modE", "quant", "rec4", "rec8", "norm4", "norm8"}
    for name, config in PAPER_CONFIGS.items():
        assert config.name == name


def test_cl1_is_table_1():
    c = PAPER_CONFIGS["cl1"]
    assert (c.memory_size, c.batch_size, c.gamma, c.learning_rate) == (2000, 64, 0.95, 1e-3)
    assert (c.epsilon_start, c.epsilon_decay, c.epsilon_min) == (1.0, 0.001, 0.001)
    assert (c.learning_starts, c.train_every, c.max_episode_steps, c.final_reward) == (
        1000,
        1,
        4000,
        0.0,
    )
    assert c.hidden_sizes == (64, 64) and c.target_update == 0 and not c.double_dqn
    assert c.memory == "uniform" and c.exploration == "epsilon"


# Every default, written out: the paper's Table 1 and text (T), its public code (C), or the
# course's own choice where neither says (course). Lesson 03 trains DQNConfig() as "the paper's
# plain DQN", so a changed default must fail here, not pass by construction.
PAPER_DEFAULTS = {
    "memory_size": 2000,  # T
    "batch_size": 64,  # T
    "gamma": 0.95,  # T
    "hidden_sizes": (64, 64),  # T (C: 3 x 64, PAPER_CODE_CONFIGS)
    "epsilon_start": 1.0,  # C
    "epsilon_decay": 0.001,  # T
    "epsilon_min": 0.001,  # T
    "epsilon_max": 0.1,  # T (modE)
    "max_episode_steps": 4000,  # T
    "final_reward": 0.0,  # T
    "learning_starts": 1000,  # C
    "learning_rate": 1e-3,  # C (Keras' Adam default)
    "init": "he_uniform",  # C
    "loss": "mse",  # T
    "train_every": 1,  # C
    "gradient_steps": 1,  # C
    "target_update": 0,  # C (no target network)
    "double_dqn": False,
    "max_grad_norm": None,
    "memory": "uniform",
    "n_clusters": 1,  # T (cl1)
    "exploration": "epsilon",
    "env_id": "CartPole-v1",
    "episodes": 1000,  # C (1000 scored episodes)
}


def test_the_default_config_holds_the_papers_values():
    default = DQNConfig()
    assert {name: getattr(default, name) for name in PAPER_DEFAULTS} == PAPER_DEFAULTS
    cl1 = PAPER_CONFIGS["cl1"]
    assert {name: getattr(cl1, name) for name in PAPER_DEFAULTS} == PAPER_DEFAULTS


def test_variants_differ_only_where_table_1_says():
    cl1 = PAPER_CONFIGS["cl1"]
    expected = {
        # the paper's code's rule (its numbers came from the code); epsilon_max 0.1 is the default
        "modE": {
            "exploration": "modified",
            "epsilon_rule": "code",
            "epsilon_mode": "geometric",
            "epsilon_increment": 0.1,
        },
        "quant": {"memory": "quantile"},
        "rec4": {"memory": "cluster", "n_clusters": 4, "weighting": "reciprocal"},
        "rec8": {"memory": "cluster", "n_clusters": 8, "weighting": "reciprocal"},
        "norm4": {"memory": "cluster", "n_clusters": 4, "weighting": "normalised"},
        "norm8": {"memory": "cluster", "n_clusters": 8, "weighting": "normalised"},
    }
    for name, changes in expected.items():
        config = PAPER_CONFIGS[name]
        differing = {
            f.name: getattr(config, f.name)
            for f in dataclasses.fields(config)
            if getattr(config, f.name) != getattr(cl1, f.name) and f.name != "name"
        }
        assert differing == changes, name


def test_modE_text_is_the_texts_rule_with_our_increment():
    text = PAPER_TEXT_CONFIGS["modE_text"]
    assert (text.exploration, text.epsilon_rule, text.epsilon_mode) == (
        "modified",
        "text",
        "linear",
    )
    assert text.epsilon_increment == 0.001 and text.epsilon_max == 0.1
    assert dataclasses.replace(text, name="modE") != PAPER_CONFIGS["modE"]


def test_the_code_configs_differ_from_their_table_1_rows_in_one_field():
    from dqn_lessons.config import PAPER_CODE_CONFIGS

    expected = {
        "cl1_3x64": ("cl1", {"hidden_sizes": (64, 64, 64)}),
        "norm8_3x64": ("norm8", {"hidden_sizes": (64, 64, 64)}),
        "quant_width": ("quant", {"quantile_binning": "width_fallback"}),
    }
    assert set(PAPER_CODE_CONFIGS) == set(expected)
    for name, (row, changes) in expected.items():
        config, base = PAPER_CODE_CONFIGS[name], PAPER_CONFIGS[row]
        assert config.name == name
        differing = {
            f.name: getattr(config, f.name)
            for f in dataclasses.fields(config)
            if getattr(config, f.name) != getattr(base, f.name) and f.name != "name"
        }
        assert differing == changes, name


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER_CONFIGS["cl1"].gamma = 0.9


def test_every_field_is_documented():
    import inspect

    source = inspect.getsource(DQNConfig)
    for field in dataclasses.fields(DQNConfig):
        block = source.split(f"    {field.name}:", 1)[1].split("\n", 2)
        assert block[1].strip().startswith('"""'), f"{field.name} has no docstring"


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"memory": "ring"}, "memory"),
        ({"weighting": "softmax", "memory": "cluster"}, "weighting"),
        ({"weighting": "normalised"}, "weighting"),
        ({"n_clusters": 0, "memory": "cluster"}, "n_clusters"),
        ({"n_clusters": 2001, "memory": "cluster"}, "n_clusters"),
        ({"n_clusters": 4}, "n_clusters"),
        ({"gamma": 1.5}, "gamma"),
        ({"gamma": float("nan")}, "gamma"),
        ({"learning_rate": 0.0}, "learning_rate"),
        ({"batch_size": 0}, "batch_size"),
        ({"seed": -1}, "seed"),
        ({"episodes": 0}, "episodes"),
        ({"max_steps": 0}, "max_steps"),
        ({"epsilon_max": 0.0001}, "epsilon_max"),
        ({"epsilon_mode": "cubic"}, "epsilon_mode"),
        ({"exploration": "boltzmann"}, "exploration"),
        ({"hidden_sizes": (64, 0)}, "hidden_sizes"),
        ({"hidden_sizes": [64]}, "hidden_sizes"),
        ({"double_dqn": True}, "double_dqn"),
        ({"learning_starts": 10}, "learning_starts"),
        ({"learning_starts": 5000}, "learning_starts"),
        ({"distance_on": "action", "memory": "cluster"}, "distance_on"),
        # a field only another memory reads (issue 26: these were accepted and ignored)
        ({"memory": "quantile", "n_clusters": 4}, "n_clusters"),
        ({"memory": "prioritized", "n_clusters": 4}, "n_clusters"),
        ({"distance_on": "state"}, "distance_on"),
        ({"quantile_binning": "width"}, "quantile_binning"),
    ],
)
def test_bad_config_raises_naming_the_field(changes, name):
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(PAPER_CONFIGS["cl1"], **changes)


def test_describe_lists_changes():
    assert "n_clusters = 8" in PAPER_CONFIGS["norm8"].describe()
    assert "defaults" in PAPER_CONFIGS["cl1"].describe()


# -- lesson 10: the Zoo's tuned settings, and the new fields -----------------------------------

from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS, BEYOND_MEMORIES, zoo_config  # noqa: E402


@pytest.mark.parametrize(
    "env_id, values",
    [
        # (memory, batch, lr, gamma, train_every, gradient_steps, target (learning steps),
        #  ε floor, ε steps from the learning start, budget, learning start)
        ("Acrobot-v1", (50_000, 128, 6.3e-4, 0.99, 4, 4, 250, 0.1, 12_000 - 128, 100_000, 128)),
        (
            "MountainCar-v0",
            (10_000, 128, 4e-3, 0.98, 16, 8, 300, 0.07, 24_000 - 1000, 120_000, 1000),
        ),
        (
            "LunarLander-v3",
            (50_000, 128, 6.3e-4, 0.99, 4, 4, 250, 0.1, 12_000 - 128, 100_000, 128),
        ),
    ],
)
def test_zoo_config_is_the_zoos_tuned_dqn(env_id, values):
    c = zoo_config(env_id)
    assert (
        c.memory_size,
        c.batch_size,
        c.learning_rate,
        c.gamma,
        c.train_every,
        c.gradient_steps,
        c.target_update,
        c.epsilon_min,
        c.epsilon_decay_steps,
        c.max_steps,
        c.learning_starts,
    ) == values
    assert (c.hidden_sizes, c.init, c.loss, c.max_grad_norm) == (
        (256, 256),
        "torch_default",
        "huber",
        10.0,
    )
    assert c.env_id == env_id and c.final_reward is None and not c.scores_by_length
    assert c.exploration == "linear" and c.score_last_episodes == 100


def test_beyond_cartpole_grid_varies_only_the_memory():
    assert len(BEYOND_CARTPOLE_CONFIGS) == 3 * len(BEYOND_MEMORIES)
    memory_fields = {"memory", "n_clusters", "weighting", "distance_scaling"}
    for name, config in BEYOND_CARTPOLE_CONFIGS.items():
        task, memory = name.split("_", 1)
        assert config.name == name and memory in BEYOND_MEMORIES
        base = next(
            zoo_config(e)
            for e in ("Acrobot-v1", "MountainCar-v0", "LunarLander-v3")
            if zoo_config(e).name.startswith(task + "_")
        )
        differing = {
            f.name
            for f in dataclasses.fields(config)
            if getattr(config, f.name) != getattr(base, f.name)
        }
        assert differing <= memory_fields | {"name"}
        # k clusters of the tuned memory size / k
        assert config.memory_size == base.memory_size


def test_slow_per_follow_up_changes_only_the_learning_rate():
    from dqn_lessons.config import SLOW_PER_CONFIGS

    assert set(SLOW_PER_CONFIGS) == {"lunarlander_uniform_lr4", "lunarlander_per_lr4"}
    for name, config in SLOW_PER_CONFIGS.items():
        base = BEYOND_CARTPOLE_CONFIGS[name.removesuffix("_lr4")]
        differing = {
            f.name
            for f in dataclasses.fields(config)
            if getattr(config, f.name) != getattr(base, f.name)
        }
        assert config.name == name and differing == {"name", "learning_rate"}
        assert config.learning_rate * 4 == pytest.approx(base.learning_rate)


@pytest.mark.parametrize(
    "changes, parameter",
    [
        ({"env_id": "Pong-v5"}, "env_id"),
        ({"loss": "l1"}, "loss"),
        ({"gradient_steps": 0}, "gradient_steps"),
        ({"max_grad_norm": 0.0}, "max_grad_norm"),
        ({"max_grad_norm": float("nan")}, "max_grad_norm"),
        ({"exploration": "linear", "epsilon_decay_steps": 0}, "epsilon_decay_steps"),
        ({"distance_scaling": "minmax"}, "distance_scaling"),
        ({"distance_scaling": "standardised"}, "distance_scaling"),  # needs a cluster memory
        ({"score_last_episodes": 0}, "score_last_episodes"),
        ({"final_reward": float("inf")}, "final_reward"),
    ],
)
def test_new_fields_reject_bad_values_by_name(changes, parameter):
    with pytest.raises(ValueError, match=parameter):
        DQNConfig(**changes)


# -- a field only one memory or ε rule reads is rejected everywhere else -------------------------

from dqn_lessons.config import EXPLORATIONS, MEMORIES, READ_ONLY_BY  # noqa: E402

SET_AWAY_FROM_DEFAULT = {
    "n_clusters": 4,
    "weighting": "normalised",
    "distance_on": "state",
    "distance_scaling": "standardised",
    "quantile_binning": "width",
    "per_alpha": 0.7,
    "per_beta": 0.5,
    "epsilon_decay": 0.01,
    "epsilon_decay_steps": 500,
    "epsilon_max": 0.2,
    "epsilon_increment": 0.01,
    "epsilon_mode": "geometric",
    "epsilon_rule": "code",
}
CHOICES = {"memory": MEMORIES, "exploration": EXPLORATIONS}


def test_the_table_of_fields_read_by_one_choice_is_complete():
    assert set(READ_ONLY_BY) == set(SET_AWAY_FROM_DEFAULT)
    for name, value in SET_AWAY_FROM_DEFAULT.items():
        assert value != getattr(DQNConfig(), name), name


@pytest.mark.parametrize(
    "name, chosen",
    [
        (name, chosen)
        for name, (chooser, readers) in READ_ONLY_BY.items()
        for chosen in CHOICES[chooser]
        if chosen not in readers
    ],
)
def test_a_field_set_where_it_is_not_read_is_rejected_naming_it_and_its_allowed_value(name, chosen):
    chooser, readers = READ_ONLY_BY[name]
    default = getattr(DQNConfig(), name)
    with pytest.raises(ValueError) as error:
        DQNConfig(**{chooser: chosen, name: SET_AWAY_FROM_DEFAULT[name]})
    message = str(error.value)
    assert message.startswith(f"{name} must be {default!r} (its default) unless {chooser} is ")
    assert all(repr(reader) in message for reader in readers)
    assert f"{chooser}={chosen!r}" in message
    DQNConfig(**{chooser: chosen})  # the same choice with the field left alone is fine


@pytest.mark.parametrize(
    "name, chosen",
    [(name, chosen) for name, (_, readers) in READ_ONLY_BY.items() for chosen in readers],
)
def test_a_field_set_where_it_is_read_is_accepted(name, chosen):
    chooser, _ = READ_ONLY_BY[name]
    DQNConfig(**{chooser: chosen, name: SET_AWAY_FROM_DEFAULT[name]})


def test_per_beta_steps_is_accepted_on_every_memory():
    # the one exception (see READ_ONLY_BY): zoo_config gives every memory the task's budget,
    # and quick mode / lesson 10's short runs shorten max_steps without touching it
    for memory in MEMORIES:
        DQNConfig(memory=memory, per_beta_steps=60_000, n_clusters=1)
    dataclasses.replace(BEYOND_CARTPOLE_CONFIGS["mountaincar_uniform"], max_steps=1000)


def test_epsilon_max_below_epsilon_min_matters_only_where_epsilon_max_is_read():
    DQNConfig(exploration="linear", epsilon_start=1.0, epsilon_min=0.2)  # epsilon_max unread
    with pytest.raises(ValueError, match="epsilon_max"):
        DQNConfig(exploration="modified", epsilon_min=0.2)


def test_every_config_the_package_defines_is_accepted():
    from dqn_lessons import config as module

    suites = (
        module.PAPER_CONFIGS,
        module.PAPER_TEXT_CONFIGS,
        module.PAPER_CODE_CONFIGS,
        module.BEYOND_CONFIGS,
        module.BEYOND_CARTPOLE_CONFIGS,
        module.SLOW_PER_CONFIGS,
    )
    names = [name for suite in suites for name in suite]
    assert "quant_width" in names and len(names) == len(set(names))
    for suite in suites:
        for config in suite.values():
            # rebuilding from its fields runs every check again
            assert DQNConfig(**dataclasses.asdict(config) | {"hidden_sizes": config.hidden_sizes})


def test_every_config_stored_in_results_is_accepted():
    from pathlib import Path

    from dqn_lessons.experiments import load_results

    root = Path(__file__).resolve().parent.parent / "results"
    files = sorted(root.rglob("seed-*.json"))
    assert len(files) >= 400  # the paper's, lesson 9's, lesson 10's grids and the follow-ups
    results = load_results(root)
    assert results.errors == {}
    assert sum(len(runs) for runs in results.values()) == len(files)
