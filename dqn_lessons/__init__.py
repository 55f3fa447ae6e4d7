"""dqn_lessons: the helper package behind the notebook course on Deep Q-Networks and
experience diversity in replay memories.

Modules:
    envs         CartPole as the paper changed it, FrozenLake for the tabular lessons, and
                 lesson 10's Acrobot, MountainCar and LunarLander.
    tabular      value iteration and tabular Q-learning.
    exploration  ε-greedy, the paper's modified ε-greedy and SB3's linear schedules (and a
                 schedule driven through made-up episodes, lesson 04).
    memory       replay memories: uniform, quantile, cluster, prioritized (and their weights,
                 the Memory protocol, what a memory holds against what was visited).
    binning      lesson 05's per-feature bins (equal width, quantiles, ranks) and coverage.
    validation   the checks of every parameter (an int not a bool, a real in range, a choice).
    config       DQNConfig, the paper's configurations (Table 1) and lesson 10's (the Zoo's).
    networks     the Q-network.
    agent        the DQN agent: acting, one learning step, one episode played (rollout).
    train        the training loop.
    batched      train_many: many seeds in lockstep with stacked networks.
    experiments  the paper's protocol, the grid runner and its result files.
    stats        bootstrap confidence intervals and comparisons across seeds.
    verdicts     the one rule that decides every comparison (better, worse, no better).
    readings     what the verdicts say, in words (the paper's claims, lesson 10's follow-up).
    report       the summary table and figures of a results folder.
    multiagent   lesson 09: several agents sharing one memory.
    tasks        lessons 10-11: the memories on three other tasks, on one normalised scale.
    plots        figures and widget callbacks of the lessons (plain, tested functions); they
                 draw, and nothing outside them and the report imports them.

Command line: ``python -m dqn_lessons {reproduce,verify,report,train,exercises,site} --help``.
"""

__version__ = "0.1.0"
