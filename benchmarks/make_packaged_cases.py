"""Regenerate the generated cases shipped in ``planning/data/cases``.

Usage: ``python benchmarks/make_packaged_cases.py [--out DIR]``

- ``demo.yaml``: the first seed (from 0) whose 5-object case has exactly 2
  push-only objects, at least 4 shape families, one non-convex object and an
  action lower bound above the object count (a dependency cycle).
- ``gen_4_a.yaml``, ``gen_6_a.yaml``, ``gen_8_a.yaml``, ``gen_10_a.yaml``: the first
  seed (from 0) whose case has at least 2 push-only objects and 3 shape families
  (``gen_4_a`` is the CI's end-to-end simulation case).

Every file is a pure function of this script and :mod:`planning.generator.random_cases`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from planning.case_io import save_case
from planning.generator.random_cases import generate_case
from planning.generator.shapes import CONVEX_FAMILIES

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "planning" / "data" / "cases"


def _families(case) -> list[str]:
    """Shape family of each object (generated names are ``<family><index>``)."""
    return [o.name.rstrip("0123456789") for o in case.objects]


def _first(n: int, name: str, accept, max_seed: int = 500):
    for seed in range(max_seed):
        case = generate_case(n, seed, name=name)
        if accept(case):
            return case
    raise RuntimeError(f"no seed below {max_seed} gives an acceptable {name}")


def _demo_ok(case) -> bool:
    fams = _families(case)
    push = sum(o.push_only for o in case.objects)
    return (push == 2 and len(set(fams)) >= 4 and any(f not in CONVEX_FAMILIES for f in fams)
            and case.meta["lower_bound_actions"] > case.n)


def _gen_ok(case) -> bool:
    return sum(o.push_only for o in case.objects) >= 2 and len(set(_families(case))) >= 3


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    cases = [_first(5, "demo", _demo_ok)]
    cases += [_first(n, f"gen_{n}_a", _gen_ok) for n in (4, 6, 8, 10)]
    for case in cases:
        path = save_case(case, args.out / f"{case.name}.yaml")
        g = case.meta["generator"]
        print(f"{path}: seed {g['seed']} attempt {g['attempt']}, {case.n} objects, "
              f"{sum(o.push_only for o in case.objects)} push-only, "
              f"witness {case.meta['witness_actions']}, bound {case.meta['lower_bound_actions']}")


if __name__ == "__main__":
    main()
