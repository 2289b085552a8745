"""Estimation: a root trajectory for a whole clip of any length and frame rate."""

from .estimate import DEFAULT_MODEL, estimate, resolve_estimator, root_trajectory, stitched_trajectory
from .options import EstimateOptions
from .stitch import batches_of_windows, stitch_windows
from .streaming import estimate_file

__all__ = ["DEFAULT_MODEL", "EstimateOptions", "estimate", "estimate_file", "resolve_estimator", "root_trajectory", "stitched_trajectory", "batches_of_windows", "stitch_windows"]
