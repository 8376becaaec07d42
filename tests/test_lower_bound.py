"""Dependency graph, MFVS against brute force, and the paper cases' bound."""
from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from planning.case_io import load_case
from planning.lower_bound import (action_lower_bound, dependency_graph, is_acyclic,
                                  minimum_feedback_vertex_set_size, strongly_connected_components)


def brute_force_mfvs(adj):
    n = len(adj)
    for k in range(n + 1):
        for removed in combinations(range(n), k):
            rest = [v for v in range(n) if v not in removed]
            if is_acyclic(adj, rest):
                return k


def test_mfvs_matches_brute_force_on_random_graphs():
    rng = np.random.default_rng(0)
    for trial in range(60):
        n = int(rng.integers(2, 9))
        adj = rng.random((n, n)) < rng.uniform(0.1, 0.5)
        np.fill_diagonal(adj, False)
        got, exact = minimum_feedback_vertex_set_size(adj)
        assert exact
        assert got == brute_force_mfvs(adj), (trial, adj.astype(int))


def test_scc_partition():
    adj = np.zeros((5, 5), dtype=bool)
    adj[0, 1] = adj[1, 0] = True        # cycle {0, 1}
    adj[2, 3] = adj[3, 4] = adj[4, 2] = True  # cycle {2, 3, 4}
    adj[1, 2] = True
    comps = sorted(strongly_connected_components(adj))
    assert comps == [[0, 1], [2, 3, 4]]


def test_swap_needs_one_buffer(small_case):
    # a and b swap places: a 2-cycle, so 2 off-goal objects + 1 buffer move; slab is off goal too
    adj = dependency_graph(small_case, small_case.start)
    assert adj[0, 1] and adj[1, 0] and not adj[2].any()
    lb = action_lower_bound(small_case)
    assert (lb.off_goal, lb.mfvs, lb.actions, lb.exact) == (3, 1, 4, True)
    assert action_lower_bound(small_case, small_case.goal).actions == 0


def test_paper_cases_average(paper_dir):
    bounds = [action_lower_bound(load_case(f)).actions for f in sorted(paper_dir.glob("*.txt"))]
    assert len(bounds) == 40
    assert np.mean(bounds) == pytest.approx(6.75)
