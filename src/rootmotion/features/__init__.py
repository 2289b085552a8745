"""Features and targets for the models, and the windows they are cut into."""

from .paper import HORIZONTAL, features_from_kinematics, motion_features, num_features, window_targets
from .windows import cut_windows, window_starts

__all__ = [
    "HORIZONTAL",
    "features_from_kinematics",
    "motion_features",
    "num_features",
    "window_targets",
    "cut_windows",
    "window_starts",
]
