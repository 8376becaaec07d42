"""Fuzzed inputs (issue 14, part 4): every file a user hands the CLI, mutated.

Each test starts from real, valid content (the packaged ``demo`` case, a paper ``.txt``
case, the default configuration, a plan written by ``remp-app plan``, the recorded frames
under ``tests/data``, a calibration file) and applies one seeded, derandomized mutation:
a key dropped, a value replaced by a wrong type / NaN / inf / a negative or huge number /
an empty list / nested junk, an unknown key added, a list made longer or shorter, the
text truncated, bytes corrupted. The contract checked (``README.md``, "Errors are one
line naming the file, object and field"):

- a mutation that certainly breaks a loading rule (``Mutation.must_fail``) is refused
  with exit code 2 and exactly one stderr line ``remp-app: error: ...`` that names the
  file and, where the mutation targets a field, that field;
- any other mutation either leaves the file valid (the command then succeeds normally) or
  is refused in the same one-line form;
- never a traceback (an uncaught exception fails the test), and no output written by a
  refused command (``cases import --out``, ``plan --json``, ``perceive --json``,
  ``cases from-frames --out``).

Where the CLI call is slow (perception: about 0.4 s per accepted frame) most examples call
the loader the CLI uses (``load_frame``, ``load_image_pair``, ``load_mount``,
``load_config``) and a smaller set goes through ``app.cli.main``; each test's docstring
says which.
"""
from __future__ import annotations

import copy
import json
import math
import os
import re
import tempfile
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from app.cli import main
from app.config import AppConfig, load_config, section_keys
from calibration.procedure import CALIBRATION_FORMAT, load_mount
from perception.config import PerceptionConfig
from perception.dataset_frames import load_image_pair
from perception.errors import FrameFormatError
from perception.frame_io import load_frame, load_ground_truth
from perception.pipeline import perceive
from planning.case_io import load_case
from planning.errors import BadInputError

REPO = Path(__file__).resolve().parents[1]
DEMO_CASE = REPO / "planning" / "data" / "cases" / "demo.yaml"
FRAME_DIR = REPO / "tests" / "data" / "frames" / "border"
PAIR_DIR = REPO / "tests" / "data" / "frame_pairs" / "rearrange"
PAPER_DIR = REPO.parent / "shared" / "cases" / "paper"
PAPER_SAMPLE = PAPER_DIR / "case_4_1.txt"

ANY = "*"


def fuzz(n: int):
    """Hypothesis settings of these tests: ``n`` seeded examples, no deadline, no database."""
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow, HealthCheck.filter_too_much])


# --------------------------------------------------------------------------- mutations
def _matches(pattern: tuple, path: tuple) -> bool:
    """True when ``path`` (keys and indices) fits ``pattern`` (``ANY`` fits one step)."""
    return len(pattern) == len(path) and all(p == ANY or p == q for p, q in zip(pattern, path))


def _under(pattern: tuple, path: tuple) -> bool:
    """True when ``path`` lies at or below a node that fits ``pattern``."""
    return len(path) >= len(pattern) and _matches(pattern, path[:len(pattern)])


@dataclass(frozen=True)
class Schema:
    """What the loader of one file format promises to reject (paths are patterns).

    Attributes:
        required: keys whose absence is an error.
        nullable: values that may be ``null`` (meaning the default).
        closed: mappings that reject unknown keys.
        fixed_length: lists of a fixed length (poses, vectors, matrix rows).
        free: subtrees no loading rule covers (``meta``, a plan's ``params``): changes
            there may pass.
    """

    required: tuple = ()
    nullable: tuple = ()
    closed: tuple = ()
    fixed_length: tuple = ()
    free: tuple = ()

    def hit(self, patterns: tuple, path: tuple) -> bool:
        return any(_matches(p, path) for p in patterns)

    def is_free(self, path: tuple) -> bool:
        return any(_under(p, path) for p in self.free)


@dataclass(frozen=True)
class Mutation:
    """One change to a valid document or its bytes.

    Attributes:
        kind: ``replace``, ``delete``, ``add_key``, ``append`` (structural) or
            ``truncate``, ``corrupt`` (on the serialised bytes).
        path: where in the document (structural kinds).
        must_fail: the change breaks a loading rule for certain.
        field: a name the error line must contain when ``must_fail`` (``None``: only the
            file is asserted).
        value: the new value, the key added, the cut position or ``((pos, byte), ...)``.
    """

    kind: str
    path: tuple = ()
    must_fail: bool = False
    field: str | None = None
    value: Any = None


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, (list, tuple)):
        return "list"
    return "dict"


def _finite(value: Any) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond float range
        return False


def _walk(doc: Any, path: tuple = ()):
    """Every node of ``doc`` as ``(path, value)``, the root first."""
    yield path, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _walk(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _walk(v, path + (i,))


def _last_key(path: tuple) -> str | None:
    keys = [p for p in path if isinstance(p, str)]
    return keys[-1] if keys else None


#: Replacement values: wrong types, non-finite, negative, zero, huge, empty, nested junk.
JUNK = st.one_of(
    st.none(), st.booleans(), st.text(max_size=6),
    st.sampled_from([math.nan, math.inf, -math.inf, 10 ** 400, -(10 ** 400), 1e308, -1e308,
                     0, -1, -0.5, 1e-300]),
    st.integers(-10 ** 6, 10 ** 6), st.floats(-1e6, 1e6, allow_nan=False),
    st.sampled_from([[], {}, [[{"x": [None, "y"]}]], {"a": {"b": [1, [2, [3]]]}}, [1, "2", None]]),
)
UNKNOWN_KEYS = st.sampled_from(["zz_unknown", "Extra", "format2", "objectz"])


def structural(doc: Any, schema: Schema) -> st.SearchStrategy[Mutation]:
    """Mutations of one node of ``doc``: a node pattern is drawn uniformly (so a case's
    hundreds of polygon numbers do not crowd out its top-level keys), then a node of it,
    then an operation."""
    groups: dict[tuple, list] = {}
    for path, value in _walk(doc):
        pattern = tuple(ANY if isinstance(p, int) else p for p in path)
        groups.setdefault(pattern, []).append((path, value))
    patterns = sorted(groups, key=repr)

    @st.composite
    def build(draw):
        nodes = groups[draw(st.sampled_from(patterns))]
        path, value = draw(st.sampled_from(nodes))
        ops = ["replace"] + (["delete"] if path else []) + \
            (["add_key"] if isinstance(value, dict) else []) + \
            (["append"] if isinstance(value, list) else [])
        op = draw(st.sampled_from(ops))
        free = schema.is_free(path)
        if op == "replace":
            junk = draw(JUNK)
            fails = not free and value is not None and not (
                junk is None and schema.hit(schema.nullable, path)) and (
                _kind(junk) != _kind(value) or (_kind(junk) == "number" and not _finite(junk)))
            return Mutation("replace", path, fails, _last_key(path), junk)
        if op == "delete":
            parent_fixed = isinstance(path[-1], int) and schema.hit(schema.fixed_length, path[:-1])
            fails = not free and (schema.hit(schema.required, path) or parent_fixed)
            return Mutation("delete", path, fails, _last_key(path))
        if op == "add_key":
            key = draw(UNKNOWN_KEYS)
            fails = not free and schema.hit(schema.closed, path)
            return Mutation("add_key", path, fails, key, key)
        fails = not free and schema.hit(schema.fixed_length, path)
        extra = copy.deepcopy(value[-1]) if value else 0
        return Mutation("append", path, fails, _last_key(path), extra)

    return build()


def byte_level(size: int) -> st.SearchStrategy[Mutation]:
    """Truncation at any position, or up to four bytes overwritten (may pass)."""
    truncate = st.integers(0, size - 1).map(lambda n: Mutation("truncate", value=n))
    corrupt = st.lists(st.tuples(st.integers(0, size - 1), st.integers(0, 255)),
                       min_size=1, max_size=4).map(lambda c: Mutation("corrupt", value=tuple(c)))
    return st.one_of(truncate, corrupt)


def mutated(doc: Any, m: Mutation) -> Any:
    """A deep copy of ``doc`` with the structural mutation ``m`` applied."""
    out = copy.deepcopy(doc)
    if not m.path and m.kind == "replace":
        return copy.deepcopy(m.value)
    parent = out
    for p in m.path[:-1]:
        parent = parent[p]
    target = parent[m.path[-1]] if m.path else out
    if m.kind == "replace":
        parent[m.path[-1]] = copy.deepcopy(m.value)
    elif m.kind == "delete":
        del parent[m.path[-1]]
    elif m.kind == "add_key":
        target[m.value] = [1, {"junk": None}]
    elif m.kind == "append":
        target.append(m.value)
    return out


def mutated_bytes(doc: Any, dump: Callable[[Any], str], m: Mutation) -> bytes:
    """The bytes of the file after ``m``: structural kinds are serialised with ``dump``."""
    if m.kind == "truncate":
        return dump(doc).encode()[:m.value]
    if m.kind == "corrupt":
        data = bytearray(dump(doc).encode())
        for pos, byte in m.value:
            data[pos] = byte
        return bytes(data)
    return dump(mutated(doc, m)).encode()


def yaml_dump(doc: Any) -> str:
    return yaml.safe_dump(doc, sort_keys=False)


def json_dump(doc: Any) -> str:
    return json.dumps(doc, indent=1)


def file_mutations(doc: Any, schema: Schema, dump: Callable[[Any], str]):
    """Structural mutations (three in four) and byte-level ones of ``dump(doc)``."""
    return st.one_of(structural(doc, schema), structural(doc, schema), structural(doc, schema),
                     byte_level(len(dump(doc).encode())))


# --------------------------------------------------------------------------- assertions
def assert_contract(rc: int, err: str, m: Mutation, named: Path, outputs: tuple = (),
                    ok_codes: tuple = (0,), also_named: tuple = ()) -> None:
    """The CLI's answer to a mutated file: a one-line refusal (exit 2) naming ``named``
    (its name, or one of ``also_named``) and ``m.field`` when ``m.must_fail``; otherwise
    one of ``ok_codes``. A refusal leaves none of ``outputs``."""
    lines = err.strip().splitlines()
    if m.must_fail:
        assert rc == 2, f"{m} was accepted (exit {rc}); stderr: {err!r}"
    if rc == 2:
        assert len(lines) == 1, f"{m}: expected one stderr line, got {lines!r}"
        line = lines[0]
        assert line.startswith("remp-app: error: "), line
        assert any(n in line for n in (named.name, *also_named)), f"{m}: file not named: {line}"
        if m.must_fail and m.field is not None:
            assert m.field in line, f"{m}: field {m.field!r} not named: {line}"
        for out in outputs:
            assert not Path(out).exists() or (Path(out).is_dir() and not any(Path(out).iterdir())), \
                f"{m}: refused but wrote {out}"
    else:
        assert rc in ok_codes, f"{m}: exit {rc}; stderr: {err!r}"


def assert_loader_contract(exc: BadInputError | None, m: Mutation, named: Path) -> None:
    """The loader's answer: ``None`` (accepted) only when ``m`` may pass; a refusal's
    one line names the file and, for ``must_fail``, the field."""
    if exc is None:
        assert not m.must_fail, f"{m} was accepted"
        return
    line = exc.one_line()
    assert "\n" not in line
    assert named.name in line, f"{m}: file not named: {line}"
    if m.must_fail and m.field is not None:
        assert m.field in line, f"{m}: field {m.field!r} not named: {line}"


# --------------------------------------------------------------------------- 1. case YAML
CASE_DOC = yaml.safe_load(DEMO_CASE.read_text())
CASE_SCHEMA = Schema(
    required=(("format",), ("name",), ("workspace",), ("objects",), ("workspace", "x"),
              ("workspace", "y")) + tuple(("objects", ANY, k) for k in
                                           ("name", "primitives", "polygon", "start", "goal")),
    nullable=(("tolerance",), ("meta",), ("objects", ANY, "color"), ("objects", ANY, "model")),
    closed=((), ("workspace",), ("tolerance",), ("objects", ANY)),
    fixed_length=(("workspace", "x"), ("workspace", "y"), ("objects", ANY, "start"),
                  ("objects", ANY, "goal"), ("objects", ANY, "color"),
                  ("objects", ANY, "polygon", ANY)),
    free=(("meta", ANY),),
)


def run_cli_on_mutated(capsys, doc, dump, m, filename: str, argv) -> tuple[int, str, str, Path]:
    """Write ``doc`` mutated by ``m`` (serialised by ``dump``) to ``filename`` in a
    temporary directory and run the CLI on ``argv(path)``; returns the exit code, stdout,
    stderr and the path (which names the file in the messages)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / filename
        path.write_bytes(mutated_bytes(doc, dump, m))
        capsys.readouterr()
        rc = main(argv(path))
        out, err = capsys.readouterr()
    return rc, out, err, path


@fuzz(400)
@given(m=file_mutations(CASE_DOC, CASE_SCHEMA, yaml_dump))
@example(m=Mutation("replace", ("objects", 0, "start", 0), False, "start", 10 ** 400))
@example(m=Mutation("corrupt", value=((5, 0xFF),)))
def test_case_yaml(m, capsys):
    """``remp-app cases validate FILE`` on a mutated ``demo.yaml`` (CLI for every example)."""
    rc, out, err, path = run_cli_on_mutated(capsys, CASE_DOC, yaml_dump, m, "fuzzed.yaml",
                                            lambda p: ["cases", "validate", str(p)])
    assert_contract(rc, err, m, path)
    if rc == 0:
        assert f"{path}: ok (" in out


# --------------------------------------------------------------------------- 2. paper .txt
PAPER_KEYS = ("obj_poses", "obj_goal_poses", "obj_polys", "action_types")
#: The paper's field names and the remp-case/1 fields their values become in errors.
PAPER_FIELD_ALIASES = {"obj_poses": "start", "obj_goal_poses": "goal", "obj_polys": "polygon",
                       "action_types": "action_types"}


def _paper_doc() -> dict | None:
    import ast
    if not PAPER_SAMPLE.is_file():
        return None
    doc = {}
    for line in PAPER_SAMPLE.read_text().splitlines():
        key, _, literal = line.partition("=")
        doc[key.strip()] = json.loads(json.dumps(ast.literal_eval(literal.strip())))
    return doc


def paper_dump(doc: Any) -> str:
    """The paper's four ``name = <Python literal>`` lines (a non-mapping: one literal)."""
    if not isinstance(doc, dict):
        return repr(doc) + "\n"
    return "".join(f"{k} = {v!r}\n" for k, v in doc.items())


PAPER_DOC = _paper_doc()
PAPER_SCHEMA = Schema(
    required=tuple((k,) for k in PAPER_KEYS),
    closed=((),),
    fixed_length=tuple((k,) for k in PAPER_KEYS) + (("obj_poses", ANY), ("obj_goal_poses", ANY),
                                                  ("obj_polys", ANY, ANY)),
)


@pytest.mark.skipif(PAPER_DOC is None,
                    reason="the paper's cases (../shared/cases/paper) are not present")
@fuzz(300)
@given(m=file_mutations(PAPER_DOC or {}, PAPER_SCHEMA, paper_dump))
@example(m=Mutation("replace", ("obj_polys", 0), True, "obj_polys", 7))
@example(m=Mutation("replace", ("obj_poses", 1), True, "obj_poses", 3))
@example(m=Mutation("replace", ("action_types",), True, "action_types", {"a": [1]}))
@example(m=Mutation("corrupt", value=((3, 0xC3),)))
def test_paper_txt_import(m, capsys):
    """``remp-app cases import SRC.txt --out DIR`` on a mutated ``case_4_1.txt`` (CLI for
    every example). The error may name the remp-case/1 field a paper field becomes
    (``obj_poses`` -> ``start``); a refusal writes nothing under ``DIR``."""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "case_4_1.txt"
        out_dir = Path(tmp) / "out"
        src.write_bytes(mutated_bytes(PAPER_DOC, paper_dump, m))
        capsys.readouterr()
        rc = main(["cases", "import", str(src), "--out", str(out_dir)])
        out, err = capsys.readouterr()
        if rc == 2 and m.must_fail and m.field in PAPER_FIELD_ALIASES:
            line = err.strip()
            assert m.field in line or PAPER_FIELD_ALIASES[m.field] in line, line
            m = Mutation(m.kind, m.path, True, None, m.value)
        assert_contract(rc, err, m, src, outputs=(out_dir,))
        if rc == 0:
            assert (out_dir / "case_4_1.yaml").is_file()


# --------------------------------------------------------------------------- 3. configuration
def _plain(value: Any) -> Any:
    """``value`` with tuples as lists (what YAML writes and reads)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


# every key of every section (a field copied from another section, robot_time.tool, is
# not a key of its own)
CONFIG_DOC = {name: {k: v for k, v in section.items()
                     if k in section_keys(getattr(AppConfig(), name))}
              for name, section in _plain(asdict(AppConfig())).items()}
CONFIG_DOC["cell"]["home"] = [0.03, -0.5, 0.45]
_OPTIONAL = tuple((s, k) for s, sec in CONFIG_DOC.items() for k, v in sec.items() if v is None)
CONFIG_SCHEMA = Schema(
    nullable=((),) + tuple((s,) for s in CONFIG_DOC) + _OPTIONAL + (("cell", "home"),),
    closed=((),) + tuple((s,) for s in CONFIG_DOC),
    fixed_length=(("cell", "workspace"), ("cell", "home"), ("perception", "default_workspace"),
                  ("safety", "box")),
)


@pytest.fixture(scope="module")
def demo_plan(tmp_path_factory) -> Path:
    """A valid ``remp-plan/1`` of the packaged demo case, written once by ``remp-app plan``."""
    path = tmp_path_factory.mktemp("plan") / "demo_plan.json"
    assert main(["plan", "demo", "--json", str(path)]) == 0
    return path


def check_yaml_loader(load, doc, m, filename: str) -> None:
    """Write ``doc`` mutated by ``m`` as YAML to ``filename`` in a temporary directory, call
    ``load(path)`` and hold the result to :func:`assert_loader_contract`."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / filename
        path.write_bytes(mutated_bytes(doc, yaml_dump, m))
        try:
            load(path)
        except BadInputError as exc:
            assert_loader_contract(exc, m, path)
        else:
            assert_loader_contract(None, m, path)


@fuzz(250)
@given(m=file_mutations(CONFIG_DOC, CONFIG_SCHEMA, yaml_dump))
@example(m=Mutation("replace", ("planning", "margin"), False, "margin", 10 ** 400))
@example(m=Mutation("add_key", ("planning",), True, "1", 1))
def test_config_loader(m):
    """``load_config`` (what every ``--config`` goes through) on a mutated complete
    configuration: sections planning, robot_time, perception, cell, safety, recovery, ur5e,
    case_building (loader only; the CLI is exercised by the next test)."""
    check_yaml_loader(load_config, CONFIG_DOC, m, "fuzzed_config.yaml")


@fuzz(150)
@given(m=file_mutations(CONFIG_DOC, CONFIG_SCHEMA, yaml_dump))
def test_config_cli_validate(m, demo_plan, capsys):
    """``remp-app validate demo PLAN --config FILE`` (CLI): the configuration's cell and
    robot-time model decide reach, so a value that loads may still refuse the case; that
    refusal may name the case instead of the configuration."""
    rc, _, err, path = run_cli_on_mutated(
        capsys, CONFIG_DOC, yaml_dump, m, "fuzzed_config.yaml",
        lambda p: ["validate", "demo", str(demo_plan), "--config", str(p)])
    assert_contract(rc, err, m, path, ok_codes=(0,),
                    also_named=() if m.must_fail else ("demo",))


@fuzz(25)
@given(m=structural(CONFIG_DOC, CONFIG_SCHEMA).filter(lambda m: m.must_fail))
def test_config_cli_plan_writes_nothing(m, capsys):
    """``remp-app plan demo --config FILE --json OUT`` (CLI) with certainly broken
    configurations: refused before planning, ``OUT`` never written."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzzed_config.yaml"
        out_json = Path(tmp) / "plan.json"
        path.write_bytes(mutated_bytes(CONFIG_DOC, yaml_dump, m))
        capsys.readouterr()
        rc = main(["plan", "demo", "--config", str(path), "--json", str(out_json)])
        assert_contract(rc, capsys.readouterr().err, m, path, outputs=(out_json,))


# --------------------------------------------------------------------------- 4. plan JSON
def _plan_doc(path: Path) -> dict:
    return json.loads(path.read_text())


PLAN_SCHEMA = Schema(
    required=(("format",), ("actions",), ("actions", ANY, "type"), ("actions", ANY, "object"),
              ("actions", ANY, "path"), ("actions", ANY, "from"), ("actions", ANY, "to")),
    fixed_length=(("actions", ANY, "from"), ("actions", ANY, "to"), ("actions", ANY, "path", ANY)),
    free=(("params",), ("extra",), ("totals",), ("case",), ("planner",), ("solved",),
          ("plan_time_s",), ("max_step_time_s",), ("actions", ANY, "robot_time_s")),
)


def plan_mutations():
    """Mutations of the demo plan; its document is read lazily (the plan is made by the
    ``demo_plan`` fixture), so the strategy is deferred."""
    return st.deferred(lambda: file_mutations(_PLAN_CACHE["doc"], PLAN_SCHEMA, json_dump))


_PLAN_CACHE: dict = {}


@pytest.fixture(scope="module")
def plan_doc(demo_plan) -> dict:
    _PLAN_CACHE["doc"] = _plan_doc(demo_plan)
    return _PLAN_CACHE["doc"]


@fuzz(200)
@given(data=st.data())
def test_plan_json_validate(data, plan_doc, capsys):
    """``remp-app validate demo PLAN.json`` (CLI) on a mutated plan written by
    ``remp-app plan demo``. A plan that parses but replays wrongly is exit 1 (invalid
    plan), not a malformed file; a malformed one is exit 2 naming the file and field."""
    m = data.draw(file_mutations(plan_doc, PLAN_SCHEMA, json_dump), label="mutation")
    rc, _, err, path = run_cli_on_mutated(capsys, plan_doc, json_dump, m, "fuzzed_plan.json",
                                          lambda p: ["validate", "demo", str(p)])
    if rc == 1:
        assert all(line.startswith(str(path)) for line in err.strip().splitlines()), err
    assert_contract(rc, err, m, path, ok_codes=(0, 1))


def test_plan_json_non_numeric_cost_is_refused(plan_doc, tmp_path, capsys):
    """Regression: a declared ``cost`` that is not a finite number was a ``ValueError`` /
    ``TypeError`` traceback in the validator; now exit 2 naming the file and field."""
    for bad in ("abc", None, [], float("nan")):
        doc = copy.deepcopy(plan_doc)
        doc["actions"][0]["cost"] = bad
        path = tmp_path / "bad_cost.json"
        path.write_text(json.dumps(doc))
        assert main(["validate", "demo", str(path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "bad_cost.json" in err[0] and "actions[0].cost" in err[0]


# --------------------------------------------------------------------------- 5-7. frames
FRAME_DOC = json.loads((FRAME_DIR / "frame.json").read_text())
FRAME_SCHEMA = Schema(
    required=(("format",), ("intrinsics",), ("depth_scale",))
    + tuple(("intrinsics", k) for k in ("width", "height", "fx", "fy", "cx", "cy"))
    + (("ground_truth", "objects"), ("ground_truth", "objects", ANY, "name")),
    nullable=(("T_base_camera",), ("ground_truth",), ("ground_truth", "case")),
    fixed_length=(("T_base_camera",), ("T_base_camera", ANY),
                  ("ground_truth", "objects", ANY, "pose")),
)


def frame_copy(directory: Path, sidecar: bytes | None = None) -> Path:
    """A frame directory under ``directory`` linking the recorded frame's PNGs and case,
    with ``sidecar`` (bytes) as its frame.json, or the original one."""
    frame = directory / "frame"
    frame.mkdir()
    for name in ("color.png", "depth.png", "case.yaml"):
        os.symlink(FRAME_DIR / name, frame / name)
    (frame / "frame.json").write_bytes(sidecar if sidecar is not None
                                       else (FRAME_DIR / "frame.json").read_bytes())
    return frame


@fuzz(250)
@given(m=file_mutations(FRAME_DOC, FRAME_SCHEMA, json_dump))
@example(m=Mutation("replace", ("intrinsics", "fx"), False, "fx", 10 ** 400))
@example(m=Mutation("corrupt", value=((0, 0xFF),)))
def test_frame_json_loader(m):
    """``load_frame`` and ``load_ground_truth`` (what ``perceive`` and ``cases from-frames``
    read a frame with) on a mutated ``frame.json`` (loader only; the next test runs the
    CLI)."""
    with tempfile.TemporaryDirectory() as tmp:
        frame = frame_copy(Path(tmp), mutated_bytes(FRAME_DOC, json_dump, m))
        try:
            load_frame(frame)
            load_ground_truth(frame)
        except FrameFormatError as exc:
            assert_loader_contract(exc, m, frame / "frame.json")
        else:
            assert_loader_contract(None, m, frame / "frame.json")


@fuzz(25)
@given(m=file_mutations(FRAME_DOC, FRAME_SCHEMA, json_dump))
@example(m=Mutation("replace", ("T_base_camera", 0, 1), True, "T_base_camera", False))
def test_frame_json_perceive_cli(m, capsys):
    """``remp-app perceive FRAME_DIR --json OUT`` (CLI) on a mutated ``frame.json``: a frame
    that loads runs the pipeline (exit 0, or 1 when perception fails on it)."""
    with tempfile.TemporaryDirectory() as tmp:
        frame = frame_copy(Path(tmp), mutated_bytes(FRAME_DOC, json_dump, m))
        out_json = Path(tmp) / "scene.json"
        capsys.readouterr()
        rc = main(["perceive", str(frame), "--json", str(out_json)])
        assert_contract(rc, capsys.readouterr().err, m, frame / "frame.json",
                        outputs=(out_json,), ok_codes=(0, 1))
        if rc == 0:
            assert out_json.is_file()


def _png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", img)
    assert ok
    return buf.tobytes()


COLOR = cv2.imread(str(FRAME_DIR / "color.png"), cv2.IMREAD_UNCHANGED)
DEPTH = cv2.imread(str(FRAME_DIR / "depth.png"), cv2.IMREAD_UNCHANGED)


def png_mutations(name: str) -> st.SearchStrategy[tuple[str, bytes | None, bool]]:
    """``(label, new bytes or None to delete, must_fail)`` for the frame's ``name`` PNG."""
    own = COLOR if name == "color.png" else DEPTH
    data = (FRAME_DIR / name).read_bytes()
    wrong = {
        "half size": cv2.resize(own, (own.shape[1] // 2, own.shape[0] // 2),
                                interpolation=cv2.INTER_NEAREST),
        "transposed": np.ascontiguousarray(np.swapaxes(own, 0, 1)),
        "one row": own[:1],
    }
    if name == "color.png":
        wrong.update({"grey": cv2.cvtColor(own, cv2.COLOR_BGR2GRAY),
                      "BGRA": cv2.cvtColor(own, cv2.COLOR_BGR2BGRA),
                      "16-bit": own.astype(np.uint16) * 256})
    else:
        wrong.update({"8-bit": (own // 256).astype(np.uint8),
                      "3 channels": np.dstack([own] * 3),
                      "all zero": np.zeros_like(own)})
    fixed = st.sampled_from(sorted(wrong)).map(lambda k: (k, _png(wrong[k]), True))
    junk = st.one_of(st.just(("missing", None, True)), st.just(("empty", b"", True)),
                     st.binary(max_size=64).map(lambda b: ("not a PNG", b"junk" + b, True)),
                     st.integers(8, len(data) - 1).map(lambda n: ("truncated", data[:n], True)))
    corrupt = st.lists(st.tuples(st.integers(0, len(data) - 1), st.integers(0, 255)),
                       min_size=1, max_size=3).map(
        lambda c: ("corrupt", bytes(_flip(data, c)), False))
    return st.one_of(fixed, junk, corrupt)


def _flip(data: bytes, changes) -> bytearray:
    out = bytearray(data)
    for pos, byte in changes:
        out[pos] = byte
    return out


@pytest.mark.parametrize("name", ["color.png", "depth.png"])
@fuzz(35)
@given(data=st.data())
def test_frame_png_perceive_cli(name, data, capsys):
    """``remp-app perceive FRAME_DIR --json OUT`` (CLI) with the colour or depth PNG
    replaced: wrong size, channels or bit depth, all-zero depth, missing, empty, not a PNG,
    truncated (all refused), or a few bytes overwritten (may pass when only an ancillary
    chunk is hit)."""
    label, new, must_fail = data.draw(png_mutations(name), label="png")
    m = Mutation("replace", (name,), must_fail, None, label)
    with tempfile.TemporaryDirectory() as tmp:
        frame = frame_copy(Path(tmp))
        (frame / name).unlink()
        if new is not None:
            (frame / name).write_bytes(new)
        out_json = Path(tmp) / "scene.json"
        capsys.readouterr()
        rc = main(["perceive", str(frame), "--json", str(out_json)])
        assert_contract(rc, capsys.readouterr().err, m, frame / name, outputs=(out_json,),
                        ok_codes=(0, 1))


# --------------------------------------------------------------------------- 8. calibration
def _calibration_doc() -> dict:
    """A minimal valid ``remp-calibration/1`` document (the loader reads ``format`` and
    ``T_flange_camera``): the simulator's nominal mount."""
    from planning.arm.mounts import T_flange_camera
    return {"format": CALIBRATION_FORMAT,
            "T_flange_camera": [[float(v) for v in row] for row in T_flange_camera()]}


CALIB_DOC = _calibration_doc()
CALIB_SCHEMA = Schema(required=(("format",), ("T_flange_camera",)),
                      fixed_length=(("T_flange_camera",), ("T_flange_camera", ANY)))


@fuzz(250)
@given(m=file_mutations(CALIB_DOC, CALIB_SCHEMA, yaml_dump))
@example(m=Mutation("replace", ("T_flange_camera", 3, 3), True, "T_flange_camera", "1"))
@example(m=Mutation("replace", ("T_flange_camera", 3, 3), True, "T_flange_camera", True))
def test_calibration_loader(m):
    """``calibration.procedure.load_mount`` (what ``--robot ur5e`` reads
    ``ur5e.calibration`` with) on a mutated calibration file (loader only)."""
    check_yaml_loader(load_mount, CALIB_DOC, m, "fuzzed_calibration.yaml")


@fuzz(60)
@given(m=file_mutations(CALIB_DOC, CALIB_SCHEMA, yaml_dump))
def test_calibration_cli_validate(m, demo_plan, capsys):
    """``remp-app validate demo PLAN --robot ur5e --config CFG`` (CLI; no socket is opened:
    the mount only decides the observe pose) with ``ur5e.calibration`` a mutated file. A
    mount that loads may make the observe pose unreachable: that refusal names the case."""
    with tempfile.TemporaryDirectory() as tmp:
        calib = Path(tmp) / "fuzzed_calibration.yaml"
        calib.write_bytes(mutated_bytes(CALIB_DOC, yaml_dump, m))
        cfg = Path(tmp) / "cell.yaml"
        cfg.write_text(yaml_dump({"ur5e": {"calibration": str(calib)}}))
        capsys.readouterr()
        rc = main(["validate", "demo", str(demo_plan), "--robot", "ur5e", "--config", str(cfg)])
        assert_contract(rc, capsys.readouterr().err, m, calib,
                        also_named=() if m.must_fail else ("demo",))


# --------------------------------------------------------------------------- 9. frame pairs
PAIR_DOCS = {side: json.loads((PAIR_DIR / side / "frame.json").read_text())
             for side in ("start", "goal")}


@pytest.mark.parametrize("side", ["start", "goal"])
@fuzz(15)
@given(data=st.data())
def test_from_frames_cli(side, data, capsys):
    """``remp-app cases from-frames START GOAL --out CASE.yaml`` (CLI) with the start's or
    the goal's ``frame.json`` broken for certain (a frame that loads costs about a second
    of case building, so only refusals are drawn; ``ground_truth`` is not read by this
    command): exit 2, ``CASE.yaml`` never written."""
    doc = PAIR_DOCS[side]
    m = data.draw(structural(doc, FRAME_SCHEMA).filter(
        lambda m: m.must_fail and not _under(("ground_truth",), m.path)), label="mutation")
    with tempfile.TemporaryDirectory() as tmp:
        frames = {}
        for s in ("start", "goal"):
            d = Path(tmp) / s
            d.mkdir()
            for name in ("color.png", "depth.png"):
                os.symlink(PAIR_DIR / s / name, d / name)
            (d / "frame.json").write_bytes(
                mutated_bytes(doc, json_dump, m) if s == side
                else (PAIR_DIR / s / "frame.json").read_bytes())
            frames[s] = d
        out = Path(tmp) / "built.yaml"
        capsys.readouterr()
        rc = main(["cases", "from-frames", str(frames["start"]), str(frames["goal"]),
                   "--out", str(out)])
        assert_contract(rc, capsys.readouterr().err, m, frames[side] / "frame.json",
                        outputs=(out,))


# --------------------------------------------------------------------------- 10. dataset frames
CAMERA_DOC = {"img_width": FRAME_DOC["intrinsics"]["width"],
              "img_height": FRAME_DOC["intrinsics"]["height"],
              "fx": FRAME_DOC["intrinsics"]["fx"], "fy": FRAME_DOC["intrinsics"]["fy"],
              "x_offset": FRAME_DOC["intrinsics"]["cx"], "y_offset": FRAME_DOC["intrinsics"]["cy"],
              "depth_scale": FRAME_DOC["depth_scale"]}
CAMERA_SCHEMA = Schema(required=tuple((k,) for k in CAMERA_DOC if k != "depth_scale"))


def dataset_frame(directory: Path, m: Mutation) -> Path:
    """A dataset frame ``directory/scene`` (``scene-color.png``, ``scene-depth.png``, a
    mutated ``camera_params.json``) made of the recorded frame; returns the prefix."""
    os.symlink(FRAME_DIR / "color.png", directory / "scene-color.png")
    os.symlink(FRAME_DIR / "depth.png", directory / "scene-depth.png")
    (directory / "camera_params.json").write_bytes(mutated_bytes(CAMERA_DOC, json_dump, m))
    return directory / "scene"


@fuzz(200)
@given(m=file_mutations(CAMERA_DOC, CAMERA_SCHEMA, json_dump))
@example(m=Mutation("replace", ("fx",), False, "fx", 10 ** 400))
def test_dataset_camera_params_loader(m):
    """``load_image_pair`` (what ``perceive PREFIX`` reads a dataset frame with) on a
    mutated ``camera_params.json`` (loader only)."""
    with tempfile.TemporaryDirectory() as tmp:
        prefix = dataset_frame(Path(tmp), m)
        try:
            load_image_pair(prefix)
        except FrameFormatError as exc:
            assert_loader_contract(exc, m, prefix.parent / "camera_params.json")
        else:
            assert_loader_contract(None, m, prefix.parent / "camera_params.json")


@fuzz(20)
@given(m=file_mutations(CAMERA_DOC, CAMERA_SCHEMA, json_dump))
def test_dataset_camera_params_perceive_cli(m, capsys):
    """``remp-app perceive PREFIX --json OUT`` (CLI) on a mutated ``camera_params.json``."""
    with tempfile.TemporaryDirectory() as tmp:
        prefix = dataset_frame(Path(tmp), m)
        out_json = Path(tmp) / "scene.json"
        capsys.readouterr()
        rc = main(["perceive", str(prefix), "--json", str(out_json)])
        assert_contract(rc, capsys.readouterr().err, m, prefix.parent / "camera_params.json",
                        outputs=(out_json,), ok_codes=(0, 1))


# --------------------------------------------------------------------------- 11. numeric flags
@fuzz(60)
@given(objects=st.integers(-3, 1), count=st.integers(-2, 1),
       workspace=st.lists(st.sampled_from([-0.36, 0.42, -0.76, -0.24, 0.0, 1e-9, math.nan]),
                          min_size=4, max_size=4))
def test_cases_generate_flags(objects, count, workspace, capsys):
    """``remp-app cases generate --objects N --count K --workspace X0 X1 Y0 Y1 --out DIR``
    (CLI) with non-positive counts and empty, inverted or NaN workspaces: exit 2, one line
    naming the flag, nothing written; otherwise cases are written."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "gen"
        capsys.readouterr()
        rc = main(["cases", "generate", "--objects", str(objects), "--count", str(count),
                   "--workspace", *map(str, workspace), "--out", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        x0, x1, y0, y1 = workspace
        bad_flag = objects < 1 or count < 1 or not (x0 < x1 and y0 < y1)
        if bad_flag:
            assert rc == 2 and len(err) == 1 and err[0].startswith("remp-app: error: "), err
            assert re.search(r"--objects|--count|--workspace", err[0]), err
        if rc == 2:
            assert len(err) == 1 and err[0].startswith("remp-app: error: "), err
            assert not out.exists() or not any(out.iterdir())
        else:
            assert rc == 0 and any(out.glob("*.yaml"))


# ------------------------------------------------------- 3b. perception numbers that load work
_PERCEPTION_NUMBERS = [f.name for f in fields(PerceptionConfig)
                       if f.name not in ("default_workspace", "sam_checkpoint", "sam_model_type")]


@pytest.mark.parametrize("value", [0, -1])
@pytest.mark.parametrize("name", _PERCEPTION_NUMBERS)
def test_a_perception_number_that_loads_lets_the_pipeline_work(tmp_path, name, value):
    """Every ``perception:`` number at 0 and -1 (a value that would divide by zero, loop
    zero times or make no sense) is either refused by the loader, naming the field, or
    leaves the pipeline finding every object of a recorded frame. (``pixel_size: 0`` once
    crashed ``run`` with a ZeroDivisionError and ``plane_iterations: 0`` loaded and then
    failed every observation.)"""
    path = tmp_path / "perception.yaml"
    path.write_text(yaml.safe_dump({"perception": {name: value}}))
    try:
        config = load_config(path)
    except BadInputError as exc:
        line = exc.one_line()
        assert f"perception.{name}" in line and str(path) in line, line
        return
    frame_dir = REPO / "tests" / "data" / "frames" / "touching"
    case = load_case(load_ground_truth(frame_dir).case)
    result = perceive(load_frame(frame_dir), case, config=config.perception, strict=False)
    assert len(result.objects) == case.n, (name, value)


def test_a_bad_perception_number_stops_run_before_anything_moves(tmp_path, capsys):
    path = tmp_path / "cell.yaml"
    path.write_text("perception: {pixel_size: 0}\n")
    assert main(["run", "--robot", "sim", "--config", str(path), "--out",
                 str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "perception.pixel_size" in err and "must be > 0" in err
