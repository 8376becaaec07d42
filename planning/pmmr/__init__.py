"""PMMR, the paper's parallel Monte Carlo tree search.

- :mod:`planning.pmmr.search` - the search, its workers and its step loop;
- :mod:`planning.pmmr.tree` - nodes, top-k Q values, UCB with virtual visits;
- :mod:`planning.pmmr.rollout` - reward shaping and the paper's biased rollouts;
- :mod:`planning.pmmr.targeted_rollout` - the targeted rollout policy (also A*'s incumbents);
- :mod:`planning.pmmr.rollout_scene` - fast free-space tests for rollouts.
"""
