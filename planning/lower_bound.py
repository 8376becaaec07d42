"""Dependency graphs and their minimum feedback vertex sets; the exact-footprint count.

Dependency graph: edge ``i -> j`` when object ``i`` is off its goal and ``i``'s
goal footprint overlaps ``j``'s current footprint (true footprints), so ``j``
must move before ``i`` can be placed *at that exact goal pose*. Every object off its
goal needs at least one action; in each cycle of a graph whose edges hold for
every placement a plan may choose, at least one object must move twice (to a
buffer, then to its goal), so ``actions >= n_off + MFVS(G)``. Each action moves
one rigid object once, and pushes only add constraints.

With the exact goal footprints of this module that argument fails: the goal test
accepts any pose within the case's tolerance, and a plan may place ``i`` where it
misses a thin overlap with ``j`` (four of the paper's cases are solved below the
count). :func:`action_lower_bound` is therefore **not** a lower bound; it is kept
as the exact-footprint count (the case generator records it as
``meta.lower_bound_actions``). The bound that every benchmark, plan and planner reports
and stops at (``lower_bound`` in ``outputs.md``) is
:func:`planning.robust_dependency.robust_lower_bound`, whose edges hold at every
pose the goal test accepts.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from planning.case import Case
from planning.geometry import overlaps_elementwise

#: Strongly connected components up to this size get an exact MFVS by subset
#: enumeration; larger ones get a cycle-packing lower bound.
EXACT_SCC_LIMIT = 16


@dataclass(frozen=True)
class LowerBound:
    """A count of actions and its parts. ``exact`` is False when an SCC was too big for exact
    MFVS (the MFVS part is then a lower bound on it)."""

    actions: int
    off_goal: int
    mfvs: int
    exact: bool


def dependency_graph(case: Case, state: np.ndarray) -> np.ndarray:
    """``(n, n)`` bool adjacency: ``adj[i, j]`` iff ``i`` is off goal and goal_i overlaps pose_j."""
    n = case.n
    off = ~case.at_goal(state)
    goal_polys = np.asarray(case.footprints(case.goal), dtype=object)
    cur_polys = np.asarray(case.footprints(state), dtype=object)
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    mask = (ii != jj) & off[:, None]
    i, j = ii[mask], jj[mask]
    adj = np.zeros((n, n), dtype=bool)
    if len(i) == 0:
        return adj
    real = overlaps_elementwise(goal_polys[i], cur_polys[j])
    adj[i[real], j[real]] = True
    return adj


def strongly_connected_components(adj: np.ndarray) -> list[list[int]]:
    """Tarjan's SCCs of a dense adjacency matrix (iterative, no recursion limit)."""
    n = len(adj)
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    stack: list[int] = []
    comps: list[list[int]] = []
    counter = 0
    succ = [list(np.flatnonzero(adj[v])) for v in range(n)]
    for root in range(n):
        if index[root] != -1:
            continue
        work = [(root, 0)]
        while work:
            v, k = work.pop()
            if k == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack[v] = True
            recurse = False
            while k < len(succ[v]):
                w = succ[v][k]
                k += 1
                if index[w] == -1:
                    work.append((v, k))
                    work.append((w, 0))
                    recurse = True
                    break
                if on_stack[w]:
                    low[v] = min(low[v], index[w])
            if recurse:
                continue
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp.append(w)
                    if w == v:
                        break
                comps.append(sorted(comp))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
    return comps


def is_acyclic(adj: np.ndarray, nodes: list[int]) -> bool:
    """Whether the subgraph induced by ``nodes`` has no cycle (Kahn's algorithm)."""
    if not nodes:
        return True
    sub = adj[np.ix_(nodes, nodes)]
    indeg = sub.sum(axis=0).astype(int)
    ready = [k for k in range(len(nodes)) if indeg[k] == 0]
    seen = 0
    while ready:
        k = ready.pop()
        seen += 1
        for m in np.flatnonzero(sub[k]):
            indeg[m] -= 1
            if indeg[m] == 0:
                ready.append(int(m))
    return seen == len(nodes)


def _exact_mfvs(adj: np.ndarray, comp: list[int]) -> int:
    for k in range(len(comp) + 1):
        for removed in combinations(comp, k):
            rest = [v for v in comp if v not in removed]
            if is_acyclic(adj, rest):
                return k
    return len(comp)


def _cycle_packing_bound(adj: np.ndarray, comp: list[int]) -> int:
    """Number of vertex-disjoint cycles found greedily: a lower bound on the MFVS."""
    alive = set(comp)
    count = 0
    while True:
        cycle = _short_cycle(adj, sorted(alive))
        if cycle is None:
            return count
        count += 1
        alive -= set(cycle)


def _short_cycle(adj: np.ndarray, nodes: list[int]) -> list[int] | None:
    node_set = set(nodes)
    best = None
    for s in nodes:
        parent = {s: None}
        frontier = [s]
        found = None
        while frontier and found is None:
            nxt = []
            for v in frontier:
                for w in np.flatnonzero(adj[v]):
                    w = int(w)
                    if w not in node_set:
                        continue
                    if w == s:
                        found = v
                        break
                    if w not in parent:
                        parent[w] = v
                        nxt.append(w)
                if found is not None:
                    break
            frontier = nxt
        if found is not None:
            cyc = [found]
            while parent[cyc[-1]] is not None:
                cyc.append(parent[cyc[-1]])
            if best is None or len(cyc) < len(best):
                best = cyc
    return best


def minimum_feedback_vertex_set_size(adj: np.ndarray) -> tuple[int, bool]:
    """Size of a minimum feedback vertex set (or a lower bound on it) and whether it is exact."""
    total, exact = 0, True
    for comp in strongly_connected_components(adj):
        if len(comp) == 1:
            total += int(adj[comp[0], comp[0]])
            continue
        if len(comp) <= EXACT_SCC_LIMIT:
            total += _exact_mfvs(adj, comp)
        else:
            total += _cycle_packing_bound(adj, comp)
            exact = False
    return total, exact


def action_lower_bound(case: Case, state: np.ndarray | None = None) -> LowerBound:
    """The exact-footprint count from ``state`` (default: the case's start): objects off
    goal + MFVS of :func:`dependency_graph`. **Not** a lower bound under the goal tolerance
    (module docstring); for the sound one use
    :func:`planning.robust_dependency.robust_lower_bound`."""
    state = case.start if state is None else state
    off = int(np.count_nonzero(~case.at_goal(state)))
    mfvs, exact = minimum_feedback_vertex_set_size(dependency_graph(case, state))
    return LowerBound(actions=off + mfvs, off_goal=off, mfvs=mfvs, exact=exact)
