"""Modules loaded on their first use, so that the command line starts at once.

``pin = lazy_module("pinocchio")`` binds a stand-in whose first read of a name
imports the module (a plain ``import``, under a lock: threads that touch it first
together wait for one import) and takes its names, so that later reads are plain
attribute reads: ``gripwalk --help`` and a refused flag never load Pinocchio
(0.2 s), a simulation loads it at its first ``pin.``. The module itself is
``sys.modules[name]`` as ever; an import that fails raises its own error at each
use. (Not :class:`importlib.util.LazyLoader`: on Python 3.11 a thread that reads the
module while another one loads it finds names missing.)
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import threading
import types

_LOCK = threading.RLock()


class _OnFirstUse(types.ModuleType):
    """A module's stand-in until one of its names is read (module doc)."""

    def __getattr__(self, name: str):
        # (only names not yet here come to this method: after the import, none)
        namespace = self.__dict__
        with _LOCK:
            real = namespace.get("_gripwalk_module")
            if real is None:
                real = importlib.import_module(self.__name__)
                namespace.update({k: v for k, v in vars(real).items() if k != "__getattr__"})
                namespace["_gripwalk_module"] = real
        return getattr(real, name)  # (the module's own __getattr__ too, if it has one)


def lazy_module(name: str) -> types.ModuleType:
    """The module ``name``, imported on the first read of one of its names (at once
    where it is already imported; an ImportError at once where it cannot be found)."""
    if name in sys.modules:
        return sys.modules[name]
    if importlib.util.find_spec(name) is None:
        return importlib.import_module(name)  # raises the ImportError
    return _OnFirstUse(name)
