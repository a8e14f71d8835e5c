"""The package's layers: no module imports one that imports it back, at its top or
inside a function (an import circle: the order of imports matters, a module is read
half-built, and the layers mix, as a terrain module drawing with the viewer's)."""

from __future__ import annotations

import ast
from pathlib import Path

import gripwalk

PACKAGE = Path(gripwalk.__file__).resolve().parent


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, name: str) -> set[str]:
    """The gripwalk modules ``path`` imports, at its top or in a function (not those
    under ``if TYPE_CHECKING``, which never run)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        for sub in ast.walk(node):
            if isinstance(sub, ast.Import):
                found |= {alias.name for alias in sub.names}
            elif isinstance(sub, ast.ImportFrom):
                base = sub.module or ""
                if sub.level:
                    anchor = package.split(".")[: len(package.split(".")) - sub.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                found.add(base)
                found |= {f"{base}.{alias.name}" for alias in sub.names}
    return {m for m in found if m.startswith("gripwalk")}


def import_graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        graph[name] = {m for m in _imports(path, name) if m in modules and m != name}
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Each import circle once (Tarjan's strongly connected components of two or more
    modules)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_the_circle_finder_finds_a_circle():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_no_import_circles():
    """Two modules that need each other share a third one instead (or one of them
    takes the other's part as an argument)."""
    found = circles(import_graph())
    assert not found, f"import circles: {found}"


#: The longest a module may be [lines].
MODULE_LINES = 600
#: The modules still longer, each at most as long as it is today: the split into the
#: layers' folders shortens them (issue 35), and this list only shrinks.
LONGER_TODAY = {
    "native/__init__.py": 1360,
    "studies/sweeps.py": 1025,
    "viz/meshcat_viewer.py": 876,
    "driver.py": 847,
    "trajectory.py": 825,
    "kinematics.py": 819,
    "results.py": 788,
    "scenario.py": 762,
    "studies/comparisons.py": 698,
    "contact.py": 687,
    "world.py": 683,
    "terrain.py": 626,
    "terrain_files.py": 626,
    "studies/gait_optimisation.py": 605,
    "robot.py": 601,
}


def test_no_module_grows_past_600_lines():
    lengths = {
        str(p.relative_to(PACKAGE)): len(p.read_text().splitlines()) for p in PACKAGE.rglob("*.py")
    }
    over = {name: n for name, n in lengths.items() if n > LONGER_TODAY.get(name, MODULE_LINES)}
    assert not over, f"modules over {MODULE_LINES} lines (or longer than today): {over}"
    shorter = {n: lengths[n] for n in LONGER_TODAY if lengths.get(n, 0) <= MODULE_LINES}
    assert not shorter, f"now short enough: take them off LONGER_TODAY: {shorter}"
