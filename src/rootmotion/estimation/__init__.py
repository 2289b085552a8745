"""Estimation: a root trajectory for a whole clip of any length and frame rate.

Its names are imported when first read, so that a command that runs no network (``in-place``
reads only :mod:`.rootbone`) does not pay for importing torch."""

import importlib
import sys
import types

_WHERE = {
    "DEFAULT_MODEL": "estimate", "estimate": "estimate", "resolve_estimator": "estimate", "root_trajectory": "estimate",
    "stitched_trajectory": "estimate", "EstimateOptions": "options", "batches_of_windows": "stitch",
    "stitch_windows": "stitch", "estimate_file": "streaming",
}
__all__ = list(_WHERE)


class _Package(types.ModuleType):
    """Reads each exported name from its module. ``estimate`` is a function and a module both:
    the import system binds the module here once it is loaded, and the function must win."""

    def __getattribute__(self, name: str):
        if name in _WHERE:
            return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
        return super().__getattribute__(name)


sys.modules[__name__].__class__ = _Package
