"""The search tree of PMMR: nodes, top-k Q values, UCB with virtual visits.

Selection score of a child (DESIGN.md, WU-UCT style virtual visits ``N^`` for
simulations still in flight)::

    score = Q * N / (N + N^) + c * sqrt(2 ln(N_parent + N^_parent) / (N + N^))

where ``Q`` is the mean of the node's ``top_k`` best backed-up rewards (so with
``N <= top_k`` the first term is the paper's ``sum / (N + N^)``). Unvisited
children score ``+inf``. Widening: a node with untried actions grows a new child
while it has fewer than ``ceil(widen_k * (N + N^ + 1) ** widen_alpha)`` children
(progressive widening). The release instead widened while the best child's score
was below a first-play value ``fpu + c sqrt(ln(N + N^))``; with rewards of order 1
and the ~10^2 simulations per step that 2 cores afford, that rule widens the root
forever and the tree never gets deeper than one level, so it is kept only as an
option (``widen_k = 0``).
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class Node:
    """One state of the search.

    Attributes:
        state: ``(n, 3)`` poses.
        depth: actions from the episode's start (absolute).
        cost: paper cost accumulated from the episode's start.
        at_goal: per-object goal flags of *this* node's state (not the parent's).
        solved: every object at its goal.
        action: the move from the parent: ``(obj, pose)``; the executable
            :class:`Action` is made when the node is executed.
        visits, virtual: ``N`` and ``N^``.
        top: min-heap of the ``top_k`` best rewards.
        candidates: untried ``(obj, pose)`` moves, best first; ``None`` until sampled.
    """

    state: np.ndarray
    depth: int
    cost: float
    at_goal: np.ndarray
    solved: bool
    parent: "Node | None" = None
    action: tuple[int, np.ndarray] | None = None
    children: list["Node"] = field(default_factory=list)
    visits: int = 0
    virtual: int = 0
    top: list[float] = field(default_factory=list)
    reward_sum: float = 0.0
    candidates: list | None = None
    exhausted: bool = False

    @property
    def q(self) -> float:
        """Mean of the kept top-k rewards (0 before any visit)."""
        return self.reward_sum / len(self.top) if self.top else 0.0

    def add_reward(self, reward: float, top_k: int) -> None:
        """Record one backed-up reward, keeping only the ``top_k`` best."""
        if len(self.top) < top_k:
            heapq.heappush(self.top, reward)
            self.reward_sum += reward
        elif reward > self.top[0]:
            self.reward_sum += reward - heapq.heapreplace(self.top, reward)

    @property
    def expandable(self) -> bool:
        return not self.exhausted and not self.solved


def ucb(child: Node, parent: Node, c: float) -> float:
    """The selection score of ``child`` under ``parent`` (module docstring)."""
    n = child.visits + child.virtual
    if n == 0:
        return math.inf
    n_parent = max(parent.visits + parent.virtual, 1)
    exploit = child.q * child.visits / n
    return exploit + c * math.sqrt(2.0 * math.log(n_parent) / n)


def best_child_by_ucb(node: Node, c: float) -> tuple[Node | None, float]:
    """The child with the highest :func:`ucb` and its score (``None`` without children)."""
    best, best_score = None, -math.inf
    for ch in node.children:
        s = ucb(ch, node, c)
        if s > best_score:
            best, best_score = ch, s
    return best, best_score


def should_widen(node: Node, c: float, fpu: float, widen_k: float = 2.0,
                 widen_alpha: float = 0.5) -> bool:
    """Whether ``node`` should grow a new child rather than descend (module docstring)."""
    if not node.expandable:
        return False
    if not node.children:
        return True
    n = node.visits + node.virtual
    if widen_k > 0:
        return len(node.children) < math.ceil(widen_k * (n + 1) ** widen_alpha)
    _, best = best_child_by_ucb(node, c)
    return best < fpu + c * math.sqrt(math.log(max(n, 1)))


def add_virtual(path: list[Node]) -> None:
    for node in path:
        node.virtual += 1


def backpropagate(path: list[Node], rewards: list[float], top_k: int, virtual: bool) -> None:
    """Add ``rewards`` (one per simulation) to every node of ``path``; undo one virtual visit."""
    for node in path:
        if virtual:
            node.virtual -= 1
        for r in rewards:
            node.visits += 1
            node.add_reward(r, top_k)


def best_root_child(root: Node, tie_break=None) -> Node | None:
    """The root child with the highest Q, ``None`` without children.

    Ties go to ``tie_break(child)`` (higher first) when given, then to the most visits.
    """
    if not root.children:
        return None
    return max(root.children, key=lambda ch: (ch.q, tie_break(ch) if tie_break else 0.0,
                                              ch.visits))
