"""The layers hold and no import cycle closes between project modules.

Every module's imports are read with ``ast``: module-level ones, those inside functions
and under ``TYPE_CHECKING`` (a cycle hidden in a function is still a cycle), and
``importlib.import_module("...")`` calls with a literal name. The rules (README,
"Architecture"):

- ``planning`` imports nothing from ``perception``, ``robot``, ``calibration`` or ``app``;
- ``perception`` nothing from ``robot``, ``calibration`` or ``app``;
- ``robot`` nothing from ``calibration`` or ``app``;
- ``calibration`` nothing from ``app``;
- the UR driver (``robot.ur`` except the loopback controller and its world, which stand in
  for the arm) nothing from ``robot.sim``;
- no import cycle between project modules;
- no module is only a re-export (a module whose body is imports alone).

The checker runs on a planted tree first, so that a rule that cannot fail would show.
"""
from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("app", "planning", "robot", "perception", "calibration")
#: package -> the packages it must not import
FORBIDDEN = {
    "planning": ("perception", "robot", "calibration", "app"),
    "perception": ("robot", "calibration", "app"),
    "robot": ("calibration", "app"),
    "calibration": ("app",),
}
#: modules of ``robot.ur`` that are not the driver: the simulated controller and its world
UR_STAND_INS = ("robot.ur.loopback", "robot.ur.loopback_world")


@dataclass(frozen=True)
class Import:
    """One import statement: who imports what, and where (file and line)."""

    importer: str
    target: str
    path: str
    line: int

    def where(self) -> str:
        return f"{self.path}:{self.line}"


def project_modules(root: Path, packages=PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file under the ``packages`` of ``root``."""
    modules = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join(parts)] = path
    return modules


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The project module that importing ``name`` loads (the longest known prefix)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _literal_import_module(node: ast.Call) -> str | None:
    func = node.func
    called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    if called == "import_module" and node.args and isinstance(node.args[0], ast.Constant) \
            and isinstance(node.args[0].value, str):
        return node.args[0].value.split(":")[0]
    return None


def imports_of(module: str, path: Path, modules: dict[str, Path], root: Path) -> list[Import]:
    """Every project import of ``module`` (anywhere in its file, ``path`` under ``root``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    found = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.split(".")
                keep = len(parts) - node.level + (1 if is_package else 0)
                base = ".".join(parts[:keep] + ([base] if base else []))
            names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                     for alias in node.names]
        elif isinstance(node, ast.Call):
            literal = _literal_import_module(node)
            names = [literal] if literal else []
        for name in names:
            target = _resolve(name, modules)
            if target is not None and target != module:
                found.append(Import(module, target, str(path.relative_to(root)), node.lineno))
    return found


def layer_violations(imports: list[Import]) -> list[str]:
    """One line per import against the rules of the module docstring."""
    bad = []
    for imp in imports:
        top, target_top = imp.importer.split(".")[0], imp.target.split(".")[0]
        if target_top in FORBIDDEN.get(top, ()):
            bad.append(f"{imp.where()}: {imp.importer} imports {imp.target} "
                       f"({top} must not import {target_top})")
        driver = imp.importer.startswith("robot.ur") and imp.importer not in UR_STAND_INS
        if driver and (imp.target == "robot.sim" or imp.target.startswith("robot.sim.")):
            bad.append(f"{imp.where()}: {imp.importer} imports {imp.target} "
                       "(the UR driver must not import the simulator)")
    return bad


def import_cycles(imports: list[Import]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    graph: dict[str, set[str]] = {}
    for imp in imports:
        graph.setdefault(imp.importer, set()).add(imp.target)
        graph.setdefault(imp.target, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def only_reexports(modules: dict[str, Path]) -> list[str]:
    """Modules whose body (past the docstring) is imports and ``__all__`` alone."""
    out = []
    for name, path in modules.items():
        body = ast.parse(path.read_text()).body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]
        imports = [n for n in body if isinstance(n, (ast.Import, ast.ImportFrom))
                   and not (isinstance(n, ast.ImportFrom) and n.module == "__future__")]
        rest = [n for n in body if not isinstance(n, (ast.Import, ast.ImportFrom))
                and not (isinstance(n, ast.Assign)
                         and [getattr(t, "id", None) for t in n.targets] == ["__all__"])]
        if imports and not rest:
            out.append(name)
    return out


def check_tree(root: Path, packages=PACKAGES) -> tuple[list[str], list[list[str]], list[str]]:
    """``(layer violations, import cycles, re-export-only modules)`` of the tree at ``root``."""
    modules = project_modules(root, packages)
    imports = [imp for name, path in modules.items() for imp in imports_of(name, path, modules, root)]
    return layer_violations(imports), import_cycles(imports), only_reexports(modules)


def _plant(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


PLANTED_OK = {
    "planning/__init__.py": '"""doc"""\n',
    "planning/case.py": "import numpy\nX = 1\n",
    "robot/__init__.py": "",
    "robot/ur/__init__.py": "",
    "robot/ur/driver.py": "from planning.case import X\nY = X\n",
    "robot/sim/__init__.py": "",
    "robot/sim/world.py": "from robot.ur.driver import X\nY = X\n",
    "robot/ur/loopback_world.py": "from robot.sim.world import X\nY = X\n",
    "app/__init__.py": "",
    "app/cli.py": "def main():\n    from robot.ur import driver\n    return driver\n",
    "perception/__init__.py": "",
    "calibration/__init__.py": "",
}


def test_the_checker_passes_a_clean_planted_tree(tmp_path):
    _plant(tmp_path, PLANTED_OK)
    assert check_tree(tmp_path) == ([], [], [])


@pytest.mark.parametrize("rel, text, expected", [
    # a layer broken at module level, inside a function, under TYPE_CHECKING, by a literal
    # import_module and by a relative import
    ("planning/cost.py", "from robot.ur.driver import X\nY = X\n", "planning must not import robot"),
    ("perception/pipe.py", "def f():\n    import app.cli\n", "perception must not import app"),
    ("robot/reach.py", "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
     "    from calibration import board\n", "robot must not import calibration"),
    ("calibration/run.py", "import importlib\nm = importlib.import_module('app.cli')\n",
     "calibration must not import app"),
    ("robot/ur/script.py", "from ..sim.world import X\nY = X\n", "the UR driver must not import"),
])
def test_the_checker_catches_a_planted_bad_import(tmp_path, rel, text, expected):
    _plant(tmp_path, {**PLANTED_OK, rel: text})
    violations, _, _ = check_tree(tmp_path)
    assert len(violations) == 1 and expected in violations[0], violations
    assert rel in violations[0]


def test_the_checker_catches_a_cycle_hidden_in_a_function(tmp_path):
    _plant(tmp_path, {**PLANTED_OK,
                      "planning/a.py": "from planning.b import Y\nX = 1\n",
                      "planning/b.py": "Y = 2\ndef f():\n    from planning.a import X\n"})
    _, cycles, _ = check_tree(tmp_path)
    assert cycles == [["planning.a", "planning.b"]]


def test_the_checker_catches_a_reexport_only_module(tmp_path):
    _plant(tmp_path, {**PLANTED_OK, "planning/shim.py": '"""doc"""\nfrom planning.case import X\n'
                      '__all__ = ["X"]\n'})
    assert check_tree(tmp_path)[2] == ["planning.shim"]


def test_the_project_keeps_its_layers():
    violations, _, _ = check_tree(ROOT)
    assert violations == [], "\n".join(violations)


def test_the_project_has_no_import_cycle():
    _, cycles, _ = check_tree(ROOT)
    assert cycles == [], "\n".join(" <-> ".join(c) for c in cycles)


def test_no_module_is_only_a_reexport():
    _, _, shims = check_tree(ROOT)
    assert shims == []
