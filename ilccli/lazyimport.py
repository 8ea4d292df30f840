"""Deferred imports of the heavy libraries, so the command starts in a fraction of a second.

``import control`` alone took 4 s of a 4.3 s ``ilc --help`` (scipy.signal, matplotlib, slycot
behind it), and a fully cached ``ilc run`` paid it again for stages it never runs. The modules
of the toolkit import these libraries at their top, as library code should; the command
defers them instead: :func:`defer` puts a finder first on ``sys.meta_path`` that gives every
module of :data:`HEAVY` a loader that runs the module's code only when an attribute of it is
first read (:class:`importlib.util.LazyLoader`). ``import control`` then costs a dictionary
entry; ``control.ss(...)`` in a stage that runs loads it, once.

This is the approach of Mercurial's ``demandimport`` and of Scientific Python's SPEC 1
(``lazy_loader``), limited to the named libraries. One addition to the standard library's lazy
loader: it loads a module as soon as anything reads ``__spec__``, and every later ``import
control`` statement reads it (to see whether the module is still initializing), so a second
import loaded the library after all. The deferred module answers the attributes the import
system reads (``__spec__``, ``__name__``, ``__path__``, ...) from what the import system set, without
loading; anything else loads it.

Only the ``ilc`` command defers (:func:`ilccli.main.main` calls :func:`defer`); the library
imported from Python loads as usual. A library that cannot be imported fails at its first use
instead of at start-up, with the same ImportError.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys

__all__ = ["HEAVY", "defer", "loaded"]

# The libraries whose import is most of the start-up time (python -X importtime).
HEAVY = frozenset({"control", "scipy", "matplotlib", "cvxpy", "slycot", "numba", "fpdf", "pypdf", "jinja2"})

# What the import machinery reads of a module already in sys.modules (import, from-import,
# submodule import): served from the module's dictionary without loading it.
_IMPORT_ATTRIBUTES = frozenset({"__spec__", "__name__", "__path__", "__loader__", "__package__", "__file__",
                                "__class__", "__dict__"})


class _Loader(importlib.util.LazyLoader):
    """The lazy loader, with a module class that lets the import machinery look without loading."""

    def exec_module(self, module):
        super().exec_module(module)
        module.__class__ = _deferred_class(type(module))


_DEFERRED: dict[type, type] = {}


def _deferred_class(lazy: type) -> type:
    """A subclass of the standard library's lazy module class (``lazy``) that serves
    :data:`_IMPORT_ATTRIBUTES` without loading; on load the module becomes a plain module."""
    if lazy in _DEFERRED:
        return _DEFERRED[lazy]

    def __getattribute__(self, attr):
        if attr in _IMPORT_ATTRIBUTES:
            namespace = object.__getattribute__(self, "__dict__")
            if attr == "__dict__":
                return namespace
            if attr == "__class__":
                return object.__getattribute__(self, "__class__")
            if attr in namespace:
                return namespace[attr]
        # as the import system does: a package runs before its submodules
        parent = object.__getattribute__(self, "__dict__").get("__name__", "").rpartition(".")[0]
        if parent and not loaded(parent):
            getattr(sys.modules.get(parent), "__doc__", None)
        return lazy.__getattribute__(self, attr)

    _DEFERRED[lazy] = type("DeferredModule", (lazy,), {"__getattribute__": __getattribute__})
    return _DEFERRED[lazy]


class _Finder(importlib.abc.MetaPathFinder):
    """Finds a module of :data:`HEAVY` as the other finders do and defers its loading."""

    def find_spec(self, name, path, target=None):
        root = name.partition(".")[0]
        # once a library runs, its own imports run in their order (matplotlib's modules
        # depend on each other's side effects); only what is imported before it is deferred
        if root not in HEAVY or (root != name and loaded(root)):
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                break
        else:
            return None
        # extension modules and namespace packages cannot be deferred this way
        if not isinstance(spec.loader, importlib.machinery.SourceFileLoader):
            return spec
        spec.loader = _Loader(spec.loader)
        return spec


def defer() -> None:
    """Defer the loading of :data:`HEAVY` in this process (idempotent)."""
    if not any(isinstance(finder, _Finder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _Finder())


def loaded(name: str) -> bool:
    """Whether module ``name`` runs or has run its code in this process (deferred ones have not)."""
    module = sys.modules.get(name)
    if module is None:
        return False
    if type(module) not in _DEFERRED.values():
        return True
    # Python 3.12 keeps the lazy class while the module's code runs
    state = object.__getattribute__(module, "__dict__")["__spec__"].loader_state
    return bool(isinstance(state, dict) and state.get("is_loading"))
