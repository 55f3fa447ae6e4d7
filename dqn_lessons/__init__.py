"""dqn_lessons: the helper package behind the notebook course on Deep Q-Networks and
experience diversity in replay memories.

Modules:
    envs         CartPole as the paper changed it, FrozenLake for the tabular lessons, and
                 lesson 10's Acrobot, MountainCar and LunarLander.
    tabular      value iteration and tabular Q-learning.
    exploration  ε-greedy, the paper's modified ε-greedy and SB3's linear schedules.
    memory       replay memories: uniform, quantile, cluster, prioritized (and their weights).
    config       DQNConfig, the paper's configurations (Table 1) and lesson 10's (the Zoo's).
    networks     the Q-network.
    agent        the DQN agent: acting and one learning step.
    train        the training loop.
    batched      train_many: many seeds in lockstep with stacked networks.
    experiments  the paper's protocol, the grid runner and its result files.
    stats        bootstrap confidence intervals and comparisons across seeds.
    report       the summary table and figures of a results folder.
    multiagent   lesson 09: several agents sharing one memory.
    tasks        lessons 10-11: the memories on three other tasks, on one normalised scale.
    plots        figures and widget callbacks of the lessons (plain, tested functions).

Command line: ``python -m dqn_lessons {reproduce,verify,report,train,exercises,site} --help``.
"""

__version__ = "0.1.0"
