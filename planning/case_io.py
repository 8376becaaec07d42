"""Reading and writing cases: ``remp-case/1`` YAML and the paper's ``.txt`` format.

Every rejection raises :class:`~planning.errors.CaseFormatError` whose message is
one line naming the file, the object and the field (``case-format.md``).
"""
from __future__ import annotations

import ast
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from planning.case import (PAPER_WORKSPACE, PICK_PLACE, PRIMITIVES, PUSH, Case, ObjectSpec,
                           Tolerance, Workspace, normalise_state)
from planning.errors import CaseFormatError
from planning.geometry import inside_workspace, is_simple_polygon, overlap_matrix, signed_area
from planning.input_numbers import POSITIVE, integer_problem, number_problem
from planning.object_models import parse_model

FORMAT = "remp-case/1"
NAME_RE = re.compile(r"^[A-Za-z0-9_.-]+$")
MAX_OBJECTS = 32
TOP_LEVEL_KEYS = {"format", "name", "frame", "workspace", "tolerance", "objects", "meta"}
REQUIRED_TOP_LEVEL = ("format", "name", "workspace", "objects")
OBJECT_KEYS = {"name", "primitives", "polygon", "height", "symmetry", "color", "start", "goal",
               "model", "mass"}
REQUIRED_OBJECT_KEYS = ("name", "primitives", "polygon", "start", "goal")
#: Closing vertex equal to the first within this distance (m) is dropped.
CLOSING_VERTEX_TOL = 1e-12


class _Checker:
    """Validation helpers that raise errors naming ``source``/object/field."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, reason: str, obj: str | None = None, field: str | None = None):
        raise CaseFormatError(reason, source=self.source, obj=obj, field=field)

    def number(self, value: Any, obj: str | None, field: str, sign: str | None = None,
               wrong_sign: str = "must be positive, got {number}") -> float:
        """``value`` as a float when it is a finite number of the asked ``sign``
        (:func:`planning.input_numbers.number_problem`; ``wrong_sign`` is the template of
        its reason); else the case error naming ``obj`` and ``field``."""
        problem = number_problem(value, sign, not_a_number="expected a number, got {value!r}",
                                 not_finite="number is not finite: {value!r}",
                                 wrong_sign=wrong_sign)
        if problem is not None:
            self.fail(problem, obj, field)
        return float(value)

    def vector(self, value: Any, length: int, obj: str | None, field: str) -> list[float]:
        if not isinstance(value, (list, tuple)) or len(value) != length:
            self.fail(f"expected a list of {length} numbers, got {value!r}", obj, field)
        return [self.number(v, obj, field) for v in value]


def case_from_dict(data: Any, source: str = "<case>") -> Case:
    """Validate a parsed ``remp-case/1`` mapping and build the :class:`Case`.

    Raises:
        CaseFormatError: on the first rule broken, naming ``source``, object and field.
    """
    chk = _Checker(source)
    if not isinstance(data, dict):
        chk.fail("a case file must be a YAML mapping")
    unknown = sorted(set(map(str, data)) - TOP_LEVEL_KEYS)
    if unknown:
        chk.fail(f"unknown top-level key(s) {', '.join(unknown)}", field=unknown[0])
    for key in REQUIRED_TOP_LEVEL:
        if key not in data:
            chk.fail("missing required field", field=key)
    if data["format"] != FORMAT:
        chk.fail(f"unknown format {data['format']!r} (expected {FORMAT!r})", field="format")
    name = data["name"]
    if not isinstance(name, str) or not NAME_RE.match(name):
        chk.fail(f"name must match [A-Za-z0-9_.-]+, got {name!r}", field="name")
    frame = data.get("frame", "robot_base")
    if not isinstance(frame, str) or not frame:
        chk.fail(f"frame must be a non-empty string, got {frame!r}", field="frame")

    workspace = _workspace(chk, data["workspace"])
    tolerance = _tolerance(chk, data.get("tolerance", {}))
    meta = data.get("meta", {})
    if meta is None:
        meta = {}
    if not isinstance(meta, dict):
        chk.fail("meta must be a mapping", field="meta")

    raw_objects = data["objects"]
    if not isinstance(raw_objects, list) or not raw_objects:
        chk.fail("objects must be a non-empty list", field="objects")
    if len(raw_objects) > MAX_OBJECTS:
        chk.fail(f"at most {MAX_OBJECTS} objects, got {len(raw_objects)}", field="objects")
    objects, starts, goals = [], [], []
    seen: set[str] = set()
    for k, raw in enumerate(raw_objects):
        spec, start, goal = _object(chk, raw, k)
        if spec.name in seen:
            chk.fail("duplicate object name", obj=spec.name, field="name")
        seen.add(spec.name)
        objects.append(spec)
        starts.append(start)
        goals.append(goal)

    case = Case(name=name, workspace=workspace, objects=tuple(objects),
                start=normalise_state(np.array(starts)), goal=normalise_state(np.array(goals)),
                tolerance=tolerance, frame=frame, meta=dict(meta))
    for field_name, state in (("start", case.start), ("goal", case.goal)):
        check_state_free(case, state, chk, field_name)
    return case


def check_state_free(case: Case, state: np.ndarray, chk: _Checker, field_name: str) -> None:
    """Reject a state whose true footprints leave the workspace or overlap."""
    polys = case.footprints(state)
    inside = inside_workspace(np.asarray(polys, dtype=object), case.workspace.bounds)
    for obj, ok in zip(case.objects, inside):
        if not ok:
            chk.fail("footprint is not inside the workspace", obj=obj.name, field=field_name)
    hits = overlap_matrix(polys)
    if hits.any():
        i, j = np.argwhere(np.triu(hits))[0]
        chk.fail(f"footprint overlaps object '{case.objects[j].name}'",
                 obj=case.objects[i].name, field=field_name)


def _workspace(chk: _Checker, raw: Any) -> Workspace:
    if not isinstance(raw, dict):
        chk.fail("workspace must be a mapping with x and y", field="workspace")
    unknown = sorted(set(map(str, raw)) - {"x", "y"})
    if unknown:
        chk.fail(f"unknown key(s) {', '.join(unknown)}", field="workspace")
    limits = []
    for axis in ("x", "y"):
        if axis not in raw:
            chk.fail("missing required field", field=f"workspace.{axis}")
        lo, hi = chk.vector(raw[axis], 2, None, f"workspace.{axis}")
        if not lo < hi:
            chk.fail(f"needs min < max, got [{lo}, {hi}]", field=f"workspace.{axis}")
        limits += [lo, hi]
    return Workspace(*limits)


def _tolerance(chk: _Checker, raw: Any) -> Tolerance:
    if raw is None:
        return Tolerance()
    if not isinstance(raw, dict):
        chk.fail("tolerance must be a mapping", field="tolerance")
    unknown = sorted(set(map(str, raw)) - {"position", "angle_deg"})
    if unknown:
        chk.fail(f"unknown key(s) {', '.join(unknown)}", field="tolerance")
    values = {}
    for key in ("position", "angle_deg"):
        if key in raw:
            values[key] = chk.number(raw[key], None, f"tolerance.{key}", POSITIVE)
    return Tolerance(**values)


def _object(chk: _Checker, raw: Any, index: int) -> tuple[ObjectSpec, list[float], list[float]]:
    label = f"#{index}"
    if not isinstance(raw, dict):
        chk.fail("each object must be a mapping", obj=label, field="objects")
    name = raw.get("name")
    if isinstance(name, str) and NAME_RE.match(name):
        label = name
    unknown = sorted(set(map(str, raw)) - OBJECT_KEYS)
    if unknown:
        chk.fail(f"unknown key(s) {', '.join(unknown)}", obj=label, field=unknown[0])
    for key in REQUIRED_OBJECT_KEYS:
        if key not in raw:
            chk.fail("missing required field", obj=label, field=key)
    if not isinstance(name, str) or not NAME_RE.match(name):
        chk.fail(f"name must match [A-Za-z0-9_.-]+, got {name!r}", obj=label, field="name")

    prims = raw["primitives"]
    if not isinstance(prims, list) or not prims:
        chk.fail("primitives must be a non-empty list", obj=name, field="primitives")
    for p in prims:
        if p not in PRIMITIVES:
            chk.fail(f"unknown primitive {p!r} (expected pick_place or push)", obj=name,
                     field="primitives")
    if len(set(prims)) != len(prims):
        chk.fail("primitive listed twice", obj=name, field="primitives")
    primitives = tuple(p for p in PRIMITIVES if p in prims)

    polygon = _polygon(chk, raw["polygon"], name)
    height = chk.number(raw.get("height", 0.05), name, "height", POSITIVE)
    symmetry = _symmetry(chk, raw.get("symmetry", 1), name)
    color = raw.get("color")
    if color is not None:
        color = tuple(chk.vector(color, 3, name, "color"))
        if not all(0.0 <= c <= 1.0 for c in color):
            chk.fail(f"RGB values must lie in 0..1, got {list(color)}", obj=name, field="color")
    model = None
    if raw.get("model") is not None:
        model = parse_model(chk, raw["model"], name, polygon, height)
    mass = None
    if raw.get("mass") is not None:
        mass = chk.number(raw["mass"], name, "mass", POSITIVE,
                          wrong_sign="must be positive (kg), got {number}")
    start = chk.vector(raw["start"], 3, name, "start")
    goal = chk.vector(raw["goal"], 3, name, "goal")
    spec = ObjectSpec(name=name, primitives=primitives, polygon=polygon, height=height,
                      symmetry=symmetry, color=color, model=model, mass=mass)
    return spec, start, goal


def _symmetry(chk: _Checker, raw: Any, name: str) -> int:
    """The object's rotational symmetry order: an integer >= 1 (1: none)."""
    problem = integer_problem(raw, low=1, problem="must be a positive integer, got {value!r}")
    if problem is not None:
        chk.fail(problem, obj=name, field="symmetry")
    return raw


def _polygon(chk: _Checker, raw: Any, name: str) -> np.ndarray:
    if not isinstance(raw, list):
        chk.fail("polygon must be a list of [x, y] vertices", obj=name, field="polygon")
    verts = np.array([chk.vector(v, 2, name, "polygon") for v in raw], dtype=float)
    if len(verts) >= 2 and np.linalg.norm(verts[0] - verts[-1]) <= CLOSING_VERTEX_TOL:
        verts = verts[:-1]
    if len(verts) < 3:
        chk.fail(f"needs at least 3 distinct vertices, got {len(verts)}", obj=name,
                 field="polygon")
    if not is_simple_polygon(verts):
        chk.fail("polygon is self-intersecting or degenerate", obj=name, field="polygon")
    if signed_area(verts) < 0.0:
        verts = verts[::-1].copy()
    return verts


def load_case(path: str | Path) -> Case:
    """Load a case from ``.yaml``/``.yml`` (``remp-case/1``) or ``.txt`` (the paper's format)."""
    path = Path(path)
    if path.suffix == ".txt":
        return import_paper_case(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CaseFormatError(f"cannot read file ({exc.strerror})", source=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise CaseFormatError(f"not UTF-8 text (byte {exc.start})", source=str(path)) from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise CaseFormatError(f"not valid YAML{where}", source=str(path)) from exc
    return case_from_dict(data, source=str(path))


def builtin_case_names() -> list[str]:
    """Names of the cases shipped inside the package (``planning/data/cases``)."""
    root = resources.files("planning") / "data" / "cases"
    if not root.is_dir():
        return []
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def resolve_case(spec: str) -> Case:
    """Load a case from a path, or by name from the packaged cases (e.g. ``demo``)."""
    path = Path(spec)
    if path.exists() or path.suffix in (".yaml", ".yml", ".txt"):
        return load_case(path)
    root = resources.files("planning") / "data" / "cases"
    packaged = root / f"{spec}.yaml"
    if packaged.is_file():
        data = yaml.safe_load(packaged.read_text())
        return case_from_dict(data, source=f"<packaged case {spec}>")
    raise CaseFormatError(
        f"no such file, and no packaged case of that name (packaged: "
        f"{', '.join(builtin_case_names())})", source=spec)


def case_to_dict(case: Case) -> dict:
    """The ``remp-case/1`` mapping of ``case`` (floats kept at full precision)."""
    objects = []
    for obj, s, g in zip(case.objects, case.start, case.goal):
        entry: dict[str, Any] = {
            "name": obj.name,
            "primitives": list(obj.primitives),
            "polygon": [[float(x), float(y)] for x, y in obj.polygon],
            "height": float(obj.height),
            "symmetry": int(obj.symmetry),
        }
        if obj.color is not None:
            entry["color"] = [float(c) for c in obj.color]
        if obj.model is not None:
            entry["model"] = obj.model.to_dict()
        if obj.mass is not None:
            entry["mass"] = float(obj.mass)
        entry["start"] = [float(v) for v in s]
        entry["goal"] = [float(v) for v in g]
        objects.append(entry)
    ws = case.workspace
    out = {
        "format": FORMAT,
        "name": case.name,
        "frame": case.frame,
        "workspace": {"x": [ws.x_min, ws.x_max], "y": [ws.y_min, ws.y_max]},
        "tolerance": {"position": case.tolerance.position,
                      "angle_deg": case.tolerance.angle_deg},
        "objects": objects,
    }
    if case.meta:
        out["meta"] = case.meta
    return out


class _FlowListDumper(yaml.SafeDumper):
    """Writes short numeric lists (vertices, poses) on one line."""


def _represent_list(dumper, data):
    flow = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)


def dump_case(case: Case) -> str:
    """``remp-case/1`` YAML text of ``case``."""
    return yaml.dump(case_to_dict(case), Dumper=_FlowListDumper, sort_keys=False,
                     default_flow_style=False, width=100)


def save_case(case: Case, path: str | Path) -> Path:
    """Write ``case`` as ``remp-case/1`` YAML to ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dump_case(case))
    return path


PAPER_KEYS = ("obj_poses", "obj_goal_poses", "obj_polys", "action_types")


def parse_paper_text(text: str, source: str) -> dict[str, Any]:
    """Parse the four ``name = <Python literal>`` lines with ``ast.literal_eval``."""
    fields: dict[str, Any] = {}
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        key, sep, literal = line.partition("=")
        key = key.strip()
        if not sep or key not in PAPER_KEYS:
            raise CaseFormatError(f"line {lineno}: expected one of {', '.join(PAPER_KEYS)} = ...",
                                  source=source, field=key or None)
        try:
            fields[key] = ast.literal_eval(literal.strip())
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError) as exc:
            raise CaseFormatError(f"line {lineno}: not a Python literal ({exc.__class__.__name__})",
                                  source=source, field=key) from exc
    for key in PAPER_KEYS:
        if key not in fields:
            raise CaseFormatError("missing required field", source=source, field=key)
    counts = {k: len(fields[k]) if isinstance(fields[k], (list, tuple)) else -1 for k in PAPER_KEYS}
    if len(set(counts.values())) != 1:
        raise CaseFormatError(f"per-object lists differ in length: {counts}", source=source,
                              field="obj_polys")
    return fields


def paper_case_to_dict(fields: dict[str, Any], name: str, source: str) -> dict[str, Any]:
    """Convert parsed paper fields to a ``remp-case/1`` mapping (objects ``o0``, ``o1``, ...)."""
    objects = []
    for k, (start, goal, poly, kind) in enumerate(zip(fields["obj_poses"], fields["obj_goal_poses"],
                                                      fields["obj_polys"], fields["action_types"])):
        if isinstance(kind, bool) or kind not in (0, 1):
            raise CaseFormatError(f"action type must be 0 or 1, got {kind!r}", source=source,
                                  obj=f"o{k}", field="action_types")
        for key, value in (("obj_poses", start), ("obj_goal_poses", goal), ("obj_polys", poly)):
            if not isinstance(value, (list, tuple)) or (
                    key == "obj_polys" and not all(isinstance(v, (list, tuple)) for v in value)):
                raise CaseFormatError(f"expected a list, got {value!r}", source=source,
                                      obj=f"o{k}", field=key)
        objects.append({
            "name": f"o{k}",
            "primitives": [PICK_PLACE] if kind == 0 else [PUSH],
            "polygon": [list(v) for v in poly],
            "start": list(start),
            "goal": list(goal),
        })
    x0, x1, y0, y1 = PAPER_WORKSPACE
    return {
        "format": FORMAT,
        "name": name,
        "workspace": {"x": [x0, x1], "y": [y0, y1]},
        "objects": objects,
        "meta": {"source": Path(source).name, "imported_from": "remp-paper-txt"},
    }


def import_paper_case(path: str | Path) -> Case:
    """Read one of the paper's ``.txt`` cases; the case is named after the file stem."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CaseFormatError(f"cannot read file ({exc.strerror})", source=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise CaseFormatError(f"not UTF-8 text (byte {exc.start})", source=str(path)) from exc
    fields = parse_paper_text(text, str(path))
    data = paper_case_to_dict(fields, NAME_RE.sub("_", path.stem) if not NAME_RE.match(path.stem)
                              else path.stem, str(path))
    return case_from_dict(data, source=str(path))
