"""Estimation: a root trajectory for a whole clip of any length and frame rate.

Its names are imported when first used, so that a command that runs no network (``in-place``
reads only :mod:`.rootbone`) does not pay for importing torch."""

import importlib

_WHERE = {
    "DEFAULT_MODEL": "estimate", "estimate": "estimate", "resolve_estimator": "estimate", "root_trajectory": "estimate",
    "stitched_trajectory": "estimate", "EstimateOptions": "options", "batches_of_windows": "stitch",
    "stitch_windows": "stitch", "estimate_file": "streaming",
}
__all__ = list(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
