"""Modules loaded on their first use, so that the command line starts at once.

``pin = lazy_module("pinocchio")`` binds a module whose code runs when one of its
names is first read (:class:`importlib.util.LazyLoader`, the standard library's
recipe): ``gripwalk --help`` and a refused flag never load Pinocchio (0.2 s), a
simulation loads it at its first ``pin.`` and then reads it at full speed.
"""

from __future__ import annotations

import importlib.util
import sys
import types


def lazy_module(name: str) -> types.ModuleType:
    """The module ``name``, loaded on the first read of one of its attributes (at once
    where it is already loaded, or where it cannot be found: the import error then
    comes from the import as usual)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        return importlib.import_module(name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
