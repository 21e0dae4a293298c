"""The package's architecture (docs/design.md §1.2): no import cycles, layers that only import
downwards, and a model subpackage that needs numpy and scipy only (it travels in the FMU)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import fmu_carbody

PACKAGE = Path(fmu_carbody.__file__).resolve().parent

#: Subpackage (or top-level module) → what it may import from the package.
LAYERS = {
    "atomic": set(),
    "model": {"atomic"},
    "track": {"model", "atomic"},
    "analysis": {"model", "track", "atomic"},
    "carbody": {"model", "atomic"},
    "fmu": {"model", "atomic"},
    "control": {"model", "track", "analysis", "fmu", "atomic"},
    "cosim": {"model", "track", "analysis", "fmu", "atomic"},
    "paper": {"model", "track", "analysis", "atomic"},
    "study": {"model", "track", "analysis", "carbody", "fmu", "control", "cosim", "atomic"},
    "system": {"model", "track", "analysis", "fmu", "control", "cosim", "atomic"},
    "cli": {
        "model",
        "track",
        "analysis",
        "carbody",
        "fmu",
        "control",
        "cosim",
        "paper",
        "study",
        "system",
        "atomic",
    },
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _edges(name: str, path: Path) -> set[str]:
    """Package modules ``name`` imports (relative imports, at any depth of the file)."""
    is_package = path.name == "__init__.py"
    package = name.split(".") if name else []
    if not is_package:
        package = package[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            base = package[: len(package) - (node.level - 1)]
            target = [*base, *(node.module.split(".") if node.module else [])]
            if node.module is None:
                for alias in node.names:
                    sub = ".".join([*target, alias.name])
                    found.add(sub if sub in MODULES else ".".join(target))
            else:
                found.add(".".join(target))
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] == "fmu_carbody":
                found.add(".".join(node.module.split(".")[1:]))
    return {f for f in found if f != name}


GRAPH = {name: _edges(name, path) for name, path in MODULES.items()}


def test_every_import_names_an_existing_module():
    for name, targets in GRAPH.items():
        for t in targets:
            assert t in MODULES, f"{name or 'fmu_carbody'} imports missing module {t!r}"


def test_no_import_cycles():
    """Depth-first search over the import graph; a back edge is a cycle."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(GRAPH.get(node, ())):
            if state.get(nxt) == 1:
                cycle = [*stack[stack.index(nxt) :], nxt]
                pytest.fail("import cycle: " + " → ".join(c or "fmu_carbody" for c in cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(GRAPH):
        if node not in state:
            visit(node)


def _layer(name: str) -> str:
    return name.split(".")[0] if name else ""


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n))
def test_layers_import_only_downwards(name):
    layer = _layer(name)
    assert layer in LAYERS, f"module {name} is in no declared layer; add it to LAYERS"
    for target in GRAPH[name]:
        other = _layer(target)
        if other in ("", layer):
            continue  # the package root (__version__) or the same layer
        assert other in LAYERS[layer], f"{name} (layer {layer}) imports {target} ({other})"


def test_every_module_imports_in_a_fresh_interpreter():
    # In the quick tier too: it is what makes that tier touch every module.
    code = "import importlib\nfor m in {mods!r}:\n    importlib.import_module(m)\n".format(
        mods=["fmu_carbody" + (f".{n}" if n else "") for n in sorted(MODULES)]
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


@pytest.mark.slow
def test_model_needs_numpy_and_scipy_only():
    """The model subpackage is shipped inside the pythonfmu FMU, where only numpy and scipy
    are installed: no third-party import at module level other than those."""
    allowed = {"numpy", "scipy"}
    stdlib = set(sys.stdlib_module_names)
    for name, path in MODULES.items():
        if _layer(name) != "model":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:
            mods = []
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods = [node.module]
            for m in mods:
                top = m.split(".")[0]
                assert top in allowed | stdlib | {"__future__"}, f"{name} imports {m}"


@pytest.mark.slow
def test_no_test_module_imports_another_test_module():
    """Shared runs and data live in helper modules (tests/fmu_runs.py, tests/reference.py, ...),
    so that each test module can be read, run and changed on its own (docs/develop.md)."""
    import ast

    tests = Path(__file__).resolve().parent
    bad = []
    for path in sorted(tests.glob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""] + [a.name for a in node.names if not node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            bad += [f"{path.name}: {n}" for n in names if n.split(".")[-1].startswith("test_")]
    assert not bad, "\n".join(bad)


def _is_private(identifier: str) -> bool:
    return identifier.startswith("_") and not identifier.startswith("__")


def _private_imports(name: str, path: Path) -> list[str]:
    """Underscore names that module ``name`` takes from another package module: ``from .x
    import _f`` and ``x._f`` on a module ``x`` it imported from the package (a module alias
    such as ``from . import track as _track`` is a module, not a private name)."""
    is_package = path.name == "__init__.py"
    package = name.split(".") if name else []
    if not is_package:
        package = package[:-1]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found, modules = [], set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level > 0:
            base = package[: len(package) - (node.level - 1)]
            target = ".".join([*base, *(node.module.split(".") if node.module else [])])
        elif node.module and node.module.split(".")[0] == "fmu_carbody":
            target = ".".join(node.module.split(".")[1:])
        else:
            continue
        for alias in node.names:
            sub = ".".join(p for p in (target, alias.name) if p)
            if sub in MODULES:
                modules.add(alias.asname or alias.name)
            elif _is_private(alias.name) and target != name:
                found.append(f"{name}:{node.lineno} imports {alias.name} from {target}")
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in modules
            and _is_private(node.attr)
        ):
            found.append(f"{name}:{node.lineno} uses {node.value.id}.{node.attr}")
    return found


def test_no_private_names_are_imported_across_modules():
    """A name with a leading underscore is its module's own (docs/develop.md, conventions):
    what another module needs is promoted to a public, documented name or moved."""
    found = [hit for name, path in MODULES.items() for hit in _private_imports(name, path)]
    assert not found, "\n".join(found)


#: Longest function body [lines, docstring excluded] (docs/develop.md, conventions): longer
#: ones are split into named phases around a small plan or state object.
MAX_FUNCTION_LINES = 80


def _body_lines(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines from the first statement after the docstring to the end of the function."""
    body = fn.body
    first = body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        body = body[1:]
    return body[-1].end_lineno - body[0].lineno + 1 if body else 0


def _long_functions() -> dict[str, int]:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = _body_lines(node)
                if n > MAX_FUNCTION_LINES:
                    found[f"{path.relative_to(PACKAGE).as_posix()}::{node.name}"] = n
    return found


def test_no_function_is_longer_than_80_lines():
    """Every function body (docstring excluded) is at most 80 lines."""
    found = _long_functions()
    long = ", ".join(f"{k} ({v})" for k, v in found.items())
    assert not found, f"split into named phases: {long}"
