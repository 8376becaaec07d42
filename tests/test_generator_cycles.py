"""``planning.dependency_cycles``: elementary cycle counts against brute force."""
from __future__ import annotations

from itertools import permutations

import numpy as np
import pytest

from planning.dependency_cycles import count_simple_cycles, cyclic_components


def brute_force_cycles(adj: np.ndarray) -> int:
    """Cycles counted once each: orderings of a vertex set that start at its smallest vertex."""
    n = len(adj)
    total = int(np.trace(adj))
    for k in range(2, n + 1):
        for perm in permutations(range(n), k):
            if perm[0] != min(perm):
                continue
            if all(adj[a, b] for a, b in zip(perm, perm[1:] + perm[:1])):
                total += 1
    return total


@pytest.mark.parametrize("n, expected", [(2, 1), (3, 5), (4, 20)])
def test_complete_digraphs(n, expected):
    adj = ~np.eye(n, dtype=bool)
    assert count_simple_cycles(adj) == (expected, True)
    assert cyclic_components(adj) == 1


def test_acyclic_graph_and_self_loop():
    dag = np.triu(np.ones((5, 5), dtype=bool), k=1)
    assert count_simple_cycles(dag) == (0, True)
    assert cyclic_components(dag) == 0
    dag[2, 2] = True
    assert count_simple_cycles(dag) == (1, True)
    assert cyclic_components(dag) == 1


def test_random_graphs_match_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(40):
        n = int(rng.integers(2, 7))
        adj = rng.uniform(size=(n, n)) < rng.uniform(0.2, 0.6)
        np.fill_diagonal(adj, False)
        assert count_simple_cycles(adj)[0] == brute_force_cycles(adj)


def test_cap_stops_the_count():
    adj = ~np.eye(7, dtype=bool)          # 2365 cycles
    assert count_simple_cycles(adj, cap=50) == (50, False)
    assert count_simple_cycles(adj)[0] == brute_force_cycles(adj)
