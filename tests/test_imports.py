"""The package's import graph, checked mechanically from the source (no import is executed).

- No cycles: module A imports B (at the top, inside a function or under ``if TYPE_CHECKING:``)
  and B never imports A back, directly or through others. A type-only import is a dependency too
  (A cannot be read, checked or moved without B), so it counts; the implicit import of a
  package's ``__init__`` by its submodules does not.
- The views never import the run record: nothing under ``viz/`` imports ``results``, not even
  for types (they type what they draw by ``viz.protocol``).
- No private name crosses modules: ``from .x import _name`` and ``x._name`` on an imported
  module are refused (package-internal modules such as ``_resources`` may be imported; their
  names are public to the package).
- The lower half is layered: robot < sim < control < kernel < scenario < measure < robustness <
  search. A module of one of these folders imports nothing of a folder above it (nor of the run
  level: oc, sweep, cli, bench, runner).
- Frozen objects are not patched: ``object.__setattr__`` only inside ``__post_init__``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import underactuated

ROOT = Path(underactuated.__file__).parent
PKG = "underactuated"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if _is_package(module) else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                skip.update(id(n) for n in ast.walk(child))
    return skip


def _imports(module: str, type_checking: bool = False) -> list[tuple[str, list[str], int]]:
    """(target module, imported names, line) of every runtime import of ``module``, and with
    ``type_checking`` also of those under ``if TYPE_CHECKING:``."""
    tree = ast.parse(MODULES[module].read_text())
    skip = set() if type_checking else _type_checking_nodes(tree)
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names if a.name.startswith(PKG)]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            if target.startswith(PKG):
                out.append((target, [a.name for a in node.names], node.lineno))
    return out


def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for module in MODULES:
        for target, names, _ in _imports(module, type_checking=True):
            subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in MODULES]
            targets = subs if subs and len(subs) == len(names) else [target] + subs
            for t in targets:
                if t in MODULES and t != module and not module.startswith(t + "."):
                    graph[module].add(t)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_found():
    graph = _graph()
    assert "underactuated.scenario" in graph["underactuated.search.optimize"]
    assert "underactuated.sim.objectives" in graph["underactuated.sim.engines"]
    assert "underactuated.viz.protocol" in graph["underactuated.viz.api"]  # under TYPE_CHECKING only
    assert len(MODULES) >= 20


def test_no_import_cycle():
    assert _cycles(_graph()) == []


def test_the_views_never_import_the_run_record():
    graph = _graph()
    views = [m for m in MODULES if m == "underactuated.viz" or m.startswith("underactuated.viz.")]
    assert "underactuated.viz.plots" in views
    assert [m for m in views if "underactuated.results" in graph[m]] == []


#: The lower folders in the order of the data flow; a folder may import only those before it.
LAYERS = ("robot", "sim", "control", "kernel", "scenario", "measure", "robustness", "search")
#: The run level, above every layer (the run record ``results`` is the search's output, so
#: ``search`` may import it).
RUN_LEVEL = ("oc", "sweep", "cli", "bench", "runner", "plant")


def _layer_violations(graph: dict[str, set[str]]) -> list[str]:
    def folder(module: str) -> str | None:
        parts = module.split(".")
        return parts[1] if len(parts) > 1 else None

    out = []
    for module, targets in graph.items():
        here = folder(module)
        if here not in LAYERS:
            continue
        above = set(LAYERS[LAYERS.index(here) + 1 :]) | set(RUN_LEVEL)
        out += [f"{module} -> {t}" for t in sorted(targets) if folder(t) in above]
    return out


def test_the_lower_half_never_imports_upward():
    assert _layer_violations(_graph()) == []


def test_the_layer_check_can_fail():
    graph = {"underactuated.sim.engines": {"underactuated.kernel", "underactuated.robot.model"}}
    assert _layer_violations(graph) == ["underactuated.sim.engines -> underactuated.kernel"]


def test_the_cycle_check_can_fail():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_private_name_crosses_modules():
    bad = []
    for module in MODULES:
        for target, names, line in _imports(module):
            bad += [
                f"{module}:{line} imports {n} from {target}"
                for n in names
                if n.startswith("_") and not n.startswith("__")
            ]
        tree = ast.parse(MODULES[module].read_text())
        imported = {
            a.asname or a.name
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom)
            for a in node.names
            if f"{_resolve(module, node)}.{a.name}" in MODULES
        }
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in imported
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
            ):
                bad.append(f"{module}:{node.lineno} uses {node.value.id}.{node.attr}")
    assert bad == []


def test_frozen_objects_are_not_patched():
    bad = []
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text())
        allowed = {
            id(n)
            for f in ast.walk(tree)
            if isinstance(f, ast.FunctionDef) and f.name in ("__post_init__", "__init__")
            for n in ast.walk(f)
        }  # construction only
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Call)
                and ast.unparse(node.func) == "object.__setattr__"
                and id(node) not in allowed
            ):
                bad.append(f"{module}:{node.lineno}")
    assert bad == []
