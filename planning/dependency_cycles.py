"""Counting the cycles of a dependency graph (``planning.lower_bound.dependency_graph``).

A *cycle* here is an elementary directed cycle: a closed walk ``v0 -> v1 -> ... -> v0`` that
visits no vertex twice, counted once whatever vertex it starts from. A swap of two objects
is one 2-cycle. :func:`count_simple_cycles` counts them with Johnson's algorithm (D. B.
Johnson, "Finding all the elementary circuits of a directed graph", SIAM J. Comput. 1975),
stopping at ``cap``: dense graphs can have exponentially many.
"""
from __future__ import annotations

import numpy as np

from planning.lower_bound import strongly_connected_components

#: Default cap of :func:`count_simple_cycles`.
CYCLE_CAP = 100_000


def cyclic_components(adj: np.ndarray) -> int:
    """Number of strongly connected components of ``adj`` that hold a cycle."""
    return sum(1 for comp in strongly_connected_components(adj)
               if len(comp) > 1 or adj[comp[0], comp[0]])


class _Counter:
    """Johnson's circuit search from one start vertex ``s`` in a subgraph (counts only)."""

    def __init__(self, succ: dict[int, list[int]], s: int, budget: int):
        self.succ, self.s, self.budget = succ, s, budget
        self.blocked = {v: False for v in succ}
        self.b_sets: dict[int, set[int]] = {v: set() for v in succ}
        self.count = 0

    def _unblock(self, v: int) -> None:
        work = [v]
        while work:
            u = work.pop()
            if not self.blocked[u]:
                continue
            self.blocked[u] = False
            work.extend(self.b_sets[u])
            self.b_sets[u].clear()

    def circuit(self, v: int) -> bool:
        found = False
        self.blocked[v] = True
        for w in self.succ[v]:
            if self.count >= self.budget:
                return True
            if w == self.s:
                self.count += 1
                found = True
            elif not self.blocked[w] and self.circuit(w):
                found = True
        if found:
            self._unblock(v)
        else:
            for w in self.succ[v]:
                self.b_sets[w].add(v)
        return found


def count_simple_cycles(adj: np.ndarray, cap: int = CYCLE_CAP) -> tuple[int, bool]:
    """Elementary cycles of the directed graph ``adj`` (``(n, n)`` bool; a true diagonal
    entry is a 1-cycle).

    Returns:
        ``(count, exact)``: ``exact`` is False when the search stopped at ``cap`` cycles
        (``count == cap`` then).
    """
    adj = np.asarray(adj, dtype=bool)
    n = len(adj)
    total = int(np.trace(adj))
    off = adj & ~np.eye(n, dtype=bool)
    for s in range(n):
        rest = list(range(s, n))
        sub = off[np.ix_(rest, rest)]
        comp = next(c for c in strongly_connected_components(sub) if 0 in c)
        if len(comp) < 2:
            continue
        members = [rest[k] for k in comp]
        inside = set(members)
        succ = {v: [int(w) for w in np.flatnonzero(off[v]) if int(w) in inside] for v in members}
        counter = _Counter(succ, s, cap - total)
        counter.circuit(s)
        total += counter.count
        if total >= cap:
            return cap, False
    return total, True
