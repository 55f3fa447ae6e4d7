"""Figures and widget callbacks of the lessons, one module per lesson family.

Each function draws on a new figure (or the ``Axes`` it is given) and returns it; none calls
``plt.show()``, so the notebooks decide when to display and the tests can inspect the result.

========================  ===========================================================
``plots.tabular``         lessons 01-02: value heat maps with policy arrows, convergence,
                          Q-learning curves, the size of a CartPole table
``plots.training``        lesson 03: score curves with running averages, ε traces, memory
                          vs visited-state histograms, the agent playing
``plots.exploration``     lesson 04: the modified ε-greedy schedule (the paper's Fig. 3)
``plots.quantile``        lesson 05: equal-width, quantile and rank bins; batch coverage
``plots.clusters``        lessons 06-07: cluster memories (Fig. 4), weights, batch shares
``plots.paper``           lesson 08: the paper's Fig. 5-9 re-drawn with confidence intervals
``plots.reproduction``    lesson 08: the paper's claims checked, and its widget callbacks
``plots.beyond``          lesson 09: the sum tree, overestimation, shared memories
========================  ===========================================================

The three figures every training lesson uses are importable from here directly.
"""

from .training import plot_epsilon, plot_memory_histograms, plot_scores, running_mean

__all__ = ["plot_epsilon", "plot_memory_histograms", "plot_scores", "running_mean"]
