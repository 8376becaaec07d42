"""What the run loop learns from a fault whose cause is deterministic, so that it is not
retried as it was (``docs/recovery.md``).

A ``suction_miss`` (the cup did not seal, or sealed and could not lift) is
deterministic when

- the backend tells its cause (:attr:`robot.errors.SuctionMissError.cause`):
  ``geometry`` (the cup overhangs the flat top, or the top is tilted, where it came
  down: the simulator's seal check) or ``too_heavy`` (the cup seals but cannot lift
  the object); or
- the same object refused the cup twice at the same seal point (within
  :data:`planning.seal.SAME_POINT_M`), whatever the backend said (a real cell's vacuum
  input says only that no seal came).

A miss the loop injected itself (``--inject``) is noise by construction, never a
lesson; nor is a geometric refusal where the cup came down more than
:data:`BELIEF_MISS_M` from the seal point it aimed at (the backend's
:attr:`robot.errors.SuctionMissError.landed_xy`): the object was not where the loop
believed (two look-alikes traded places, an object moved unseen), and that is what the
next observation corrects; the seal point is not to blame. For a deterministic miss :meth:`Lessons.after_miss` returns what changes before
the loop observes again, re-fits the poses and plans: another seal point (the point
with the most margin on the flat top, :func:`planning.seal.another_seal_point`),
another primitive (an object the cup cannot lift is pushed from then on), or a stop
with the reason when neither is left. Any other miss is retried as it is (observe,
re-fit, plan again from what is seen: the same seal point).

Points are in the object frame (m), as the case's polygon.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from planning.actions import Action
from planning.case import PICK_PLACE, PUSH, Case
from planning.seal import (DEFAULT_SEAL_CHECK, SAME_POINT_M, SealCheck, action_seal_point,
                           another_seal_point, choose_seal_point)


#: A cup that came down this far (m, object frame) from the seal point it aimed at missed
#: the object's believed pose, not its seal point: the perception's worst measured error
#: is 2.9 mm on the paper's 40 cases and 5.2 mm for one observation of a built outline
#: (``docs/benchmarks.md``), so 15 mm is about three times the worst; the look-alike swap
#: of ``case_5_5`` lands the cup 150 mm off.
BELIEF_MISS_M = 0.015


@dataclass(frozen=True)
class Lesson:
    """What one deterministic fault changes.

    Attributes:
        change: ``"seal_point"`` (the object is held elsewhere from now on),
            ``"primitive"`` (it is pushed, no longer picked) or ``"stop"`` (nothing else
            is left: the run ends with ``reason``).
        reason: one line for the events and the console.
        case: the case to plan with from now on (``None`` for ``stop``).
        fields: what the ``recovery`` event records of it (JSON-serialisable).
    """

    change: str
    reason: str
    case: Case | None = None
    fields: dict = field(default_factory=dict)


def _mm(point) -> list[float]:
    return [round(1000.0 * float(v), 1) for v in point]


class Lessons:
    """The seal points each object refused in one run, and what follows from them.

    Args:
        check: the configured cup and seal tolerance (``SuctionModel.seal_check()``).
    """

    def __init__(self, check: SealCheck | None = None):
        self.check = check if check is not None else DEFAULT_SEAL_CHECK
        #: object name -> the seal points (object frame, m) where the cup was refused
        self.refused: dict[str, list[tuple[float, float]]] = {}

    def after_miss(self, fault, action: Action, case: Case, injected: bool) -> Lesson | None:
        """The lesson of a ``suction_miss`` ``fault`` met executing ``action`` on ``case``
        (the case the loop plans with), or ``None`` when it is retried as it is (an
        injected miss, or a first miss of unknown cause at this point)."""
        if injected:
            return None
        spec = case.objects[action.obj]
        cause = getattr(fault, "cause", None)
        if cause == "too_heavy":
            return self._push_instead(case, action)
        point = action_seal_point(action, case)
        landed = getattr(fault, "landed_xy", None)
        if cause == "geometry" and landed is not None and float(
                np.hypot(landed[0] - point[0], landed[1] - point[1])) > BELIEF_MISS_M:
            return None
        refused = self.refused.setdefault(spec.name, [])
        again = any(float(np.hypot(point[0] - r[0], point[1] - r[1])) < SAME_POINT_M
                    for r in refused)
        refused.append(point)
        if cause != "geometry" and not again:
            return None
        why = ("refused by the geometry" if cause == "geometry"
               else "refused twice at the same point")
        nxt = another_seal_point(spec, refused, self.check)
        if nxt is None:
            best = choose_seal_point(spec, self.check)
            return Lesson("stop", (
                f"the cup was {why} on '{spec.name}' at "
                + ", ".join(f"({p[0]:+.1f}, {p[1]:+.1f})" for p in map(_mm, refused))
                + f" mm (object frame), and no other point of its flat top has "
                f"{self.check.tolerance_m * 1000:.1f} mm of margin (the most: "
                f"{best.best_margin_m * 1000:.1f} mm at ({_mm(best.best_point)[0]:+.1f}, "
                f"{_mm(best.best_point)[1]:+.1f}) mm): it needs a person (check the "
                f"object, its shape and where it lies)"),
                fields={"refused": [_mm(p) for p in refused]})
        moved = dataclasses.replace(spec, seal_point=(float(nxt[0]), float(nxt[1])))
        objects = tuple(moved if o is spec else o for o in case.objects)
        margin = choose_seal_point(spec, self.check).best_margin_m
        return Lesson("seal_point", (
            f"the cup was {why} on '{spec.name}' at ({_mm(point)[0]:+.1f}, "
            f"{_mm(point)[1]:+.1f}) mm: it seals at ({_mm(nxt)[0]:+.1f}, {_mm(nxt)[1]:+.1f}) "
            f"mm from now on, the point with the most margin ({margin * 1000:.1f} mm)"),
            case=dataclasses.replace(case, objects=objects),
            fields={"seal_point": _mm(nxt), "refused": [_mm(p) for p in refused],
                    "margin_mm": round(margin * 1000.0, 2)})

    def _push_instead(self, case: Case, action: Action) -> Lesson:
        """The cup sealed but could not lift: pick-n-place is dropped for the object."""
        spec = case.objects[action.obj]
        if action.kind != PICK_PLACE or PUSH not in spec.primitives:
            return Lesson("stop", f"the cup cannot lift '{spec.name}' and it may not be "
                                  f"pushed: it needs a person")
        moved = dataclasses.replace(spec, primitives=(PUSH,))
        objects = tuple(moved if o is spec else o for o in case.objects)
        return Lesson("primitive", f"the cup cannot lift '{spec.name}': it is pushed from "
                                   f"now on", case=dataclasses.replace(case, objects=objects),
                      fields={"primitives": [PUSH]})
