"""The package's import graph: no cycles, no private name imported from another module.

Every import statement of every module counts, the lazy ones inside functions
included; only those under ``if TYPE_CHECKING:`` (never run) do not.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import gripwalk

PACKAGE = Path(gripwalk.__file__).resolve().parent


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(module: str, path: Path) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) of every runtime import."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[tuple[str, str | None, int]] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.extend((alias.name, None, node.lineno) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            found.extend((base, alias.name, node.lineno) for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return [(m, n, line) for m, n, line in found if m == "gripwalk" or m.startswith("gripwalk.")]


def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for module, path in MODULES.items():
        for target, name, _ in _imports(module, path):
            if name is not None and f"{target}.{name}" in MODULES:
                target = f"{target}.{name}"  # from package import submodule
            while target not in MODULES:
                target = target.rpartition(".")[0]
            if target != module:
                graph[module].add(target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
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
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return out


def test_the_package_has_modules():
    assert {"gripwalk", "gripwalk.engine.driver", "gripwalk.engine.native.stepper"} <= set(MODULES)


def test_no_import_cycle():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_no_private_name_crosses_a_module():
    crossings = []
    for module, path in MODULES.items():
        for target, name, line in _imports(module, path):
            private = name is not None and name.startswith("_") and not name.startswith("__")
            if private and target != module:
                where = path.relative_to(PACKAGE.parent)
                crossings.append(f"{where}:{line}: {name} from {target}")
    assert not crossings, "private names imported from another module:\n" + "\n".join(crossings)


@pytest.mark.parametrize(
    ("graph", "expected"),
    [
        ({"a": {"b"}, "b": {"a"}, "c": set()}, [["a", "b"]]),
        ({"a": {"b"}, "b": {"c"}, "c": set()}, []),
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
    ],
)
def test_the_cycle_finder_finds_cycles(graph, expected):
    assert _cycles(graph) == expected


def test_the_package_and_the_command_line_start_without_scipy_interpolate_or_matplotlib():
    """``import gripwalk`` and ``gripwalk --help`` load neither scipy.interpolate (a
    terrain imports it when it is made) nor matplotlib (a figure imports it): 0.6 s
    and 0.6 s of a 1.2 s start-up (``python -X importtime``)."""
    import subprocess
    import sys

    probe = (
        "import sys, {what}; "
        "print(sorted(m for m in ('scipy.interpolate', 'matplotlib') if m in sys.modules))"
    )
    for what in ("gripwalk", "gripwalk.cli"):
        out = subprocess.run(
            [sys.executable, "-c", probe.format(what=what)], capture_output=True, text=True
        )
        assert out.returncode == 0, out.stderr
        assert out.stdout.strip() == "[]", (what, out.stdout)
    code = (
        "import sys\nfrom gripwalk import cli\n"
        "try:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
        "print('matplotlib' in sys.modules, 'scipy.interpolate' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False False"


def test_help_loads_neither_numpy_nor_pinocchio_and_a_refused_flag_no_pinocchio():
    """``gripwalk --help`` lists the commands without numpy (0.1 s) or Pinocchio (0.2 s),
    and a refused flag of ``simulate`` builds its options (the scenario's fields, from
    :mod:`gripwalk.scenario_fields`) without either: they load on first use
    (:mod:`gripwalk.lazy`)."""
    import subprocess
    import sys

    code = (
        "import sys\nfrom gripwalk import cli\n"
        "try:\n    cli.main({argv!r})\nexcept SystemExit:\n    pass\n"
        "print('numpy.linalg' in sys.modules, 'pinocchio.pinocchio_pywrap_default' in sys.modules)"
    )
    said = {}
    for argv in (["--help"], ["simulate", "--perod", "2"]):
        out = subprocess.run(
            [sys.executable, "-c", code.format(argv=argv)], capture_output=True, text=True
        )
        assert out.returncode == 0, out.stderr
        said[argv[0]] = out.stdout.strip().splitlines()[-1]
    assert said["--help"] == "False False"
    assert said["simulate"] == "False False"  # its flags come from gripwalk.scenario_fields
    # and a simulation loads Pinocchio as it needs it
    import gripwalk as gw

    assert gw.load_robot().model.nv == 18


def test_a_lazy_module_loads_once_for_threads_that_touch_it_together():
    """Eight threads read a name of a lazy module at once (in a new process, where it is
    not loaded yet): every one gets it, none finds it missing."""
    import subprocess
    import sys

    code = (
        "import threading, sys\n"
        "from gripwalk.lazy import lazy_module\n"
        "assert 'fractions' not in sys.modules\n"
        "m = lazy_module('fractions')\n"
        "got, start = [], threading.Barrier(8)\n"
        "def read():\n"
        "    start.wait()\n"
        "    got.append(m.Fraction(1, 3) + m.Fraction(1, 6))\n"
        "threads = [threading.Thread(target=read) for _ in range(8)]\n"
        "[t.start() for t in threads]; [t.join() for t in threads]\n"
        "print(len(got), set(map(str, got)), m.Fraction is sys.modules['fractions'].Fraction)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["8", "{'1/2'}", "True"]


#: The longest a module may be [lines].
MODULE_LINES = 600


def test_no_module_passes_600_lines():
    lengths = {
        str(p.relative_to(PACKAGE)): len(p.read_text().splitlines()) for p in PACKAGE.rglob("*.py")
    }
    assert len(lengths) > 100
    over = {name: n for name, n in lengths.items() if n > MODULE_LINES}
    assert not over, f"modules over {MODULE_LINES} lines: {over}"
