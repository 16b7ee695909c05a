"""Lazy package attributes: a package's public names imported on first use (so its constants come
without torch), through the module ``__getattr__`` of PEP 562."""

import importlib
import sys
import types


class _LazyPackage(types.ModuleType):
    """A package whose lazy names stay what `_LAZY` says: importing a submodule sets a package
    attribute of its name, which would hide a function of the same name (`pedestrians.hog`)."""

    def __setattr__(self, name, value):
        if name in self.__dict__.get("_LAZY", ()) and isinstance(value, types.ModuleType):
            self.__dict__.pop(name, None)   # the name keeps resolving through __getattr__
            return
        super().__setattr__(name, value)


def make_lazy(package: str, names_by_module: dict[str, tuple[str, ...]]):
    """Make ``package`` lazy: ``names_by_module`` maps a module to the public names it defines, each
    imported from it on first use; any other name is tried as a submodule. Returns the package's
    ``__getattr__`` and its ``__all__`` (the public names, sorted)."""
    lazy = {name: module for module, names in names_by_module.items() for name in names}
    module = sys.modules[package]
    module._LAZY = lazy
    module.__class__ = _LazyPackage

    def __getattr__(name):
        """A name of `_LAZY` or a submodule, imported on first use."""
        if name in lazy:
            return getattr(importlib.import_module(lazy[name]), name)
        try:
            return importlib.import_module(f"{package}.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"{package}.{name}":
                raise
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__, sorted(lazy)
