"""``python -m gripwalk.engine.native build [--force]``: compile the native kernel;
``status``: report."""

from __future__ import annotations

import argparse
import sys

from gripwalk.engine import native


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gripwalk.engine.native", description=__doc__)
    parser.add_argument("action", choices=("build", "status"))
    parser.add_argument("--force", action="store_true", help="rebuild even if cached")
    parser.add_argument("-v", "--verbose", action="store_true", help="print the compile command")
    args = parser.parse_args(argv)
    if args.action == "status":
        path = native.library_path()
        if native.available():
            state = "built and loads"
        elif path is not None and path.is_file():
            state = "built but does not load"
        elif path is not None and native.auto_build():
            state = "not built yet (the first native run compiles it)"
        else:
            state = "not built"
        print(f"gripwalk native kernel: {state} ({path})")
        return 0
    path = native.library_path()
    if args.force or path is None or not path.is_file():
        names = " and ".join(source.name for source in native.SOURCES)
        print(f"gripwalk native kernel: compiling {names} (1-2 minutes)", flush=True)
    try:
        info = native.build(force=args.force, verbose=args.verbose)
    except native.NativeError as exc:
        print(f"gripwalk native kernel: build FAILED: {exc}", file=sys.stderr)
        return 1
    if info.compiled:
        print(f"gripwalk native kernel: compiled in {info.seconds:.1f} s -> {info.path}")
    else:
        print(f"gripwalk native kernel: already built, {info.path}")
    if not native.available():
        print(f"gripwalk native kernel: {info.path} does not load", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
