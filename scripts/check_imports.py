"""Check the import graph of the project's packages (run by ``make lint`` and CI).

Every ``import`` statement counts, function-local ones included (only those under
``if TYPE_CHECKING:`` are left out: they never run).  The checks:

1. **No import circle** among the modules of solver/, app/, worker/ and ttbi/.
2. **No two packages import each other**, and the allowed direction holds:
   ``ttbi`` → ``app`` and ``worker`` → ``app`` → ``solver``; ``solver`` imports
   none of them, ``app`` imports no ``worker`` module.
3. **The solver's layers**: a module imports only modules of its own layer or
   of layers below it (case < model < solve < post < sweep, study).
4. **Function-local imports of project modules** only in the entry points (the
   command line defers a command's modules until it runs); elsewhere a
   function-local import may defer a heavy or optional third-party module only
   (or :data:`HEAVY`, the project module that wraps matplotlib).

Prints the package graph and the solver's layer graph, and exits 1 on a violation.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("solver", "app", "worker", "ttbi")
#: Package → the packages it may import.
ALLOWED = {"solver": set(), "app": {"solver"}, "worker": {"app", "solver"}, "ttbi": {"app", "worker", "solver"}}
#: The solver's layers, bottom first; a module of layer i imports only layers ≤ i.
LAYERS = (("solver.case",), ("solver.model",), ("solver.solve",), ("solver.post",), ("solver.sweep", "solver.study"))
#: Modules where function-local imports of project modules are allowed (command-line entry points).
DEFERRING_ENTRY_POINTS = {"ttbi.cli", "app.cli", "worker.cli", "app.local"}
#: Project modules that stand for a heavy third-party one (matplotlib): anyone may defer importing them.
HEAVY = {"solver.post.plots"}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            found[module_name(path)] = path
    return found


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imports(path: Path, name: str, known: set[str]) -> list[tuple[str, bool, int]]:
    """(imported project module, function-local?, line) for every import in the file."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: list[tuple[str, bool, int]] = []

    def target(mod: str) -> str | None:
        while mod and mod not in known:
            mod = mod.rpartition(".")[0]
        return mod or None

    def visit(node: ast.AST, local: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                continue
            inner = local or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    mod = target(alias.name)
                    if mod:
                        out.append((mod, local, child.lineno))
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    base_parts = package.split(".")[: len(package.split(".")) - child.level + 1]
                    base = ".".join(base_parts + ([child.module] if child.module else []))
                for alias in child.names:
                    mod = target(f"{base}.{alias.name}") if f"{base}.{alias.name}" in known else target(base)
                    if mod:
                        out.append((mod, local, child.lineno))
            visit(child, inner)

    visit(tree, False)
    return out


def layer_of(module: str) -> int | None:
    for i, layer in enumerate(LAYERS):
        if any(module == m or module.startswith(m + ".") for m in layer):
            return i
    return None


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module, or a module importing itself (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def strongconnect(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strongconnect(w)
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
            if len(component) > 1 or v in graph.get(v, ()):
                found.append(sorted(component))

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    return found


def main() -> int:
    known = modules()
    graph: dict[str, set[str]] = defaultdict(set)
    problems: list[str] = []
    for name, path in known.items():
        for mod, local, line in imports(path, name, set(known)):
            if mod == name:
                continue
            graph[name].add(mod)
            here = f"{path.relative_to(ROOT)}:{line}"
            top, dep = name.split(".")[0], mod.split(".")[0]
            if dep != top and dep not in ALLOWED[top]:
                problems.append(f"{here}: {name} imports {mod}: package {top} may not import {dep}")
            la, lb = layer_of(name), layer_of(mod)
            if la is not None and lb is not None and lb > la:
                problems.append(f"{here}: {name} (layer {LAYERS[la][0]}) imports {mod} (layer {LAYERS[lb][0]}), "
                                "a layer above it")
            if local and name not in DEFERRING_ENTRY_POINTS and mod not in HEAVY:
                problems.append(f"{here}: {name} imports {mod} inside a function (project modules are imported "
                                "at the top; move a shared piece down a layer instead of deferring the import)")
    for component in cycles(graph):
        problems.append("import circle: " + " → ".join(component + component[:1]))

    packages: dict[str, set[str]] = defaultdict(set)
    for a, deps in graph.items():
        for b in deps:
            if a.split(".")[0] != b.split(".")[0]:
                packages[a.split(".")[0]].add(b.split(".")[0])
    print(f"{len(known)} modules, {sum(len(d) for d in graph.values())} imports between them")
    print("packages: " + "; ".join(f"{p} → {', '.join(sorted(packages[p])) or '(nothing)'}" for p in PACKAGES))
    layered: dict[str, set[str]] = defaultdict(set)
    for a, deps in graph.items():
        for b in deps:
            la, lb = layer_of(a), layer_of(b)
            if la is not None and lb is not None and la != lb:
                layered[LAYERS[la][0]].add(LAYERS[lb][0])
    for layer in reversed(LAYERS):
        print(f"  {' / '.join(layer)} → {', '.join(sorted(layered[layer[0]])) or '(nothing)'}")
    for p in problems:
        print("VIOLATION", p)
    print("import graph: OK" if not problems else f"import graph: {len(problems)} violation(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
