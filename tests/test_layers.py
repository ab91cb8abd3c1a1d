"""The package's import structure: no import cycles among modules, and no layer imports a layer
above it (README "Layout", docs/architecture.md).

Read from the source with ``ast`` (nothing is imported): every ``import`` and ``from ... import``
of a gyroavoid module anywhere in a file, at the top or inside a function (a lazy import is
still a dependency). ``from pkg import name`` depends on the module ``pkg.name`` when there is
one, else on ``pkg``. An import inside ``if TYPE_CHECKING:`` is never executed: it counts for the
layers (a type may not come from above either) but not for the cycles, which are about what
Python runs.

Layers, lowest first; a module may import its own package and any package of a lower tier,
never one of its own tier or above:

0. ``errors``, ``limits``, ``_jit``, ``outputs`` (import nothing of gyroavoid)
1. ``checks`` (field checks; imports ``errors``)
2. ``geometry`` → 3. ``dynamics`` → 4. ``control`` → 5. ``vehicles`` → 6. ``simulation``
7. ``scenarios`` (loading, generators)
8. ``visualization``, ``campaign``, ``integrations`` (each independent of the others)
9. ``cli``
"""
from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "gyroavoid"

TIERS: tuple[tuple[str, ...], ...] = (
    ("errors", "limits", "_jit", "outputs"),
    ("checks",),
    ("geometry",),
    ("dynamics",),
    ("control",),
    ("vehicles",),
    ("simulation",),
    ("scenarios",),
    ("visualization", "campaign", "integrations"),
    ("cli",),
)
TIER = {name: i for i, names in enumerate(TIERS) for name in names}


def _modules() -> dict[str, Path]:
    """Dotted module name → file, for every module of the package (packages as their __init__)."""
    out = {}
    for path in sorted((SRC / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(module: str, path: Path) -> list[tuple[str, bool]]:
    """(imported gyroavoid module, runtime?) of every import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    is_pkg = path.name == "__init__.py"
    type_only: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for sub in node.body:
                type_only.update(id(n) for n in ast.walk(sub))
    found = []
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_pkg else module.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            targets = [f"{target}.{a.name}" if f"{target}.{a.name}" in MODULES else target for a in node.names]
        for t in targets:
            if t != PACKAGE and not t.startswith(PACKAGE + "."):
                continue
            while t not in MODULES and "." in t:
                t = t.rsplit(".", 1)[0]
            if t in MODULES and t != module:
                found.append((t, id(node) not in type_only))
    return found


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def _layer(module: str) -> str:
    return module.split(".")[1] if "." in module else module


def test_every_module_belongs_to_a_layer():
    assert {_layer(m) for m in MODULES if m != PACKAGE} <= set(TIER), \
        sorted({_layer(m) for m in MODULES} - set(TIER))


def test_no_layer_imports_a_layer_above_it():
    bad = []
    for m, deps in GRAPH.items():
        for d, _ in deps:
            a, b = _layer(m), _layer(d)
            if a != b and TIER[b] >= TIER[a]:
                bad.append(f"{m} (tier {TIER[a]}) imports {d} (tier {TIER[b]})")
    assert not bad, "\n".join(sorted(set(bad)))


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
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

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    runtime: dict[str, set[str]] = defaultdict(set)
    for m, deps in GRAPH.items():
        runtime[m] |= {d for d, at_runtime in deps if at_runtime}
    assert _cycles(dict(runtime)) == []


def test_the_graph_is_read():
    """The parser finds the dependencies it should (guards the tests above against reading nothing)."""
    world = {d for d, _ in GRAPH["gyroavoid.simulation.world"]}
    assert {"gyroavoid.geometry.shapes", "gyroavoid._jit", "gyroavoid.simulation.reference"} <= world
    loader = {d for d, _ in GRAPH["gyroavoid.scenarios.loader"]}
    assert {"gyroavoid.checks", "gyroavoid.errors", "gyroavoid.simulation.spec"} <= loader   # lazy ones included
