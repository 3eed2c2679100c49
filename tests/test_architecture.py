"""The house rules of docs/architecture.md, checked on the source: imports run downward through the floors,
no module imports itself back through others, and no function grows past 80 lines."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src" / "teriyaki"

# The floors, lowest first; a package may import only from lower floors (and from itself).
FLOORS = [
    {"names", "atomic", "plots", "watchdog"},
    {"pddl"},
    {"domains", "planners"},
    {"data"},
    {"model"},
    {"execution", "remote"},
    {"eval", "ipc", "integrations", "serve"},
    {"byo"},
    {"cli"},
]
FLOOR = {pkg: i for i, floor in enumerate(FLOORS) for pkg in floor}
MAX_FUNCTION_LINES = 80


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph() -> dict[str, set[str]]:
    """module -> the teriyaki modules it imports, at the top or inside functions (lazy imports count too)."""
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")
                    base = ".".join(parts[:len(parts) - node.level + 1] + ([node.module] if node.module else []))
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            graph[name] |= {t for t in targets if t in modules and t != name}
    return graph


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "teriyaki"


def test_every_package_is_on_a_floor() -> None:
    packages = {_package(m) for m in _import_graph()} - {"teriyaki"}
    assert packages <= set(FLOOR), f"packages not in FLOORS: {packages - set(FLOOR)}"


def test_imports_run_downward() -> None:
    upward = sorted(f"{m} -> {t}" for m, targets in _import_graph().items() for t in targets
                    if _package(m) != _package(t) and _package(m) != "teriyaki"
                    and FLOOR[_package(t)] >= FLOOR[_package(m)])
    assert upward == []


def test_no_import_circle() -> None:
    graph = _import_graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m: str, path: list[str]) -> list[str] | None:
        state[m] = 1
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                return path + [m, t]
            if t not in state and (found := visit(t, path + [m])):
                return found
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            assert (cycle := visit(m, [])) is None, " -> ".join(cycle[cycle.index(cycle[-1]):])


def test_no_function_over_80_lines() -> None:
    long = []
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} ({n} lines)")
    assert long == []
