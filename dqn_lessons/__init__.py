"""dqn_lessons: the helper package behind the notebook course on Deep Q-Networks and
experience diversity in replay memories.

Modules:
    envs         CartPole as the paper changed it, and FrozenLake for the tabular lessons.
    tabular      value iteration and tabular Q-learning.
    exploration  ε-greedy and the paper's modified ε-greedy schedules.
    memory       replay memories: uniform, quantile, cluster (and their weights).
    config       DQNConfig and the paper's configurations (Table 1).
    networks     the Q-network.
    agent        the DQN agent: acting and one learning step.
    train        the training loop.
    plots        figures used by the lessons (each a plain, tested function).
"""

__version__ = "0.1.0"
