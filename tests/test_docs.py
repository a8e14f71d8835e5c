"""The documentation site builds with warnings as errors, and every public name has a docstring.

``mkdocs build --strict`` renders the notebooks as committed (without outputs, not
executed: executing them is ``make docs``'s, and tests/test_notebooks.py runs them).
"""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import in_ci

import gripwalk

ROOT = Path(__file__).resolve().parent.parent
#: Modules documented by the command-line reference (docs/cli.md), not the API pages.
COMMAND_LINE = (
    "gripwalk.cli",
    "gripwalk.commands",
    "gripwalk.__main__",
    "gripwalk.engine.native.__main__",
)


def _modules() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages(gripwalk.__path__, "gripwalk.")]
    return sorted(n for n in names if not any(n.startswith(c) for c in COMMAND_LINE))


#: Public names left without a docstring, and why (a name here is a debt, not a rule).
UNDOCUMENTED = {
    # gripwalk/engine/native/ is another branch's to edit (issue 22 left it)
    "gripwalk.engine.native.stepper.NativeStepper.start",
    # ctypes pointer types: classes that ctypes.POINTER makes (and caches for the whole
    # process), without a docstring of their own; their #: comment documents them
    "gripwalk.engine.native.library.DOUBLE_P",
    "gripwalk.engine.native.library.INT_P",
    "gripwalk.engine.native.library.LONGLONG_P",
    "gripwalk.engine.native.library.UBYTE_P",
}


def _mkdocs_missing() -> str | None:
    try:
        import mkdocs  # noqa: F401
        import mkdocs_jupyter  # noqa: F401
        import mkdocstrings  # noqa: F401
    except ImportError as exc:
        return f"the docs extra is not installed ({exc}): pip install -e '.[docs]'"
    return None


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    missing = _mkdocs_missing()
    if missing:
        if in_ci():
            pytest.fail(f"CI=true: the docs must build: {missing}")
        pytest.skip(missing)
    out = tmp_path_factory.mktemp("site")
    env = {
        **os.environ,
        "GRIPWALK_DOCS_EXECUTE": "false",
        "NO_MKDOCS_2_WARNING": "1",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    warnings = [line for line in done.stderr.splitlines() if "WARNING" in line]
    assert done.returncode == 0, "\n".join(warnings) or done.stderr[-3000:]
    return out


def test_site_builds_strictly_with_every_page(site):
    for page in (
        "index.html",
        "getting-started/index.html",
        "paper/index.html",
        "cli/index.html",
        "api/index.html",
        *(
            f"guide/{name}/index.html"
            for name in (
                "one-walk",
                "reproduce",
                "view",
                "sweep",
                "monte-carlo",
                "safe-speed",
                "own-robot",
                "own-part",
            )
        ),
    ):
        assert (site / page).is_file(), page
    for book in sorted((ROOT / "notebooks").glob("*.ipynb")):
        assert (site / "notebooks" / book.stem / "index.html").is_file(), book.name
    assert "Where every number comes from" in (site / "paper/index.html").read_text()


def test_the_command_line_reference_has_every_command_and_flag(site):
    from gripwalk.cli import build_parser

    text = (site / "cli/index.html").read_text()
    parser = build_parser()
    commands = next(a for a in parser._actions if a.dest == "command").choices
    for name, sub in commands.items():
        assert f"gripwalk {name}" in text, name
        for action in sub._actions:
            for flag in action.option_strings:
                assert flag in text, f"gripwalk {name} {flag}"


def test_every_module_has_an_api_page():
    pages = "\n".join(p.read_text() for p in (ROOT / "docs" / "api").glob("*.md"))
    missing = [name for name in _modules() if f"::: {name}\n" not in pages]
    assert not missing, f"modules without an API page (docs/api/*.md): {missing}"


def _public(module) -> list[tuple[str, object]]:
    """The public functions and classes a module defines, and their public methods."""
    out = []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        out.append((f"{module.__name__}.{name}", obj))
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if inspect.isfunction(member) or isinstance(member, property):
                    out.append((f"{module.__name__}.{name}.{attr}", member))
    return out


def test_every_public_name_has_a_docstring():
    names = [
        (f"gripwalk.{n}", getattr(gripwalk, n)) for n in gripwalk.__all__ if n != "__version__"
    ]
    for module_name in _modules():
        names += _public(importlib.import_module(module_name))
    undocumented = sorted(
        {name for name, obj in names if not (obj.__doc__ or "").strip()} - UNDOCUMENTED
    )
    assert not undocumented, f"{len(undocumented)} public names without a docstring: {undocumented}"
